"""Evaluation of a balance policy (paper Sec. II-C): max impulse withstood, shin push, drop, quiet stance.

* Max impulse: the largest impulse (N s) of a pelvis push in each named direction below which
  every push is survived (an upward scan, then bisection of the last gap); a probe passes when the
  policy survives every one of ``seeds`` pushes (the push start shifts by 13 ms per seed, so the
  pushes meet the robot in different phases). The survival curve up to 250 N s is reported too.
* The 108 N s shin push of Fig. 5 (force backwards on the left shin) and the 0.55 m drop landing:
  survived or not, and the number of steps (touch-downs of a foot that moved more than 5 cm).
* Quiet stance: 10 s without a push; travel of each foot and of the pelvis (m).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from . import policies
from .env import ValkyriePushEnv
from .provenance import provenance, write_json
from .pushes import DIRECTIONS, Push


def run_episode(policy: policies.Policy, env: ValkyriePushEnv, pushes: list[Push], duration_s: float,
                seed: int = 0) -> dict[str, Any]:
    """Run one episode; returns survival, steps taken, the horizontal path length (``travel_m``) and
    the net horizontal displacement (``displacement_m``) of each foot and the pelvis, in m."""
    obs, info = env.reset(seed=seed, options={"pushes": pushes})
    start = {k: info[k].copy() for k in ("left_foot", "right_foot", "pelvis")}
    last = dict(start)
    travel = {k: 0.0 for k in start}
    contact_prev = info["contact"].copy()
    lift_pos = [start["left_foot"].copy(), start["right_foot"].copy()]
    steps = 0
    fell = False
    for _ in range(int(round(duration_s * env.config.policy_hz))):
        obs, _, terminated, _, info = env.step(np.clip(np.nan_to_num(policy(obs)), -1, 1))
        for k in travel:
            travel[k] += float(np.linalg.norm(info[k][:2] - last[k][:2]))
            last[k] = info[k].copy()
        for i, foot in enumerate(("left_foot", "right_foot")):
            if contact_prev[i] and not info["contact"][i]:
                lift_pos[i] = info[foot].copy()
            if not contact_prev[i] and info["contact"][i] and np.linalg.norm(info[foot][:2] - lift_pos[i][:2]) > 0.05:
                steps += 1
        contact_prev = info["contact"].copy()
        if terminated:
            fell = True
            break
    displacement = {k: float(np.linalg.norm(last[k][:2] - start[k][:2])) for k in start}
    return {"survived": not fell, "steps": steps, "travel_m": travel, "displacement_m": displacement,
            "t_end": float(info["t"])}


def survives(policy, env, impulse_ns: float, direction_deg: float, seeds: int, link: str = "pelvis",
             push_time_s: float = 0.5, after_s: float = 3.5) -> bool:
    """Whether the policy survives the push for every seed."""
    for s in range(seeds):
        push = Push(impulse_ns, direction_deg, link, push_time_s + 0.013 * s)
        if not run_episode(policy, env, [push], push.time_s + after_s, seed=s)["survived"]:
            return False
    return True


def survival_curve(policy, env, direction_deg: float, seeds: int = 3, step_ns: float = 10.0,
                   hi_ns: float = 250.0, link: str = "pelvis") -> dict[float, bool]:
    """Survival (every seed) at impulses ``step_ns, 2 step_ns, ..., hi_ns`` (N s)."""
    grid = np.arange(step_ns, hi_ns + 1e-9, step_ns)
    return {float(j): survives(policy, env, float(j), direction_deg, seeds, link) for j in grid}


def max_impulse(policy, env, direction_deg: float, seeds: int = 3, tol_ns: float = 5.0,
                hi_ns: float = 250.0, link: str = "pelvis", step_ns: float = 10.0) -> float:
    """Largest impulse (N s) below which every push is survived.

    Survival is not monotonic in the impulse (a policy may fail between its ankle and its stepping
    range and survive larger pushes), so the grid is scanned upwards to the first failure and the
    last gap is then bisected to ``tol_ns``.
    """
    if seeds < 1:
        raise ValueError(f"seeds must be >= 1, got {seeds}")
    return scan_max(lambda j: survives(policy, env, j, direction_deg, seeds, link), tol_ns, hi_ns, step_ns)


def scan_max(ok, tol_ns: float = 5.0, hi_ns: float = 250.0, step_ns: float = 10.0) -> float:
    """Largest impulse below which ``ok(impulse)`` holds: scan ``step_ns, 2 step_ns, ...`` up to the
    first failure, then bisect the last gap to ``tol_ns`` (N s)."""
    if tol_ns <= 0 or step_ns <= 0:
        raise ValueError(f"tol_ns and step_ns must be > 0, got {tol_ns}, {step_ns}")
    lo = 0.0
    for j in np.arange(step_ns, hi_ns + 1e-9, step_ns):
        if not ok(float(j)):
            hi = float(j)
            break
        lo = float(j)
    else:
        return lo
    while hi - lo > tol_ns:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    return lo


def evaluate(policy_spec: str | os.PathLike | None, seeds: int = 3, tol_ns: float = 5.0,
             directions: dict[str, float] | None = None, progress: bool = True) -> dict[str, Any]:
    """All evaluation numbers for one policy (``'pd'`` for the PD-hold baseline)."""
    from tqdm.auto import tqdm

    policy = policies.load(None if policy_spec is None else str(policy_spec))
    kw = policies.eval_env_kwargs(policy)
    env = ValkyriePushEnv(episode_s=30.0, **kw)
    directions = directions or DIRECTIONS
    out: dict[str, Any] = {"policy": policy.name, "policy_digest": policy.digest, "max_impulse_ns": {}}
    try:
        out["survival_curve"] = {}
        for name, deg in tqdm(directions.items(), desc="max impulse", disable=not progress):
            out["max_impulse_ns"][name] = max_impulse(policy, env, deg, seeds, tol_ns)
            out["survival_curve"][name] = survival_curve(policy, env, deg, seeds=1, step_ns=20.0)
        out["shin_push_108ns"] = run_episode(policy, env, [Push(108.0, 180.0, "leftKneePitchLink", 0.5)], 5.0)
        out["quiet_stance_10s"] = run_episode(policy, env, [], 10.0)
        out["small_pushes"] = {f"{j}Ns_{int(d)}deg": run_episode(policy, env, [Push(float(j), d, "pelvis", 0.5)], 4.0)
                               for j in (20, 40) for d in (0.0, 180.0)}
        drop_env = ValkyriePushEnv(episode_s=30.0, drop_height_m=0.55, **kw)
        try:
            out["drop_0p55m"] = run_episode(policy, drop_env, [], 4.0)
        finally:
            drop_env.close()
    finally:
        env.close()
    return out


def evaluate_policy_folder(policy: str | os.PathLike, out: str | os.PathLike | None = None, seeds: int = 3,
                           tol_ns: float = 5.0, baseline: bool = True) -> dict[str, Any]:
    """Evaluate a policy and (optionally) the PD baseline; writes ``evaluation.json`` with provenance."""
    result = {"policy": evaluate(policy, seeds, tol_ns)}
    if baseline:
        result["pd_baseline"] = evaluate("pd", seeds, tol_ns)
    result["max_impulse_ns"] = {k: {"policy": result["policy"]["max_impulse_ns"][k],
                                    **({"pd_baseline": result["pd_baseline"]["max_impulse_ns"][k]} if baseline else {})}
                                for k in result["policy"]["max_impulse_ns"]}
    if out is None and Path(str(policy)).is_dir():
        out = Path(policy) / "evaluation.json"
    if out is not None:
        write_json(out, provenance({"seeds": seeds, "tol_ns": tol_ns, "policy": str(policy)}, seed=0, **result))
    return result
