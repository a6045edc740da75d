"""NASA Valkyrie: find the description, build the study's locked 11-joint model.

The study (Yuan et al. 2020, Sec. II-B) locks the upper body in its nominal pose, so that exactly
11 joints move: ``torsoPitch`` and, per leg, ``HipRoll``, ``HipPitch``, ``KneePitch``,
``AnklePitch``, ``AnkleRoll``. We write that model as a generated URDF in a cache folder: every
other joint becomes ``fixed`` with its lock angle baked into the joint origin,

    T_origin' = T_origin * Rot(axis, q_lock),

and every link on a fixed joint is merged into its parent body (:func:`merge_fixed_links`), so that
PyBullet and pinocchio load *the same 12-link file* and agree in mass, centre of mass and foot
frames by construction.

Resolution order of the description (:func:`find_valkyrie_dir`): explicit path, the environment
variable ``VPUSH_VALKYRIE_DIR``, the ``robot_descriptions`` package (``valkyrie_description``).
"""

from __future__ import annotations

import hashlib
import os
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from ..errors import InputError, RobotDescriptionNotFound

__all__ = ["ENV_VAR", "URDF_NAME", "ACTUATED_JOINTS", "NOMINAL_POSE", "SOLE_OFFSET", "SOLE_SIZE", "FEET",
           "RobotDescriptionNotFound", "ValkyrieNotFoundError", "LockedModel", "find_valkyrie_dir", "build_locked_urdf", "merge_fixed_links",
           "default_cache_dir", "locked_model", "nominal_joint_vector", "load_pinocchio", "read_urdf_text"]

ENV_VAR = "VPUSH_VALKYRIE_DIR"
URDF_NAME = "valkyrie_sim.urdf"

#: The 11 actuated joints, in action/observation order.
ACTUATED_JOINTS: tuple[str, ...] = (
    "torsoPitch",
    "leftHipRoll", "leftHipPitch", "leftKneePitch", "leftAnklePitch", "leftAnkleRoll",
    "rightHipRoll", "rightHipPitch", "rightKneePitch", "rightAnklePitch", "rightAnkleRoll",
)

#: Nominal stance (rad). The env pitches the pelvis by -(hip + knee + ankle) = +0.03 rad so the soles are
#: flat and the CoM sits 1.6 cm behind mid-sole (drift < 4 mm over 10 s under PD); arms down.
NOMINAL_POSE: dict[str, float] = {
    "torsoPitch": 0.0,
    "leftHipPitch": -0.2, "rightHipPitch": -0.2,
    "leftKneePitch": 0.4, "rightKneePitch": 0.4,
    "leftAnklePitch": -0.23, "rightAnklePitch": -0.23,
    "leftHipRoll": 0.0, "rightHipRoll": 0.0,
    "leftAnkleRoll": 0.0, "rightAnkleRoll": 0.0,
    # locked joints
    "leftShoulderPitch": 0.30, "rightShoulderPitch": 0.30,
    "leftShoulderRoll": -1.25, "rightShoulderRoll": 1.25,
    "leftElbowPitch": -0.785, "rightElbowPitch": 0.785,
}

#: Sole of each foot in the foot frame (m): the collision box is 0.27 x 0.16 x 0.064 at
#: (0.045, 0, -0.056), so its bottom face is at z = -0.088.
SOLE_OFFSET = np.array([0.045, 0.0, -0.088])
SOLE_SIZE = np.array([0.27, 0.16])
FEET = ("leftFoot", "rightFoot")


#: The former name of :class:`vpush_lib.errors.RobotDescriptionNotFound` (raised when no Valkyrie
#: description can be found), kept for code that catches it.
ValkyrieNotFoundError = RobotDescriptionNotFound


@dataclass(frozen=True)
class LockedModel:
    """The generated 11-joint URDF and what it was built from."""

    urdf_path: Path
    source_urdf: Path
    lock_pose: dict[str, float]


def _urdf_in(folder: Path) -> Path | None:
    """Return ``valkyrie_sim.urdf`` in a staged copy or an upstream ``val_description`` tree."""
    for candidate in (
        folder / URDF_NAME,
        folder / "model" / "robots" / URDF_NAME,
        folder / "val_description" / "model" / "robots" / URDF_NAME,
    ):
        if candidate.is_file():
            return candidate
    return None


def find_valkyrie_dir(path: str | os.PathLike | None = None) -> Path:
    """Locate ``valkyrie_sim.urdf``: explicit ``path``, then ``$VPUSH_VALKYRIE_DIR``, then
    ``robot_descriptions.valkyrie_description``.

    Returns the path of the URDF file itself.

    Raises:
        RobotDescriptionNotFound: naming both ways to supply the model.
    """
    tried: list[str] = []
    for origin, value in (("path argument", path), (ENV_VAR, os.environ.get(ENV_VAR))):
        if value:
            found = _urdf_in(Path(value).expanduser().resolve())
            if found is None:
                raise RobotDescriptionNotFound(
                    f"{origin}={value!r} holds no {URDF_NAME} (looked in the folder, model/robots/ "
                    f"and val_description/model/robots/)"
                )
            return found
    try:  # downloads NASA's repository on first use (user machines only)
        from robot_descriptions import valkyrie_description  # type: ignore

        return Path(valkyrie_description.URDF_PATH)
    except Exception as exc:  # noqa: BLE001 - any failure means "not available"
        tried.append(f"robot_descriptions ({type(exc).__name__}: {exc})")
    raise RobotDescriptionNotFound(
        "NASA's Valkyrie description (val_description) was not found. Either set "
        f"{ENV_VAR}=/path/to/valkyrie (a folder holding {URDF_NAME}) or pass it explicitly, or "
        "`pip install robot_descriptions` so that its `valkyrie_description` can download it. "
        f"Tried: {'; '.join(tried)}"
    )


def read_urdf_text(urdf: Path) -> str:
    """The text of a URDF file, less the one unexpanded xacro call of the upstream files (NASA-1.3)."""
    text = urdf.read_text()
    return re.sub(r"<xacro:[^>]*/>", "", text)


def _origin_matrix(origin: ET.Element | None) -> np.ndarray:
    T = np.eye(4)
    if origin is None:
        return T
    xyz = [float(v) for v in origin.get("xyz", "0 0 0").split()]
    rpy = [float(v) for v in origin.get("rpy", "0 0 0").split()]
    T[:3, :3] = Rotation.from_euler("xyz", rpy).as_matrix()
    T[:3, 3] = xyz
    return T


def _write_origin(joint: ET.Element, T: np.ndarray) -> None:
    origin = joint.find("origin")
    if origin is None:
        origin = ET.SubElement(joint, "origin")
    rpy = Rotation.from_matrix(T[:3, :3]).as_euler("xyz")
    origin.set("xyz", " ".join(f"{v:.9g}" for v in T[:3, 3]))
    origin.set("rpy", " ".join(f"{v:.9g}" for v in rpy))


def _mesh_root(urdf: Path) -> Path:
    """Folder that ``meshes/...`` paths are relative to (staged copy or upstream model/)."""
    for root in (urdf.parent, urdf.parent.parent):
        if (root / "meshes").is_dir():
            return root
    return urdf.parent


def build_locked_urdf(
    source_urdf: Path,
    lock_pose: dict[str, float] | None = None,
    actuated: tuple[str, ...] = ACTUATED_JOINTS,
) -> str:
    """Return the XML text of the locked model.

    Every joint that is not in ``actuated`` becomes ``fixed`` at ``lock_pose[name]`` (0 if absent),
    links without ``<inertial>`` get 1e-5 kg (the upstream camera optical frames), mesh URIs become
    absolute paths, and the Gazebo/transmission tags are dropped.
    """
    lock_pose = {**NOMINAL_POSE, **(lock_pose or {})}
    root = ET.fromstring(read_urdf_text(source_urdf))
    mesh_root = _mesh_root(source_urdf)
    for tag in ("gazebo", "transmission", "schedule_topic_creator_file"):
        for el in root.findall(tag):
            root.remove(el)
    names = {j.get("name") for j in root.findall("joint")}
    missing = [a for a in actuated if a not in names]
    if missing:
        raise InputError(f"source URDF {source_urdf} lacks the actuated joints {missing}: allowed a Valkyrie URDF with all of {list(ACTUATED_JOINTS)}")
    for joint in root.findall("joint"):
        name, jtype = joint.get("name"), joint.get("type")
        if name in actuated or jtype == "fixed":
            continue
        T = _origin_matrix(joint.find("origin"))
        axis_el = joint.find("axis")
        axis = np.array([float(v) for v in (axis_el.get("xyz") if axis_el is not None else "1 0 0").split()])
        q = float(lock_pose.get(name, 0.0))
        R = np.eye(4)
        if jtype in ("revolute", "continuous"):
            R[:3, :3] = Rotation.from_rotvec(axis / np.linalg.norm(axis) * q).as_matrix()
        elif jtype == "prismatic":
            R[:3, 3] = axis * q
        _write_origin(joint, T @ R)
        joint.set("type", "fixed")
        for tag in ("axis", "limit", "dynamics", "controller_gains", "safety_controller"):
            for el in joint.findall(tag):
                joint.remove(el)
    for link in root.findall("link"):
        if link.find("inertial") is None:
            inertial = ET.SubElement(link, "inertial")
            ET.SubElement(inertial, "mass", value="1e-05")
            ET.SubElement(inertial, "inertia", ixx="1e-06", ixy="0", ixz="0", iyy="1e-06", iyz="0", izz="1e-06")
        for mesh in link.iter("mesh"):
            fname = mesh.get("filename", "")
            rel = re.sub(r"^package://val_description/model/", "", fname)
            if not os.path.isabs(rel):
                mesh.set("filename", str((mesh_root / rel).resolve()))
    for joint in root.findall("joint"):  # drop non-standard tags pinocchio may warn about
        for el in joint.findall("controller_gains"):
            joint.remove(el)
    merge_fixed_links(root)
    return ET.tostring(root, encoding="unicode")


def _inertial(link: ET.Element) -> tuple[float, np.ndarray, np.ndarray]:
    """``(mass, com, inertia about the com)`` of a link in its own frame."""
    el = link.find("inertial")
    T = _origin_matrix(el.find("origin"))
    mass = float(el.find("mass").get("value"))
    i = el.find("inertia")
    g = {k: float(i.get(k, 0.0)) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
    inertia = np.array([[g["ixx"], g["ixy"], g["ixz"]], [g["ixy"], g["iyy"], g["iyz"]],
                        [g["ixz"], g["iyz"], g["izz"]]])
    R = T[:3, :3]
    return mass, T[:3, 3], R @ inertia @ R.T


def merge_fixed_links(root: ET.Element) -> None:
    """Merge every link hanging on a ``fixed`` joint into its parent body, in place.

    Masses add, the CoM is the mass-weighted mean and inertias move with the parallel-axis theorem,
    ``I = sum_i R_i I_i R_i^T + m_i (|d_i|^2 E - d_i d_i^T)``; visual and collision elements keep
    their pose. PyBullet's own ``URDF_MERGE_FIXED_LINKS`` is not used: with pybullet 3.2.7 it drops
    the inertial offsets of merged links (the merged upper body's CoM lands 10 cm too low), while
    pinocchio gets them right; merging here gives both engines one correct file.
    """
    links = {link.get("name"): link for link in root.findall("link")}
    joints = root.findall("joint")
    parent_of = {j.find("child").get("link"): j for j in joints}
    # body each link belongs to, and the link's pose in that body's frame
    body: dict[str, tuple[str, np.ndarray]] = {}

    def resolve(name: str) -> tuple[str, np.ndarray]:
        if name in body:
            return body[name]
        j = parent_of.get(name)
        if j is None or j.get("type") != "fixed":
            body[name] = (name, np.eye(4))
        else:
            b, T = resolve(j.find("parent").get("link"))
            body[name] = (b, T @ _origin_matrix(j.find("origin")))
        return body[name]

    for name in links:
        resolve(name)
    groups: dict[str, list[str]] = {}
    for name, (b, _) in body.items():
        groups.setdefault(b, []).append(name)
    for b, members in groups.items():
        keep = links[b]
        parts = []
        for name in members:
            _, T = body[name]
            link = links[name]
            if link.find("inertial") is not None:
                m, c, inertia = _inertial(link)
                R = T[:3, :3]
                parts.append((m, T[:3, :3] @ c + T[:3, 3], R @ inertia @ R.T))
            if name == b:
                continue
            for tag in ("visual", "collision"):
                for el in link.findall(tag):
                    origin = el.find("origin")
                    Te = T @ _origin_matrix(origin)
                    if origin is None:
                        origin = ET.SubElement(el, "origin")
                    rpy = Rotation.from_matrix(Te[:3, :3]).as_euler("xyz")
                    origin.set("xyz", " ".join(f"{v:.9g}" for v in Te[:3, 3]))
                    origin.set("rpy", " ".join(f"{v:.9g}" for v in rpy))
                    keep.append(el)
        if parts:
            mass = sum(m for m, _, _ in parts)
            com = sum(m * c for m, c, _ in parts) / mass
            inertia = np.zeros((3, 3))
            for m, c, I in parts:
                d = c - com
                inertia += I + m * (d @ d * np.eye(3) - np.outer(d, d))
            for el in keep.findall("inertial"):
                keep.remove(el)
            el = ET.SubElement(keep, "inertial")
            ET.SubElement(el, "origin", xyz=" ".join(f"{v:.9g}" for v in com), rpy="0 0 0")
            ET.SubElement(el, "mass", value=f"{mass:.9g}")
            ET.SubElement(el, "inertia", ixx=f"{inertia[0, 0]:.9g}", ixy=f"{inertia[0, 1]:.9g}",
                          ixz=f"{inertia[0, 2]:.9g}", iyy=f"{inertia[1, 1]:.9g}", iyz=f"{inertia[1, 2]:.9g}",
                          izz=f"{inertia[2, 2]:.9g}")
    for j in joints:
        if j.get("type") == "fixed":
            root.remove(j)
            continue
        parent = j.find("parent").get("link")
        b, T = body[parent]
        if b != parent:
            j.find("parent").set("link", b)
            _write_origin(j, T @ _origin_matrix(j.find("origin")))
    for name, (b, _) in body.items():
        if b != name:
            root.remove(links[name])


def default_cache_dir() -> Path:
    """``$VPUSH_CACHE`` or ``~/.cache/vpush``."""
    return Path(os.environ.get("VPUSH_CACHE", Path.home() / ".cache" / "vpush"))


def locked_model(
    path: str | os.PathLike | None = None,
    lock_pose: dict[str, float] | None = None,
    cache_dir: str | os.PathLike | None = None,
) -> LockedModel:
    """Build (or reuse from the cache) the locked URDF; returns a :class:`LockedModel`.

    The cached file name carries a hash of the source file and the lock pose, and is written
    atomically (temporary file, then rename).
    """
    source = find_valkyrie_dir(path)
    pose = {**NOMINAL_POSE, **(lock_pose or {})}
    text = build_locked_urdf(source, pose)
    digest = hashlib.sha256(text.encode()).hexdigest()[:16]
    out_dir = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    out_dir.mkdir(parents=True, exist_ok=True)
    out = out_dir / f"valkyrie_locked_{digest}.urdf"
    if not out.is_file():
        tmp = out.with_suffix(f".tmp{os.getpid()}")
        tmp.write_text(text)
        os.replace(tmp, out)
    return LockedModel(urdf_path=out, source_urdf=source, lock_pose=pose)


def nominal_joint_vector() -> np.ndarray:
    """Nominal angles of the 11 actuated joints (rad), in :data:`ACTUATED_JOINTS` order."""
    return np.array([NOMINAL_POSE[j] for j in ACTUATED_JOINTS])


def load_pinocchio(model: LockedModel):
    """Load the locked model in pinocchio with a free-flyer base (7 + 11 configuration entries).

    Returns ``(pin_model, pin_data)``. Fixed joints become frames, so ``leftFoot``/``rightFoot``
    are available as frames; the sole is at :data:`SOLE_OFFSET` in them.
    """
    import pinocchio as pin

    pmodel = pin.buildModelFromUrdf(str(model.urdf_path), pin.JointModelFreeFlyer())
    return pmodel, pmodel.createData()
