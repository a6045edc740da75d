"""How a policy balances, not only how much it survives: the quality block of ``evaluation.json``.

The paper's policy stands still, recovers small pushes with the ankle and hip and steps only for
large ones (Sec. II-C, Fig. 1). These measures tell a policy that does so from one that survives by
stamping, on the environment's 25 Hz ``info`` (world frame, SI units):

* **lift-offs**: a foot's normal force goes from > 1 N to <= 1 N (:func:`lift_offs`);
* **sole travel**: the horizontal path length of both soles, summed (m); **pelvis travel** the same;
* **flights**: runs of >= 2 samples (80 ms) with both feet unloaded (:func:`flights`);
* **at rest** 3 s after a push: both feet loaded, horizontal CoM speed < 0.05 m/s and every sole
  slower than 0.02 m/s (:func:`at_rest`);
* **high-frequency share**: the share of the joint targets' power above 2 Hz, over the quiet stance
  and the push trials, each target's mean removed (:func:`high_frequency_share`);
* **left/right asymmetry** of the maximum impulse, ``|J_left - J_right| / max(J_left, J_right)``;
* **time to rest** after a push: from the push's start to the first sample from which the robot
  stays at rest to the end of the watch (:func:`rest_time`);
* **the decoder's noise floor**: the CoM's peak displacement per axis in the 3 s after a
  :data:`FLOOR_IMPULSE_NS` push from each side (:func:`com_peak`, :func:`floor_block`): the
  smallest motion a decoding of this policy can read above its stance;
* **steps against impulse**: lift-offs, flights and time to rest for pushes of :data:`SWEEP_IMPULSES_NS`
  forward and backward (:func:`step_sweep`);
* **how a push ends** (:func:`fall_anatomy`): lift-offs after it, when the robot fell, whether both
  feet were still loaded then, and how far a loaded sole rose (a foot tipping onto its toe or heel).

:func:`quality` runs the quiet stance (10 s) and pelvis pushes of :data:`IMPULSES_NS` in the four
directions of :data:`~vpush_lib.sim.pushes.DIRECTIONS`; :func:`targets` scores a quality block
against issue 35's targets (:data:`TARGETS`), beside the PD hold's; :func:`shipping_targets`
scores a whole ``evaluation.json`` against issue 46's shipping targets (:data:`SHIPPING_TARGETS`).
"""

from __future__ import annotations

from typing import Any, Callable

import numpy as np

from ..errors import ParameterError
from ..sim.pushes import DIRECTIONS, Push

__all__ = ["side_push_gait", "IMPULSES_NS", "PUSH_TIME_S", "REST_AFTER_S", "TARGETS", "EVALUATION_TARGETS",
           "evaluation_targets", "trace", "lift_offs", "path_length",
           "flights", "at_rest", "high_frequency_share", "asymmetry", "quality", "targets", "make_env",
           "FLOOR_IMPULSE_NS", "SWEEP_IMPULSES_NS", "standing_height", "com_travel", "rest_mask", "rest_time", "com_peak", "floor_block", "step_sweep",
           "SHIPPING_TARGETS", "shipping_targets", "fall_anatomy", "push_duration"]

#: The pelvis pushes of the quality block (N s): small, medium (about the PD hold's forward limit)
#: and large (twice it).
IMPULSES_NS: dict[str, float] = {"small": 30.0, "medium": 60.0, "large": 90.0}
PUSH_TIME_S = 1.0  # s after the reset
REST_AFTER_S = 3.0  # s after the push
CONTACT_N = 1.0  # N: a loaded foot
REST_COM_SPEED = 0.05  # m/s
REST_SOLE_SPEED = 0.02  # m/s
#: The push (N s) whose CoM excursion is the decoder's noise floor (issue 46: <= 1.5 cm per axis).
FLOOR_IMPULSE_NS = 5.0
#: The impulses (N s) of the steps-against-impulse sweep, forward and backward.
SWEEP_IMPULSES_NS = tuple(float(j) for j in range(0, 201, 20))
SWEEP_DIRECTIONS = ("forward", "backward")

#: Issue 35's targets for a policy that balances like the paper's.
TARGETS: dict[str, str] = {
    "quiet_lift_offs": "no foot leaves the ground in 10 s unpushed",
    "quiet_sole_travel_m": "soles move < 1 cm in 10 s unpushed",
    "quiet_pelvis_travel_m": "pelvis moves < 3 cm in 10 s unpushed",
    "no_step_where_pd_stands": "no lift-off for the pushes the PD hold survives",
    "flight_share": "flights in <= 10 % of the push trials",
    "at_rest_share": "at rest 3 s after every survived push",
    "max_impulse_sagittal": "max impulse forward and backward >= 2 x the PD hold's",
    "max_impulse_lateral": "max impulse left and right >= the PD hold's",
}


def trace(policy: Callable[[np.ndarray], np.ndarray], env, pushes: list[Push], duration_s: float,
          seed: int = 0) -> dict[str, Any]:
    """One episode at the policy rate: ``t`` (s), ``contact`` (n x 2, bool), ``soles`` (n x 2 x 3, m),
    ``sole_speed`` (n x 2, m/s), ``pelvis`` (n x 3), ``com_vel`` (n x 3), ``q_target`` (n x 11, rad),
    and ``fell``. Row 0 is the state after the reset."""
    obs, info = env.reset(seed=seed, options={"pushes": pushes})
    rows = [info]
    fell = False
    for _ in range(int(round(duration_s * env.config.policy_hz))):
        obs, _, terminated, _, info = env.step(np.clip(np.nan_to_num(policy(obs)), -1.0, 1.0))
        rows.append(info)
        if terminated:
            fell = True
            break
    return {"t": np.array([r["t"] for r in rows]),
            "contact": np.array([np.asarray(r["contact_force"]) > CONTACT_N for r in rows]),
            "soles": np.array([[r["left_foot"], r["right_foot"]] for r in rows]),
            "sole_speed": np.array([[np.linalg.norm(r["left_foot_vel"]), np.linalg.norm(r["right_foot_vel"])]
                                    for r in rows]),
            "pelvis": np.array([r["pelvis"] for r in rows]), "com_vel": np.array([r["com_vel"] for r in rows]),
            "com": np.array([r["com"] for r in rows]),
            "q_target": np.array([r["q_target"] for r in rows]), "fell": fell}


def lift_offs(contact: np.ndarray) -> int:
    """The number of lift-offs in ``contact`` (n x 2 bool): loaded at one sample, unloaded at the next."""
    c = np.asarray(contact, dtype=bool)
    return int(np.sum(c[:-1] & ~c[1:]))


def path_length(xyz: np.ndarray) -> float:
    """The horizontal path length (m) of positions ``xyz`` (n x 3), summed over any middle axes."""
    d = np.diff(np.asarray(xyz)[..., :2], axis=0)
    return float(np.linalg.norm(d, axis=-1).sum())


def flights(contact: np.ndarray, min_samples: int = 2) -> int:
    """Runs of at least ``min_samples`` consecutive samples with both feet unloaded."""
    off = ~np.asarray(contact, dtype=bool).any(axis=1)
    runs, n = 0, 0
    for o in off:
        n = n + 1 if o else 0
        if n == min_samples:
            runs += 1
    return runs


def side_push_gait(policy: Callable[[np.ndarray], np.ndarray], env, impulses_ns, direction_deg: float = 90.0,
                   seeds: int = 3, after_s: float = 4.0, push_time_s: float = 0.5) -> list[dict[str, Any]]:
    """How the policy takes a pelvis push of each impulse (N s) towards ``direction_deg`` (90: a force
    to the left), one row per impulse and seed (the evaluation's seeds and onsets): ``survived``,
    ``lift_offs``, ``flights`` (both feet off for 2+ samples), ``crossed_samples`` (samples with the
    left sole right of the right one), ``stance_width_max_m`` and the pelvis's sideways travel (m).
    A linear inverted pendulum bound holds the CoP on a standing sole; a policy that hops or crosses
    its legs is outside its model."""
    rows = []
    for j in impulses_ns:
        for seed in range(seeds):
            push = Push(float(j), direction_deg, "pelvis", push_time_s + 0.013 * seed)
            tr = trace(policy, env, [push], push.time_s + after_s, seed=seed)
            lateral = tr["soles"][:, 0, 1] - tr["soles"][:, 1, 1]
            rows.append({"impulse_ns": float(j), "seed": seed, "survived": not tr["fell"],
                         "lift_offs": lift_offs(tr["contact"]), "flights": flights(tr["contact"]),
                         "crossed_samples": int(np.sum(lateral < 0.0)), "stance_width_max_m": float(lateral.max()),
                         "pelvis_travel_m": float(abs(tr["pelvis"][-1, 1] - tr["pelvis"][0, 1]))})
    return rows


def at_rest(tr: dict[str, Any], t_s: float) -> bool:
    """Whether the robot of trace ``tr`` rests at time ``t_s`` (the module docstring's criterion)."""
    i = int(np.argmin(np.abs(tr["t"] - t_s)))
    if tr["fell"] or abs(tr["t"][i] - t_s) > 0.05:
        return False
    return bool(tr["contact"][i].all() and np.linalg.norm(tr["com_vel"][i][:2]) < REST_COM_SPEED
                and tr["sole_speed"][i].max() < REST_SOLE_SPEED)


def standing_height(tr: dict[str, Any]) -> float | None:
    """The policy's own standing CoM height (m): the mean CoM height over the second half of an
    unpushed trace ``tr`` (the first half settles); ``None`` where it fell. The paper's ``z_f``
    regulates "the CoM height to its nominal position": a decoding of this policy reads it here."""
    if tr["fell"] or not len(tr["com"]):
        return None
    com = np.asarray(tr["com"])
    return float(com[len(com) // 2:, 2].mean())


def com_travel(tr: dict[str, Any]) -> list[float]:
    """The CoM's peak-to-peak excursion (m) per axis (x, y, z) over an unpushed trace's second half:
    the stance's own sway, the floor under any push's displacement."""
    com = np.asarray(tr["com"])
    half = com[len(com) // 2:]
    return [float(v) for v in (half.max(axis=0) - half.min(axis=0))] if len(half) else [0.0, 0.0, 0.0]


def rest_mask(tr: dict[str, Any]) -> np.ndarray:
    """Per sample of trace ``tr``, whether the robot rests (the module docstring's criterion)."""
    return (np.asarray(tr["contact"]).all(axis=1) & (np.linalg.norm(np.asarray(tr["com_vel"])[:, :2], axis=1) < REST_COM_SPEED)
            & (np.asarray(tr["sole_speed"]).max(axis=1) < REST_SOLE_SPEED))


def rest_time(tr: dict[str, Any], push_time_s: float) -> float | None:
    """Seconds from ``push_time_s`` to the first sample after it from which trace ``tr`` rests at
    every sample to its end; ``None`` where it fell or never settles."""
    if tr["fell"]:
        return None
    t, ok = np.asarray(tr["t"]), rest_mask(tr)
    after = t >= push_time_s
    if not ok[-1] or not after.any():
        return None
    first = len(ok) - int(np.argmin(ok[::-1])) if not ok.all() else 0  # start of the final run at rest
    first = max(first, int(np.argmax(after)))
    return float(t[first] - push_time_s)


def com_peak(tr: dict[str, Any], push_time_s: float) -> list[float]:
    """The CoM's peak displacement (m) per axis (x, y, z) after ``push_time_s`` from its position at
    the last sample before it."""
    t, com = np.asarray(tr["t"]), np.asarray(tr["com"])
    i0 = max(int(np.searchsorted(t, push_time_s)) - 1, 0)
    return [float(v) for v in np.abs(com[i0 + 1:] - com[i0]).max(axis=0)]


def push_duration(env) -> float:
    """The length (s) of a push in ``env``: its lab configuration's ``push_duration_s``, else the study's 0.1 s."""
    lab = getattr(env, "lab", None)
    return lab.push_duration_s if lab is not None else 0.1  # each preset's own push length


def floor_block(policy: Callable[[np.ndarray], np.ndarray], env, impulse_ns: float = FLOOR_IMPULSE_NS,
                after_s: float = REST_AFTER_S) -> dict[str, Any]:
    """The CoM's peak displacement (m) in the ``after_s`` after a pelvis push of ``impulse_ns`` from
    each of the four sides, per side and axis, and per axis the largest over the sides (``peak_m``)."""
    per = {}
    for name, deg in DIRECTIONS.items():
        tr = trace(policy, env, [Push(float(impulse_ns), deg, "pelvis", PUSH_TIME_S, push_duration(env))],
                   PUSH_TIME_S + after_s)
        per[name] = {"survived": not tr["fell"], "peak_m": com_peak(tr, PUSH_TIME_S)}
    peak = np.max([v["peak_m"] for v in per.values()], axis=0)
    return {"impulse_ns": float(impulse_ns), "after_s": after_s, "by_direction": per,
            "peak_m": dict(zip("xyz", (float(v) for v in peak)))}


def step_sweep(policy: Callable[[np.ndarray], np.ndarray], env, impulses_ns=SWEEP_IMPULSES_NS,
               directions=SWEEP_DIRECTIONS, after_s: float = REST_AFTER_S) -> list[dict[str, Any]]:
    """Steps against impulse: one row per pelvis push of each of ``impulses_ns`` (N s) towards each of
    ``directions`` (names of :data:`~vpush_lib.sim.pushes.DIRECTIONS`): survived, ``steps`` (lift-offs),
    flights, at rest ``after_s`` later, and the time to rest (s; ``None``: fell or never settled)."""
    rows = []
    for name in directions:
        for j in impulses_ns:
            tr = trace(policy, env, [Push(float(j), DIRECTIONS[name], "pelvis", PUSH_TIME_S, push_duration(env))],
                       PUSH_TIME_S + after_s)
            rows.append({"impulse_ns": float(j), "direction": name, "survived": not tr["fell"],
                         "steps": lift_offs(tr["contact"]), "flights": flights(tr["contact"]),
                         "at_rest": at_rest(tr, PUSH_TIME_S + after_s), "rest_time_s": rest_time(tr, PUSH_TIME_S)})
    return rows


def fall_anatomy(tr: dict[str, Any], push_time_s: float, direction_deg: float = 0.0) -> dict[str, Any]:
    """How the episode of trace ``tr`` (:func:`trace`) ended after the push at ``push_time_s`` (s)
    towards ``direction_deg`` (the force's heading): ``fell``; ``fell_after_s`` (s from the push to the
    fall; ``None``: it stood); ``lift_offs`` after the push (:func:`lift_offs`); ``first_lift_after_s``
    (s from the push to the first lift-off; ``None``: none); ``longest_step_m``: the largest
    displacement of a sole along the push from a lift-off to its next touch-down (m; 0 without a
    completed step, < 0 a step against the push); ``both_loaded_at_end`` (both feet loaded at the last
    sample: a fall without a step ends so); ``loaded_sole_rise_m``: the largest rise (m) of a sole's
    reference point above its height at the push while that foot stays loaded (a foot tipping onto an
    edge of its sole); ``com_travel_m``: the CoM's horizontal displacement from the push to the last
    sample (m)."""
    t = np.asarray(tr["t"], dtype=float)
    i0 = int(np.searchsorted(t, push_time_s))
    if i0 >= len(t):
        raise ParameterError(f"fall_anatomy: push_time_s={push_time_s} is out of range: allowed up to the trace's end, {t[-1]:.3f} s")
    contact, soles, com = np.asarray(tr["contact"], bool), np.asarray(tr["soles"], float), np.asarray(tr["com"], float)
    u = np.array([np.cos(np.radians(direction_deg)), np.sin(np.radians(direction_deg))])
    rise = (soles[i0:, :, 2] - soles[i0, :, 2]) * contact[i0:]
    first, longest = None, 0.0
    for foot in (0, 1):
        lifted = None
        for i in range(max(i0, 1), len(t)):
            if contact[i - 1, foot] and not contact[i, foot]:
                lifted = i - 1
                first = t[i] - push_time_s if first is None else min(first, t[i] - push_time_s)
            elif lifted is not None and not contact[i - 1, foot] and contact[i, foot]:
                step = float((soles[i, foot, :2] - soles[lifted, foot, :2]) @ u)
                longest = step if abs(step) > abs(longest) else longest
                lifted = None
    return {"fell": bool(tr["fell"]), "fell_after_s": float(t[-1] - push_time_s) if tr["fell"] else None,
            "lift_offs": lift_offs(contact[i0:]), "first_lift_after_s": None if first is None else float(first),
            "longest_step_m": longest, "both_loaded_at_end": bool(contact[-1].all()),
            "loaded_sole_rise_m": float(max(0.0, rise.max())),
            "com_travel_m": float(np.linalg.norm(com[-1, :2] - com[i0, :2]))}


def high_frequency_share(q_target: np.ndarray, rate_hz: float, cutoff_hz: float = 2.0) -> float:
    """The share of the power of the joint targets (n x 11) above ``cutoff_hz``: each joint's mean
    removed, the one-sided periodogram summed over joints; 0 for constant targets."""
    x = np.asarray(q_target, dtype=float)
    x = x - x.mean(axis=0)
    power = np.abs(np.fft.rfft(x, axis=0)) ** 2
    f = np.fft.rfftfreq(len(x), 1.0 / rate_hz)
    total = float(power[1:].sum())
    return 0.0 if total <= 1e-20 else float(power[f > cutoff_hz].sum() / total)


def asymmetry(max_impulse_ns: dict[str, float]) -> float:
    """``|J_left - J_right| / max(J_left, J_right)`` of a max-impulse table (N s)."""
    left, right = float(max_impulse_ns["left"]), float(max_impulse_ns["right"])
    return 0.0 if max(left, right) <= 0 else abs(left - right) / max(left, right)


def quality(policy: Callable[[np.ndarray], np.ndarray], env, impulses: dict[str, float] | None = None,
            stance_s: float = 10.0, max_impulse_ns: dict[str, float] | None = None) -> dict[str, Any]:
    """The quality block of one policy on ``env`` (the module docstring): the quiet stance, then a
    pelvis push of each of ``impulses`` in each direction at :data:`PUSH_TIME_S`, watched until
    :data:`REST_AFTER_S` after it. ``max_impulse_ns`` (the evaluation's) adds the asymmetry."""
    impulses = IMPULSES_NS if impulses is None else impulses
    rate = float(env.config.policy_hz)
    quiet = trace(policy, env, [], stance_s)
    out: dict[str, Any] = {
        "quiet_stance": {"duration_s": stance_s, "survived": not quiet["fell"], "lift_offs": lift_offs(quiet["contact"]),
                         "sole_travel_m": path_length(quiet["soles"]), "pelvis_travel_m": path_length(quiet["pelvis"]),
                         "flights": flights(quiet["contact"]), "com_height_m": standing_height(quiet),
                         "com_travel_m": com_travel(quiet)},
        "pushes": {}, "impulses_ns": dict(impulses), "push_time_s": PUSH_TIME_S, "rest_after_s": REST_AFTER_S,
    }
    duration = push_duration(env)
    targets_q = [quiet["q_target"]]
    n_flight = n_trials = 0
    for size, j in impulses.items():
        for name, deg in DIRECTIONS.items():
            tr = trace(policy, env, [Push(float(j), deg, "pelvis", PUSH_TIME_S, duration)], PUSH_TIME_S + REST_AFTER_S)
            k = flights(tr["contact"])
            out["pushes"][f"{size}_{name}"] = {
                "impulse_ns": float(j), "direction": name, "survived": not tr["fell"],
                "lift_offs": lift_offs(tr["contact"]), "sole_travel_m": path_length(tr["soles"]),
                "flights": k, "at_rest": at_rest(tr, PUSH_TIME_S + REST_AFTER_S),
                "rest_time_s": rest_time(tr, PUSH_TIME_S)}
            n_trials += 1
            n_flight += k > 0
            targets_q.append(tr["q_target"])
    out["flight_share"] = n_flight / n_trials if n_trials else 0.0
    out["high_frequency_share"] = float(np.mean([high_frequency_share(q, rate) for q in targets_q if len(q) > 8]))
    out["noise_floor"] = floor_block(policy, env)
    out["step_sweep"] = step_sweep(policy, env)
    if max_impulse_ns is not None:
        out["max_impulse_ns"] = dict(max_impulse_ns)
        out["asymmetry"] = asymmetry(max_impulse_ns)
    return out


def targets(q: dict[str, Any], pd: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """Each of :data:`TARGETS` for the quality block ``q``, against the PD hold's block ``pd`` on the
    same environment: ``{"value": ..., "met": bool, "target": text}``."""
    quiet = q["quiet_stance"]
    pd_stands = [k for k, v in pd["pushes"].items() if v["survived"] and v["lift_offs"] == 0]
    stepped = [k for k in pd_stands if q["pushes"][k]["lift_offs"] > 0 or not q["pushes"][k]["survived"]]
    survived = [v for v in q["pushes"].values() if v["survived"]]
    rest = float(np.mean([v["at_rest"] for v in survived])) if survived else 0.0
    out = {
        "quiet_lift_offs": (quiet["lift_offs"], quiet["lift_offs"] == 0),
        "quiet_sole_travel_m": (quiet["sole_travel_m"], quiet["sole_travel_m"] < 0.01),
        "quiet_pelvis_travel_m": (quiet["pelvis_travel_m"], quiet["pelvis_travel_m"] < 0.03),
        "no_step_where_pd_stands": (f"{len(pd_stands) - len(stepped)} of {len(pd_stands)}", not stepped),
        "flight_share": (q["flight_share"], q["flight_share"] <= 0.10),
        "at_rest_share": (rest, rest == 1.0),
    }
    if "max_impulse_ns" in q and "max_impulse_ns" in pd:
        mi, pm = q["max_impulse_ns"], pd["max_impulse_ns"]
        sag = min(mi["forward"] / max(pm["forward"], 1e-9), mi["backward"] / max(pm["backward"], 1e-9))
        lat = min(mi["left"] / max(pm["left"], 1e-9), mi["right"] / max(pm["right"], 1e-9))
        out["max_impulse_sagittal"] = (sag, sag >= 2.0)
        out["max_impulse_lateral"] = (lat, lat >= 1.0)
    return {k: {"value": v, "met": bool(ok), "target": TARGETS[k]} for k, (v, ok) in out.items()}


#: Issue 35's targets read from the rest of ``evaluation.json`` (:func:`evaluation_targets`).
EVALUATION_TARGETS: dict[str, str] = {
    "steps_grow_with_impulse": "lift-offs grow with the impulse, at most 2 (survived pushes; the small push survived)",
    "shin_push_stepping": "the untrained 108 N s shin push survived by stepping",
    "drop_lands": "the 0.55 m drop lands",
    "noise_stands": "stands unpushed under observation noise wherever the PD hold does",
}


def evaluation_targets(ev: dict[str, Any], who: str = "policy") -> dict[str, dict[str, Any]]:
    """Each of :data:`EVALUATION_TARGETS` for ``who`` (``"policy"`` or ``"pd_baseline"``) of the
    evaluation record ``ev``: ``{"value", "met", "target"}``; a test the record lacks is left out (the
    quality pushes, the shin push, the drop: ``None`` where it was not run; the noise sweep: policy only)."""
    out: dict[str, tuple[Any, bool]] = {}
    q = (ev.get("quality") or {}).get("policy" if who == "policy" else "pd_hold")
    if q:
        per, ok, by_dir = [], True, {}
        for r in q["pushes"].values():
            by_dir.setdefault(r["direction"], []).append(r)
        for d in ("forward", "left", "backward", "right"):
            runs = sorted(by_dir.get(d, []), key=lambda r: r["impulse_ns"])  # small, medium, large
            if not runs:
                continue
            lifts = [r["lift_offs"] for r in runs if r["survived"]]
            ok &= all(a <= b for a, b in zip(lifts, lifts[1:]))  # more lift-offs for a larger push, never fewer
            ok &= all(n <= 2 for n in lifts) and runs[0]["survived"]  # <= 2 wherever it stands; the small push held
            per.append(f"{d} " + "/".join(str(r["lift_offs"]) if r["survived"] else "fell" for r in runs))
        out["steps_grow_with_impulse"] = ("; ".join(per), ok)
    block = ev.get(who) or {}
    shin = block.get("shin_push_108ns")
    if shin is not None:
        out["shin_push_stepping"] = (f"survived, {shin['steps']} steps" if shin["survived"] else "fell",
                                     bool(shin["survived"] and shin["steps"] >= 1))
    if "drop_0p55m" in block:
        drop = block["drop_0p55m"]
        out["drop_lands"] = ("not run" if drop is None else "landed" if drop["survived"] else "fell",
                             bool(drop and drop["survived"]))
    noise = ev.get("obs_noise")
    if noise and who == "policy" and "stands_where_pd_does" in noise:
        rate = noise["survival_rate"]["stance"]
        falls = [f"{lv:g}" for lv, p, b in zip(noise["levels"], rate["policy"], rate["pd_baseline"]) if p < b]
        out["noise_stands"] = ("falls at " + ", ".join(falls) if falls else "stands at every level",
                               bool(noise["stands_where_pd_does"]))
    return {k: {"value": v, "met": bool(met), "target": EVALUATION_TARGETS[k]} for k, (v, met) in out.items()}


def make_env(preset: str, **kw: Any):
    """The evaluation environment of a preset (:meth:`~vpush_lib.learning.presets.Preset.episode_env`):
    the study's :class:`ValkyriePushEnv` (``kw``: its EnvConfig fields) or the lab's
    :class:`~vpush_lib.envs.lab.LabPushEnv` (``kw``: LabConfig fields the policy trained with,
    :func:`vpush_lib.learning.policies.lab_overrides`; no training pushes)."""
    from .presets import get_preset

    return get_preset(preset).episode_env(**kw)


#: Issue 46's shipping targets: a policy that balances like the paper's (still unpushed, ankle and
#: hip for small pushes, one or two steps for large ones), read by :func:`shipping_targets`.
SHIPPING_TARGETS: dict[str, str] = {
    "quiet_lift_offs": "unpushed 10 s: no lift-off",
    "quiet_sole_travel_m": "unpushed 10 s: soles move < 1 cm",
    "quiet_pelvis_travel_m": "unpushed 10 s: pelvis moves <= 3 cm",
    "noise_floor_m": f"CoM peak displacement after a {FLOOR_IMPULSE_NS:g} N s push <= 1.5 cm per axis (m, x / y / z)",
    "small_pushes_no_lift": "30 N s from four sides: no lift-off",
    "steps_at_100ns": "at most 2 steps at 100 N s forward and backward, at rest 3 s after",
    "steps_grow_with_impulse": "steps grow with the impulse (0-200 N s forward and backward, survived pushes)",
    "flight_share": "flights in <= 10 % of the push trials",
    "max_impulse_sagittal": "max impulse forward and backward >= 2 x the lab PD hold's (ratio)",
    "max_impulse_lateral": "max impulse left and right >= 1.5 x the PD hold's (ratio)",
    "shin_push_stepping": EVALUATION_TARGETS["shin_push_stepping"],
    "drop_lands": EVALUATION_TARGETS["drop_lands"],
}


def shipping_targets(ev: dict[str, Any], who: str = "policy") -> dict[str, dict[str, Any]]:
    """Each of :data:`SHIPPING_TARGETS` for ``who`` (``"policy"`` or ``"pd_baseline"``) of the
    evaluation record ``ev``: ``{"value", "met", "target"}``; a measure the record lacks (an
    evaluation older than the measure) is left out."""
    out: dict[str, tuple[Any, bool]] = {}
    q = (ev.get("quality") or {}).get("policy" if who == "policy" else "pd_hold")
    if q:
        quiet = q["quiet_stance"]
        out["quiet_lift_offs"] = (quiet["lift_offs"], quiet["lift_offs"] == 0)
        out["quiet_sole_travel_m"] = (quiet["sole_travel_m"], quiet["sole_travel_m"] < 0.01)
        out["quiet_pelvis_travel_m"] = (quiet["pelvis_travel_m"], quiet["pelvis_travel_m"] <= 0.03)
        small = [v for v in q["pushes"].values() if v["impulse_ns"] == 30.0]
        if small:
            n = sum(v["survived"] and v["lift_offs"] == 0 for v in small)
            out["small_pushes_no_lift"] = (f"{n} of {len(small)}", n == len(small))
        trials = list(q["pushes"].values())
        if "noise_floor" in q:
            peak = q["noise_floor"]["peak_m"]
            out["noise_floor_m"] = (" / ".join(f"{peak[a]:.3f}" for a in "xyz"), max(peak.values()) <= 0.015)
        if "step_sweep" in q:
            sweep = q["step_sweep"]
            trials += sweep
            at100 = [r for r in sweep if r["impulse_ns"] == 100.0]
            out["steps_at_100ns"] = ("; ".join(f"{r['direction']} " + (f"{r['steps']} steps, " + ("at rest" if r["at_rest"] else "moving")
                                                                      if r["survived"] else "fell") for r in at100),
                                     bool(at100) and all(r["survived"] and r["steps"] <= 2 and r["at_rest"] for r in at100))
            per, ok = [], True
            for d in SWEEP_DIRECTIONS:
                steps = [r["steps"] for r in sorted(sweep, key=lambda r: r["impulse_ns"]) if r["direction"] == d and r["survived"]]
                ok &= all(a <= b for a, b in zip(steps, steps[1:]))
                per.append(f"{d} " + "/".join(map(str, steps)))
            out["steps_grow_with_impulse"] = ("; ".join(per), ok)
        share = float(np.mean([v["flights"] > 0 for v in trials])) if trials else 0.0
        out["flight_share"] = (share, share <= 0.10)
    mi = ev.get("max_impulse_ns") or {}
    if all(d in mi for d in ("forward", "backward", "left", "right")):
        def ratio(d):
            return mi[d][who] / max(mi[d]["pd_baseline"], 1e-9)
        sag, lat = min(ratio("forward"), ratio("backward")), min(ratio("left"), ratio("right"))
        out["max_impulse_sagittal"] = (sag, sag >= 2.0)
        out["max_impulse_lateral"] = (lat, lat >= 1.5)
    for k, v in evaluation_targets(ev, who).items():
        if k in SHIPPING_TARGETS and k not in out:  # the sweep's steps-against-impulse reading wins
            out[k] = (v["value"], v["met"])
    return {k: {"value": out[k][0], "met": bool(out[k][1]), "target": SHIPPING_TARGETS[k]} for k in SHIPPING_TARGETS if k in out}
