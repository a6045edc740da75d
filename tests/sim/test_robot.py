"""The locked Valkyrie model: resolution, 11 joints, PyBullet and pinocchio agree."""

import sys

import numpy as np
import pybullet as p
import pytest

from vpush_lib.sim import robot
from vpush_lib.sim.limits import actuated_limits, joint_type, table1


def test_find_explicit_and_env(valkyrie_dir, monkeypatch):
    assert robot.find_valkyrie_dir(valkyrie_dir).name == "valkyrie_sim.urdf"
    monkeypatch.setenv(robot.ENV_VAR, str(valkyrie_dir))
    assert robot.find_valkyrie_dir().is_file()


def test_missing_model_names_both_ways(monkeypatch, tmp_path):
    monkeypatch.delenv(robot.ENV_VAR, raising=False)
    monkeypatch.setitem(sys.modules, "robot_descriptions.valkyrie_description", None)
    with pytest.raises(robot.ValkyrieNotFoundError) as err:
        robot.find_valkyrie_dir()
    assert robot.ENV_VAR in str(err.value) and "robot_descriptions" in str(err.value)
    with pytest.raises(robot.ValkyrieNotFoundError, match="path argument"):
        robot.find_valkyrie_dir(tmp_path)


def test_upstream_layout_with_xacro_call(valkyrie_dir, tmp_path):
    """A pristine upstream tree (val_description/model/robots, package:// URIs, xacro call) loads too."""
    src = (valkyrie_dir / "valkyrie_sim.urdf").read_text()
    src = src.replace('filename="meshes/', 'filename="package://val_description/model/meshes/')
    src = src.replace("<robot name=\"valkyrie\" xmlns:xacro=\"http://ros.org/wiki/xacro\">",
                      "<robot name=\"valkyrie\" xmlns:xacro=\"http://ros.org/wiki/xacro\">\n"
                      "<xacro:v1_pelvis_sensors_usb parent=\"pelvis\"/>")
    model_dir = tmp_path / "val_description" / "model"
    (model_dir / "robots").mkdir(parents=True)
    (model_dir / "meshes").symlink_to(valkyrie_dir / "meshes")
    (model_dir / "robots" / "valkyrie_sim.urdf").write_text(src)
    m = robot.locked_model(tmp_path, cache_dir=tmp_path / "cache")
    text = m.urdf_path.read_text()
    assert "package://" not in text and "xacro:" not in text
    assert str((model_dir / "meshes").resolve()) in text


@pytest.fixture(scope="module")
def locked(valkyrie_dir, tmp_path_factory):
    return robot.locked_model(valkyrie_dir, cache_dir=tmp_path_factory.mktemp("cache"))


def urdf_mass(locked) -> float:
    """Total mass (kg): the sum of the <mass> elements of the source URDF (all 78 links, before
    locking and merging), read by XML parsing; 135.8995945 kg for the staged valkyrie_sim.urdf."""
    import xml.etree.ElementTree as ET

    root = ET.fromstring(robot.read_urdf_text(locked.source_urdf))
    masses = [float(m.get("value")) for link in root.findall("link") for m in link.iter("mass")]
    assert len(masses) == len(root.findall("link"))  # every link has an inertial (README, modification 3)
    return float(sum(masses))


#: Agreement of PyBullet's link (URDF) frames with pinocchio's, m. PyBullet keeps each link's CoM in
#: double precision (the CoM agrees to 1e-15 m, test below) but the offset of its URDF frame from the
#: (principal-axis) inertial frame only to single precision: the differences are exact float32
#: half-ulps (2^-26 = 1.5e-8 in rotation entries of magnitude 0.25-0.5, 2^-32 m in offsets), and
#: over the ~1 m leg chain they add up to 3e-8 m. 1e-8 (the README) does not hold for frames.
FRAME_TOL_M = 1e-7


def test_exactly_eleven_moving_joints(locked):
    c = p.connect(p.DIRECT)
    try:
        body = p.loadURDF(str(locked.urdf_path), flags=p.URDF_USE_INERTIA_FROM_FILE | p.URDF_MERGE_FIXED_LINKS,
                          physicsClientId=c)
        moving = [p.getJointInfo(body, j, physicsClientId=c)[1].decode()
                  for j in range(p.getNumJoints(body, physicsClientId=c))
                  if p.getJointInfo(body, j, physicsClientId=c)[2] != p.JOINT_FIXED]
        assert sorted(moving) == sorted(robot.ACTUATED_JOINTS)
        mass = sum(p.getDynamicsInfo(body, i, physicsClientId=c)[0] for i in range(-1, p.getNumJoints(body, physicsClientId=c)))
        assert mass == pytest.approx(urdf_mass(locked), rel=1e-12)  # merging keeps every kilogram
    finally:
        p.disconnect(c)


def test_cache_is_reused(locked, valkyrie_dir):
    again = robot.locked_model(valkyrie_dir, cache_dir=locked.urdf_path.parent)
    assert again.urdf_path == locked.urdf_path


def test_pinocchio_matches_pybullet(locked, env_factory):
    import pinocchio as pin

    model, data = robot.load_pinocchio(locked)
    assert model.nq == 7 + 11 and model.nv == 6 + 11
    assert sum(i.mass for i in model.inertias) == pytest.approx(urdf_mass(locked), rel=1e-12)
    env = env_factory()
    assert env.mass == pytest.approx(urdf_mass(locked), rel=1e-12)
    _, info = env.reset(seed=0)
    q = pin.neutral(model)
    pelvis = info["pelvis"]
    q[:3] = pelvis
    q[3:7] = info["pelvis_quat"]  # x, y, z, w in both libraries
    for name, qi in zip(robot.ACTUATED_JOINTS, env.q_nominal):
        q[model.idx_qs[model.getJointId(name)]] = qi
    # the pelvis pose of ``info`` is PyBullet's base (inertial) frame times its single-precision
    # inertial offset: it carries the frame error of FRAME_TOL_M into the CoM and the soles
    pin.centerOfMass(model, data, q)
    np.testing.assert_allclose(data.com[0], info["com"], rtol=0, atol=FRAME_TOL_M)
    pin.framesForwardKinematics(model, data, q)
    for foot, key in (("leftFoot", "left_foot"), ("rightFoot", "right_foot")):
        M = data.oMf[model.getFrameId(foot)]
        sole = M.translation + M.rotation @ robot.SOLE_OFFSET
        np.testing.assert_allclose(sole, info[key], rtol=0, atol=FRAME_TOL_M)


def test_pinocchio_matches_pybullet_off_nominal(locked, rng):
    """Random joint angles, the pelvis frame at the origin: PyBullet's mass-weighted link CoMs give
    pinocchio's CoM to 1e-12 m (double precision end to end), its link frames agree to FRAME_TOL_M."""
    import pinocchio as pin

    model, data = robot.load_pinocchio(locked)
    qa = robot.nominal_joint_vector() + rng.normal(0.0, 0.1, 11)
    q = pin.neutral(model)  # pelvis frame = world frame
    for name, qi in zip(robot.ACTUATED_JOINTS, qa):
        q[model.idx_qs[model.getJointId(name)]] = qi
    pin.framesForwardKinematics(model, data, q)
    c = p.connect(p.DIRECT)
    try:
        body = p.loadURDF(str(locked.urdf_path), flags=p.URDF_USE_INERTIA_FROM_FILE, physicsClientId=c)
        n = p.getNumJoints(body, physicsClientId=c)
        names = {p.getJointInfo(body, j, physicsClientId=c)[1].decode(): j for j in range(n)}
        for name, qi in zip(robot.ACTUATED_JOINTS, qa):
            p.resetJointState(body, names[name], float(qi), physicsClientId=c)
        dyn = p.getDynamicsInfo(body, -1, physicsClientId=c)
        p.resetBasePositionAndOrientation(body, dyn[3], dyn[4], physicsClientId=c)  # base inertial frame
        masses = np.array([p.getDynamicsInfo(body, i, physicsClientId=c)[0] for i in range(-1, n)])
        ls = p.getLinkStates(body, list(range(n)), computeForwardKinematics=1, physicsClientId=c)
        coms = np.array([dyn[3]] + [st[0] for st in ls])
        np.testing.assert_allclose(masses @ coms / masses.sum(), pin.centerOfMass(model, data, q), rtol=0, atol=1e-12)
        for j, st in enumerate(ls):
            M = data.oMf[model.getFrameId(p.getJointInfo(body, j, physicsClientId=c)[12].decode())]
            np.testing.assert_allclose(st[4], M.translation, rtol=0, atol=FRAME_TOL_M)
            R = np.reshape(p.getMatrixFromQuaternion(st[5], physicsClientId=c), (3, 3))
            np.testing.assert_allclose(R, M.rotation, rtol=0, atol=FRAME_TOL_M)
    finally:
        p.disconnect(c)


def test_table1_matches_urdf(locked):
    t = table1()
    assert len(t) == 13 and t["KneePitch"].torque == 350
    src = locked.source_urdf.read_text()
    import xml.etree.ElementTree as ET

    root = ET.fromstring(robot.read_urdf_text(locked.source_urdf))
    for joint in root.findall("joint"):
        name = joint.get("name")
        limit = joint.find("limit")
        jt = joint_type(name)
        if jt not in t or limit is None:
            continue
        row = t[jt]
        lo, hi = float(limit.get("lower")), float(limit.get("upper"))
        assert float(limit.get("effort")) == pytest.approx(row.torque), name
        # Table I gives one side (rounded to 0.1 rad); the other side's roll/yaw joints are mirrored
        direct = abs(lo - row.lower) <= 0.1 and abs(hi - row.upper) <= 0.1
        mirrored = abs(-hi - row.lower) <= 0.1 and abs(-lo - row.upper) <= 0.1
        assert direct or mirrored, (name, lo, hi, row)
    assert src  # the source was read
    lo, hi, vel, tau = actuated_limits()
    assert lo.shape == (11,) and np.all(lo < hi) and np.all(tau > 0) and np.all(vel > 0)
