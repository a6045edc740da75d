"""Human push-recovery recordings into the trial schema, so the fitting code runs unchanged (Sec. IV).

Two input formats, one trial per file or many per table:

* **Tabular** (CSV or Parquet): columns ``trial_id``, ``t`` (s), ``com_x``, ``com_z`` (m),
  ``impulse_ns`` (N s); optional ``com_y``, ``push_time_s`` (s), ``direction_deg``,
  ``{left,right}_foot_{x,y,z}`` (m). ``x`` points along the push, ``z`` up.
* **C3D** (``ezc3d``): marker trajectories (``POINT``, units ``mm`` or ``m``) and a push-force
  analog channel ``PushForce`` (N). The CoM is a ``CoM`` marker when present, otherwise the
  mass-weighted mean of segment centres from the anthropometric table of Winter (2009,
  *Biomechanics and Motor Control of Human Movement*, 4th ed., Table 4.1), see :data:`SEGMENTS`.
  The impulse is the integral of the push force while it exceeds 5 % of its peak; the push starts
  at that onset.

Velocities and accelerations are central differences of the positions low-passed at
``cutoff_hz`` (:mod:`.filtering`: a zero-lag Butterworth, by default Winter's 6 Hz; 0 differences the
positions as recorded). The positions in the table stay as recorded: the decoder scores its plans
against them, and only the state it starts from (velocity, acceleration) comes from the filter.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pandas as pd

from ..errors import ParameterError, RecordingError
from ..trials.rollouts import SCHEMA
from . import filtering
from .filtering import DEFAULT_CUTOFF_HZ

__all__ = ["SEGMENTS", "MARKERS", "REQUIRED_COLUMNS", "FORCE_CHANNEL", "DEFAULT_CUTOFF_HZ", "RecordingError", "segment_com",
           "read_table", "read_c3d", "impulse_from_force", "load_recordings", "write_c3d"]

#: Winter (2009) Table 4.1: (segment, proximal marker(s), distal marker(s), mass fraction, CoM
#: distance from the proximal end as a fraction of the segment length). Markers listed twice are
#: averaged (mid-shoulders, mid-hips).
SEGMENTS: tuple[tuple[str, tuple[str, ...], tuple[str, ...], float, float], ...] = (
    ("head_neck", ("HEAD",), ("HEAD",), 0.081, 0.0),
    ("trunk", ("LSHO", "RSHO"), ("LHIP", "RHIP"), 0.497, 0.50),
    ("upper_arm_l", ("LSHO",), ("LELB",), 0.028, 0.436),
    ("upper_arm_r", ("RSHO",), ("RELB",), 0.028, 0.436),
    ("forearm_hand_l", ("LELB",), ("LWRA",), 0.022, 0.682),
    ("forearm_hand_r", ("RELB",), ("RWRA",), 0.022, 0.682),
    ("thigh_l", ("LHIP",), ("LKNE",), 0.100, 0.433),
    ("thigh_r", ("RHIP",), ("RKNE",), 0.100, 0.433),
    ("shank_l", ("LKNE",), ("LANK",), 0.0465, 0.433),
    ("shank_r", ("RKNE",), ("RANK",), 0.0465, 0.433),
    ("foot_l", ("LANK",), ("LTOE",), 0.0145, 0.50),
    ("foot_r", ("RANK",), ("RTOE",), 0.0145, 0.50),
)
MARKERS = tuple(sorted({m for s in SEGMENTS for m in (*s[1], *s[2])}))
REQUIRED_COLUMNS = ("trial_id", "t", "com_x", "com_z", "impulse_ns")
FORCE_CHANNEL = "PushForce"


def segment_com(markers: dict[str, np.ndarray]) -> np.ndarray:
    """Whole-body CoM (n x 3) from marker trajectories (each n x 3, m) with :data:`SEGMENTS`."""
    missing = [m for m in MARKERS if m not in markers]
    if missing:
        raise RecordingError(f"markers missing for the segment model: {missing}")
    com = 0.0
    for _, prox, dist, mass, frac in SEGMENTS:
        p = np.mean([markers[m] for m in prox], axis=0)
        d = np.mean([markers[m] for m in dist], axis=0)
        com = com + mass * (p + frac * (d - p))
    return com / sum(s[3] for s in SEGMENTS)


def _check_filter(t: np.ndarray, cutoff_hz: float, trial_id: int, source: str) -> float:
    """``cutoff_hz`` checked against the trial's sample rate (0: no filter; see :mod:`.filtering`)."""
    if filtering.check_cutoff(cutoff_hz) == 0.0:
        return 0.0
    try:
        fs = filtering.sample_rate(t)
    except ParameterError as exc:
        raise RecordingError(f"{source}: trial {trial_id}: {exc}") from None
    try:
        return filtering.check_cutoff(cutoff_hz, fs)
    except ParameterError as exc:
        raise ParameterError(f"{exc} ({source}, trial {trial_id})") from None


def _to_schema(trial_id: int, t: np.ndarray, com: np.ndarray, impulse_ns: float, push_time_s: float | None,
               direction_deg: float = 0.0, feet: dict[str, np.ndarray] | None = None,
               source: str = "", cutoff_hz: float = DEFAULT_CUTOFF_HZ) -> pd.DataFrame:
    """One trial in the trial schema: ``com`` (n x 3, m) as recorded, its velocity and acceleration
    (and the feet's velocities) from the positions low-passed at ``cutoff_hz``; ``push_time_s=None``:
    the onset of motion (:func:`_onset_from_motion`, on the filtered velocity)."""
    if len(t) < 5:
        raise RecordingError(f"{source}: trial {trial_id} has {len(t)} samples; need at least 5")
    if not np.all(np.diff(t) > 0):
        raise RecordingError(f"{source}: time is not strictly increasing in trial {trial_id}")
    if not np.all(np.isfinite(com)):
        raise RecordingError(f"{source}: CoM has NaN or inf values in trial {trial_id}")
    cutoff_hz = _check_filter(t, cutoff_hz, trial_id, source)
    vel, acc = filtering.derivatives(t, com, cutoff_hz)
    if push_time_s is None:
        push_time_s = _onset_from_motion(t, vel[:, 0])
    n = len(t)
    df = pd.DataFrame({c: np.zeros(n) for c in SCHEMA})
    df["trial_id"] = trial_id
    df["impulse_ns"] = float(impulse_ns)
    df["direction_deg"] = float(direction_deg)
    df["link"] = "pelvis"
    df["push_time_s"] = float(push_time_s)
    df["survived"] = True
    df["fell_at_s"] = np.nan
    df["status"] = "ok"
    df["t"] = t
    for i, a in enumerate("xyz"):
        df[f"com_{a}"] = com[:, i]
        df[f"com_v{a}"] = vel[:, i]
        df[f"com_a{a}"] = acc[:, i]
    df["cop_x"], df["cop_y"] = com[:, 0], com[:, 1]
    for side in ("left", "right"):
        pos = (feet or {}).get(side)
        if pos is None:
            continue
        for i, a in enumerate("xyz"):
            df[f"{side}_foot_{a}"] = pos[:, i]
            df[f"{side}_foot_v{a}"] = filtering.derivatives(t, pos[:, i], cutoff_hz)[0]
    df["contact_left"] = df["contact_right"] = 1.0
    return df[SCHEMA]


def read_table(path: str | os.PathLike, cutoff_hz: float = DEFAULT_CUTOFF_HZ) -> pd.DataFrame:
    """Tabular recordings (CSV or Parquet) into the trial schema (derivatives of positions low-passed
    at ``cutoff_hz``, Hz; 0: as recorded)."""
    path = Path(path)
    raw = pd.read_parquet(path) if path.suffix == ".parquet" else pd.read_csv(path)
    missing = [c for c in REQUIRED_COLUMNS if c not in raw.columns]
    if missing:
        raise RecordingError(f"{path.name}: missing columns {missing} (required: {list(REQUIRED_COLUMNS)})")
    out = []
    for tid, g in raw.groupby("trial_id", sort=True):
        t = g["t"].to_numpy(dtype=float)
        com = np.column_stack([g["com_x"], g["com_y"] if "com_y" in g else np.zeros(len(g)), g["com_z"]]).astype(float)
        if np.nanmax(np.abs(com[:, 2])) > 5.0:
            raise RecordingError(f"{path.name}: com_z up to {np.nanmax(np.abs(com[:, 2])):.0f}: expected metres")
        push = float(g["push_time_s"].iloc[0]) if "push_time_s" in g else None
        feet = {side: g[[f"{side}_foot_{a}" for a in "xyz"]].to_numpy(dtype=float)
                for side in ("left", "right") if f"{side}_foot_x" in g}
        out.append(_to_schema(int(tid), t, com, float(g["impulse_ns"].iloc[0]), push,
                              float(g["direction_deg"].iloc[0]) if "direction_deg" in g else 0.0, feet, path.name,
                              cutoff_hz))
    return pd.concat(out, ignore_index=True)


def _onset_from_motion(t: np.ndarray, vx: np.ndarray, speed: float = 0.05) -> float:
    """The push time: 0.05 s before the CoM speed ``|vx|`` (m/s) first exceeds ``speed``."""
    v = np.abs(vx)
    k = int(np.argmax(v > speed)) if np.any(v > speed) else 0
    return float(max(t[0], t[k] - 0.05))


def read_c3d(path: str | os.PathLike, trial_id: int = 0, cutoff_hz: float = DEFAULT_CUTOFF_HZ) -> pd.DataFrame:
    """One C3D trial into the trial schema (CoM from a ``CoM`` marker or the segment model; derivatives
    of positions low-passed at ``cutoff_hz``, Hz; 0: as recorded)."""
    import ezc3d

    path = Path(path)
    try:
        c = ezc3d.c3d(str(path))
    except Exception as exc:  # noqa: BLE001
        raise RecordingError(f"{path.name}: not a readable C3D file ({exc})") from exc
    pts = c["parameters"]["POINT"]
    labels = [str(s).strip() for s in pts["LABELS"]["value"]]
    units = str(pts["UNITS"]["value"][0]).strip().lower() if pts["UNITS"]["value"] else ""
    scale = {"mm": 1e-3, "m": 1.0}.get(units)
    if scale is None:
        raise RecordingError(f"{path.name}: marker units {units!r}; expected 'mm' or 'm'")
    rate = float(pts["RATE"]["value"][0])
    xyz = np.asarray(c["data"]["points"])[:3] * scale  # 3 x markers x frames
    n = xyz.shape[2]
    t = np.arange(n) / rate
    markers = {lab: xyz[:, i, :].T for i, lab in enumerate(labels)}
    com = markers.get("CoM", markers.get("COM"))
    if com is None:
        com = segment_com(markers)
    an = c["parameters"]["ANALOG"]
    alabels = [str(s).strip() for s in an["LABELS"]["value"]]
    if FORCE_CHANNEL not in alabels:
        raise RecordingError(f"{path.name}: no analog channel {FORCE_CHANNEL!r} (have {alabels})")
    arate = float(an["RATE"]["value"][0])
    force = np.asarray(c["data"]["analogs"])[0, alabels.index(FORCE_CHANNEL)]
    impulse, onset = impulse_from_force(force, arate)
    feet = {side: markers[f"{side[0].upper()}ANK"] for side in ("left", "right") if f"{side[0].upper()}ANK" in markers}
    return _to_schema(trial_id, t, com, impulse, onset, 0.0, feet, path.name, cutoff_hz)


def impulse_from_force(force: np.ndarray, rate_hz: float, fraction: float = 0.05) -> tuple[float, float]:
    """``(impulse N s, onset s)``: the integral of the force while above ``fraction`` of its peak."""
    force = np.asarray(force, dtype=float)
    if force.size == 0 or not np.all(np.isfinite(force)):
        raise RecordingError("push force signal is empty or not finite")
    peak = float(np.max(np.abs(force)))
    if peak <= 0:
        return 0.0, 0.0
    on = np.abs(force) > fraction * peak
    onset = float(np.argmax(on)) / rate_hz
    return float(np.sum(np.abs(force[on])) / rate_hz), onset


def load_recordings(folder: str | os.PathLike, cutoff_hz: float = DEFAULT_CUTOFF_HZ) -> pd.DataFrame:
    """Every ``*.c3d``, ``*.csv`` and ``*.parquet`` in ``folder`` (trial ids renumbered in file order;
    derivatives of positions low-passed at ``cutoff_hz``, Hz; 0: as recorded)."""
    filtering.check_cutoff(cutoff_hz)
    folder = Path(folder)
    if not folder.is_dir():
        raise RecordingError(f"{folder} is not a folder of recordings")
    files = sorted(f for f in folder.iterdir() if f.suffix.lower() in (".c3d", ".csv", ".parquet"))
    if not files:
        raise RecordingError(f"{folder} holds no .c3d, .csv or .parquet recordings")
    frames, next_id = [], 0
    for f in files:
        df = read_c3d(f, next_id, cutoff_hz) if f.suffix.lower() == ".c3d" else read_table(f, cutoff_hz)
        ids = {old: next_id + i for i, old in enumerate(sorted(df["trial_id"].unique()))}
        df["trial_id"] = df["trial_id"].map(ids)
        next_id += len(ids)
        frames.append(df)
    return pd.concat(frames, ignore_index=True)


def write_c3d(path: str | os.PathLike, t_rate_hz: float, markers: dict[str, np.ndarray], push_force: np.ndarray,
              analog_rate_hz: float, units: str = "mm") -> Path:
    """Write a C3D trial (markers in metres are scaled to ``units``); used by the tests and the demo."""
    import ezc3d

    scale = {"mm": 1e3, "m": 1.0}[units]
    c = ezc3d.c3d()
    labels = list(markers)
    n = len(next(iter(markers.values())))
    pts = np.ones((4, len(labels), n))
    for i, lab in enumerate(labels):
        pts[:3, i, :] = np.asarray(markers[lab]).T * scale
    c["parameters"]["POINT"]["RATE"]["value"] = [t_rate_hz]
    c["parameters"]["POINT"]["LABELS"]["value"] = tuple(labels)
    c["parameters"]["POINT"]["UNITS"]["value"] = [units]
    c["data"]["points"] = pts
    c["parameters"]["ANALOG"]["RATE"]["value"] = [analog_rate_hz]
    c["parameters"]["ANALOG"]["LABELS"]["value"] = (FORCE_CHANNEL,)
    c["data"]["analogs"] = np.asarray(push_force, dtype=float).reshape(1, 1, -1)
    c.write(str(path))
    return Path(path)
