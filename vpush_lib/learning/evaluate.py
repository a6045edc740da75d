"""Evaluation of a balance policy (paper Sec. II-C): max impulse withstood, shin push, drop, quiet stance.

* Max impulse: the largest impulse (N s) of a pelvis push in each named direction below which
  every push is survived (an upward scan, then bisection of the last gap); a probe passes when the
  policy survives every one of ``seeds`` pushes (the push start shifts by 13 ms per seed, so the
  pushes meet the robot in different phases). The survival curve up to 250 N s is reported too.
* The 108 N s shin push of Fig. 5 (force backwards on the left shin) and the 0.55 m drop landing:
  survived or not, and the number of steps (touch-downs of a foot that moved more than 5 cm).
* Quiet stance: 10 s without a push; travel of each foot and of the pelvis (m).
* Observation noise (:func:`obs_noise_sweep`): survival of the quiet stance and of a moderate push
  with Gaussian noise of each level added to every raw observation channel before the 10 Hz filter,
  for the paper's claim that the policy copes with "large sensor noises due to the filtering".
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from ..envs.observation import ButterworthFilter, obs_slices
from ..envs.push_env import ValkyriePushEnv
from ..errors import MissingInputError, ParameterError
from ..provenance import provenance, write_json
from ..sim.pushes import DIRECTIONS, Push
from . import policies
from .presets import get_preset

__all__ = ["run_episode", "survives", "survival_curve", "max_impulse", "scan_max", "NOISE_LEVELS",
           "filtered_noise_gain", "obs_noise_sweep", "absorbed_up_to", "obs_noise_comparison", "noise_diagnosis",
           "eval_env", "evaluate", "evaluate_policy_folder", "quality_block", "add_obs_noise", "add_quality", "add_drop", "drop", "DROP_HEIGHT_M"]


#: The drop test's height (m), the paper's 0.55 m (Sec. II-C).
DROP_HEIGHT_M = 0.55


def run_episode(policy: policies.Policy, env: ValkyriePushEnv, pushes: list[Push], duration_s: float,
                seed: int = 0, options: dict[str, Any] | None = None) -> dict[str, Any]:
    """Run one episode (``options`` beside ``pushes`` go to ``env.reset``, e.g. the lab preset's
    ``drop_height_m``); returns survival, steps taken, the horizontal path length (``travel_m``) and
    the net horizontal displacement (``displacement_m``) of each foot and the pelvis, in m."""
    obs, info = env.reset(seed=seed, options={**(options or {}), "pushes": pushes})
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
        raise ParameterError(f"seeds must be >= 1, got {seeds}")
    return scan_max(lambda j: survives(policy, env, j, direction_deg, seeds, link), tol_ns, hi_ns, step_ns)


def scan_max(ok, tol_ns: float = 5.0, hi_ns: float = 250.0, step_ns: float = 10.0) -> float:
    """Largest impulse below which ``ok(impulse)`` holds: scan ``step_ns, 2 step_ns, ...`` up to the
    first failure, then bisect the last gap to ``tol_ns`` (N s)."""
    if tol_ns <= 0 or step_ns <= 0:
        raise ParameterError(f"tol_ns and step_ns must be > 0, got {tol_ns}, {step_ns}")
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


#: Default observation-noise levels of :func:`obs_noise_sweep` (std, in each channel's own units).
NOISE_LEVELS: tuple[float, ...] = (0.0, 0.01, 0.02, 0.05, 0.1, 0.2)


def filtered_noise_gain(filter_hz: float | None, sense_hz: float) -> float:
    """Std of the filter's output per unit std of white noise at its input: ``sqrt(sum h_k^2)`` of
    the first-order Butterworth's impulse response at ``sense_hz`` (1 without a filter). The noise a
    policy sees after the filter is the sweep's level times this (0.495 for 10 Hz at 100 Hz sampling,
    0.243 at 500 Hz: the same per-sample level is 2.0 times weaker after the filter at 500 Hz)."""
    if not filter_hz:
        return 1.0
    f = ButterworthFilter(filter_hz, sense_hz, 1)
    # h_0 = b0, h_k = (b1 - a1 b0) (-a1)^(k-1): sum h^2 = b0^2 + (b1 - a1 b0)^2 / (1 - a1^2)
    return float(np.sqrt(f.b0 ** 2 + (f.b1 - f.a1 * f.b0) ** 2 / (1.0 - f.a1 ** 2)))


def obs_noise_sweep(policy_spec: str | os.PathLike | None, levels=NOISE_LEVELS, seeds: int = 3,
                    stance_s: float = 10.0, push_ns: float = 40.0, push_deg: float = 0.0,
                    after_s: float = 3.5, progress: bool = True) -> dict[str, Any]:
    """Survival under observation noise for one policy (``'pd'`` for the PD-hold baseline).

    For each level ``sigma`` of ``levels`` the evaluation environment (:func:`policies.eval_env_kwargs`:
    the policy's own ``sense_hz`` and filter) adds Gaussian noise of std ``sigma`` to each of the 47 raw
    observation channels at every sensing instant, in the channel's own units (rad, rad/s, m/s, m,
    body weights), before the first-order Butterworth (``EnvConfig.obs_noise_std``). Two trials per
    seed ``s = 0 .. seeds-1`` (the noise is drawn from the episode's generator, seeded by ``s``):

    * ``stance``: ``stance_s`` seconds without a push;
    * ``push``: a pelvis push of ``push_ns`` N s in force direction ``push_deg`` at
      ``0.5 + 0.013 s`` s, run ``after_s`` s past it (as in :func:`survives`).

    Returns ``{"levels", "stance": {"survived": [[per seed] per level], "rate": [per level],
    "t_end": [[...]]}, "push": {...}, "filtered_noise_gain"}``; ``filtered_noise_gain`` (see
    :func:`filtered_noise_gain`) turns a level into the std the policy sees after the filter. The
    PD baseline holds the nominal pose without reading the observation, so it survives every level
    that it survives without noise.
    """
    from tqdm.auto import tqdm

    levels = [float(x) for x in levels]
    if not levels or any(not np.isfinite(x) or x < 0 for x in levels):
        raise ParameterError(f"noise levels must be finite numbers >= 0, got {levels}")
    if seeds < 1:
        raise ParameterError(f"seeds must be >= 1, got {seeds}")
    policy = policies.load(None if policy_spec is None else str(policy_spec))
    preset = get_preset(policy.preset)
    kw = preset.sensing(policy)  # the lab samples at its PD's rate and filters at its own cut-off
    out: dict[str, Any] = {"policy": policy.name, "policy_digest": policy.digest, "levels": levels}
    trials = {"stance": {"survived": [], "t_end": []}, "push": {"survived": [], "t_end": []}}
    for sigma in tqdm(levels, desc=f"obs noise ({policy.name})", disable=not progress):
        env = preset.noise_env(policy, sigma, max(stance_s, 0.5 + 0.013 * seeds + after_s) + 1.0)
        try:
            runs = {"stance": [], "push": []}
            for s in range(seeds):
                runs["stance"].append(run_episode(policy, env, [], stance_s, seed=s))
                push = Push(push_ns, push_deg, "pelvis", 0.5 + 0.013 * s)
                runs["push"].append(run_episode(policy, env, [push], push.time_s + after_s, seed=s))
        finally:
            env.close()
        for name, rs in runs.items():
            trials[name]["survived"].append([r["survived"] for r in rs])
            trials[name]["t_end"].append([r["t_end"] for r in rs])
    for name, t in trials.items():
        t["rate"] = [float(np.mean(x)) for x in t["survived"]]
        out[name] = t
    out["filtered_noise_gain"] = filtered_noise_gain(kw.get("filter_hz", 10.0), kw["sense_hz"])
    out["sense_hz"] = kw["sense_hz"]
    return out


def absorbed_up_to(levels, rates) -> float | None:
    """The largest level up to which every rate equals the rate at the smallest level (the noise the
    filter absorbs); ``None`` without levels."""
    order = np.argsort(levels)
    if not len(order):
        return None
    ref, best = rates[order[0]], float(levels[order[0]])
    for i in order[1:]:
        if rates[i] != ref:
            break
        best = float(levels[i])
    return best


def obs_noise_comparison(policy_spec: str | os.PathLike | None, levels=NOISE_LEVELS, seeds: int = 3,
                         baseline: bool = True, progress: bool = True, **kw: Any) -> dict[str, Any]:
    """:func:`obs_noise_sweep` for a policy and (optionally) the PD baseline with the same seeds, plus
    the summary: per trial, the largest level the filter absorbs (:func:`absorbed_up_to`, the policy's
    survival equal to its noise-free one up to it) and whether the policy stands unpushed at every
    level where the PD baseline does (``stands_where_pd_does``). ``kw`` goes to the sweep."""
    out: dict[str, Any] = {"levels": [float(x) for x in levels], "seeds": seeds,
                           "trials": {"stance_s": kw.get("stance_s", 10.0), "push_ns": kw.get("push_ns", 40.0),
                                      "push_deg": kw.get("push_deg", 0.0), "push_link": "pelvis",
                                      "after_s": kw.get("after_s", 3.5)}}
    out["policy"] = obs_noise_sweep(policy_spec, levels, seeds, progress=progress, **kw)
    if baseline:  # the PD hold of the policy's own preset
        pd_spec = get_preset(policies.load(None if policy_spec is None else str(policy_spec)).preset).pd_spec
        out["pd_baseline"] = obs_noise_sweep(pd_spec, levels, seeds, progress=progress, **kw)
    lv = out["policy"]["levels"]
    out["absorbed_up_to"] = {name: absorbed_up_to(lv, out["policy"][name]["rate"]) for name in ("stance", "push")}
    out["survival_rate"] = {name: {"policy": out["policy"][name]["rate"],
                                   **({"pd_baseline": out["pd_baseline"][name]["rate"]} if baseline else {})}
                            for name in ("stance", "push")}
    if baseline:  # at every level, the policy's unpushed survival at least the baseline's
        out["stands_where_pd_does"] = bool(all(
            r_pol >= r_pd for r_pol, r_pd in zip(out["policy"]["stance"]["rate"], out["pd_baseline"]["stance"]["rate"])))
    return out


class _ChannelNoiseEnv(ValkyriePushEnv):
    """The evaluation environment with noise of a per-channel std ``channel_std`` (47 values, each
    channel's units) on every raw row before the filter, where ``EnvConfig.obs_noise_std`` is one
    number for all channels (a diagnostic of :func:`noise_diagnosis`; it overrides the private
    :meth:`ValkyriePushEnv._filtered_rows`, so it follows that method's contract)."""

    channel_std: np.ndarray = np.zeros(47)

    def _filtered_rows(self, rows: np.ndarray) -> np.ndarray:
        rows += self.np_random.normal(0.0, 1.0, rows.shape) * self.channel_std
        return self.filter.run(rows) if self.filter is not None else rows[-1].copy()


def noise_diagnosis(policy_spec: str | os.PathLike, seeds: int = 3, stance_s: float = 10.0,
                    levels=(0.01, 0.05), train_std_fractions=(0.1, 0.3, 1.0)) -> dict[str, Any]:
    """Which channels' noise fells the policy in the quiet stance (``stance_s`` s, seeds ``0..seeds-1``).

    One uniform std for all 47 channels (the sweep of :func:`obs_noise_sweep`) is a much larger noise
    for a channel that barely varies (the torso's lateral offset from the pelvis) than for a joint
    velocity, and the observation normaliser (``vecnormalize.pkl``) divides each channel by its
    training std. Cases: each level of ``levels`` on every channel except ``torso_pos`` and ``com_pos``,
    and on ``torso_pos`` alone; and noise of each fraction of ``train_std_fractions`` times each
    channel's training std (before the filter; only for a policy with a normaliser). Returns per case
    the per-channel std description, the survivals and end times, and the normaliser's ``train_std``."""

    policy = policies.load(str(policy_spec))
    kw = policies.eval_env_kwargs(policy)
    sl = obs_slices()
    cases: dict[str, np.ndarray] = {}
    for lvl in levels:
        m = np.full(47, float(lvl))
        m[sl["torso_pos"]] = m[sl["com_pos"]] = 0.0
        cases[f"{lvl:g} on all but torso_pos, com_pos"] = m
        m = np.zeros(47)
        m[sl["torso_pos"]] = float(lvl)
        cases[f"{lvl:g} on torso_pos only"] = m
    norm = getattr(policy, "norm", None)
    train_std = None
    if norm is not None:
        train_std = np.sqrt(norm.obs_rms.var + norm.epsilon)
        for frac in train_std_fractions:
            cases[f"{frac:g} x training std per channel"] = frac * train_std
    out: dict[str, Any] = {"policy_digest": policy.digest, "stance_s": stance_s, "seeds": seeds,
                           "train_std": None if train_std is None else train_std.tolist(), "cases": {}}
    for name, std in cases.items():
        env = _ChannelNoiseEnv(episode_s=stance_s + 1.0, **kw)
        env.channel_std = std
        try:
            runs = [run_episode(policy, env, [], stance_s, seed=s) for s in range(seeds)]
        finally:
            env.close()
        out["cases"][name] = {"survived": [r["survived"] for r in runs], "t_end": [r["t_end"] for r in runs],
                              "rate": float(np.mean([r["survived"] for r in runs]))}
    return out


def eval_env(policy: policies.Policy):
    """The environment ``policy`` is evaluated in: its preset's (:func:`vpush_lib.learning.quality.make_env`)
    with the settings it was trained with (the study's: its observation settings; the lab's: its
    LabConfig overrides, :func:`~vpush_lib.learning.policies.lab_overrides`) and ground truth on."""
    return get_preset(policy.preset).eval_env(policy)


def drop(policy: policies.Policy, env: ValkyriePushEnv) -> dict[str, Any]:
    """The drop test (:data:`DROP_HEIGHT_M`, 4 s, :func:`run_episode`): on the study's preset its
    standing pose that much higher in an environment of its own (``drop_height_m``), on the lab's the
    settled robot of ``env`` (its evaluation environment) lifted that much (``options``)."""
    return get_preset(policy.preset).drop(policy, env, DROP_HEIGHT_M, 4.0, run_episode)


def evaluate(policy_spec: str | os.PathLike | None, seeds: int = 3, tol_ns: float = 5.0,
             directions: dict[str, float] | None = None, progress: bool = True) -> dict[str, Any]:
    """All evaluation numbers for one policy (``'pd'`` for the PD-hold baseline)."""
    from tqdm.auto import tqdm

    policy = policies.load(None if policy_spec is None else str(policy_spec))
    env = eval_env(policy)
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
        out["drop_0p55m"] = drop(policy, env)
    finally:
        env.close()
    return out


def evaluate_policy_folder(policy: str | os.PathLike, out: str | os.PathLike | None = None, seeds: int = 3,
                           tol_ns: float = 5.0, baseline: bool = True,
                           noise_levels=NOISE_LEVELS) -> dict[str, Any]:
    """Evaluate a policy and (optionally) the PD baseline; writes ``evaluation.json`` with provenance.
    ``noise_levels`` (empty or ``None``: skipped) adds the observation-noise sweep under ``obs_noise``
    (:func:`obs_noise_comparison`, same seeds)."""
    pd_spec = get_preset(policies.load(str(policy)).preset).pd_spec
    result = {"policy": evaluate(policy, seeds, tol_ns)}
    if baseline:
        result["pd_baseline"] = evaluate(pd_spec, seeds, tol_ns)
    result["max_impulse_ns"] = {k: {"policy": result["policy"]["max_impulse_ns"][k],
                                    **({"pd_baseline": result["pd_baseline"]["max_impulse_ns"][k]} if baseline else {})}
                                for k in result["policy"]["max_impulse_ns"]}
    if noise_levels:
        result["obs_noise"] = obs_noise_comparison(policy, noise_levels, seeds, baseline=baseline)
    if baseline:
        result["quality"] = quality_block(policy, {k: v["policy"] for k, v in result["max_impulse_ns"].items()},
                                          {k: v["pd_baseline"] for k, v in result["max_impulse_ns"].items()})
    if out is None and Path(str(policy)).is_dir():
        out = Path(policy) / "evaluation.json"
    if out is not None:
        write_json(out, provenance({"seeds": seeds, "tol_ns": tol_ns, "policy": str(policy),
                                    "noise_levels": list(noise_levels or [])}, seed=0, **result))
    return result


def quality_block(policy: str | os.PathLike, max_impulse: dict[str, float] | None,
                  pd_max_impulse: dict[str, float] | None) -> dict[str, Any]:
    """The quality block of ``evaluation.json`` (:mod:`vpush_lib.learning.quality`): the policy and its
    preset's PD hold, and issue 35's targets. The study's PD hold runs in the policy's environment
    (its observation settings); the lab's in the preset's own, where its action holds the pose (a
    policy's ``action_mode`` changes what an action means, not what holding the pose does)."""
    from . import quality

    pol = policies.load(str(policy))
    pd = policies.load(get_preset(pol.preset).pd_spec)
    env = eval_env(pol)
    env_pd = eval_env(pd) if get_preset(pol.preset).pd_env_of_its_own else env
    try:
        q_pol = quality.quality(pol, env, max_impulse_ns=max_impulse)
        q_pd = quality.quality(pd, env_pd, max_impulse_ns=pd_max_impulse)
    finally:
        env.close()
        if env_pd is not env:
            env_pd.close()
    return {"preset": pol.preset, "policy": q_pol, "pd_hold": q_pd, "targets": quality.targets(q_pol, q_pd)}


def add_obs_noise(policy: str | os.PathLike, out: str | os.PathLike | None = None, noise_levels=NOISE_LEVELS,
                  seeds: int | None = None, baseline: bool = True, diagnosis: bool = False,
                  **kw: Any) -> dict[str, Any]:
    """Run :func:`obs_noise_comparison` and merge it, as ``obs_noise``, into an existing evaluation file
    (default ``<policy folder>/evaluation.json``) without touching its other keys or its provenance;
    the sweep carries its own provenance record under ``obs_noise["provenance"]``. ``seeds`` defaults to
    the file's ``params.seeds``. Refuses a file whose ``policy.policy_digest`` is not this policy's.
    ``diagnosis`` adds :func:`noise_diagnosis` (same seeds and stance) under ``obs_noise["diagnosis"]``."""
    import json

    path = Path(out) if out is not None else Path(policy) / "evaluation.json"
    if not path.is_file():
        raise MissingInputError(f"{path}: no evaluation file to add the noise sweep to (run vpush evaluate first)")
    record = json.loads(path.read_text())
    if seeds is None:
        seeds = int(record.get("params", {}).get("seeds", 3))
    digest = record.get("policy", {}).get("policy_digest")
    loaded = policies.load(str(policy))
    if digest is not None and digest != loaded.digest:
        raise ParameterError(f"{path} evaluates policy digest {digest}, but {policy} has digest {loaded.digest}")
    sweep = obs_noise_comparison(policy, noise_levels, seeds, baseline=baseline, **kw)
    if diagnosis:
        sweep["diagnosis"] = noise_diagnosis(policy, seeds, stance_s=kw.get("stance_s", 10.0))
    sweep["provenance"] = provenance({"policy": str(policy), "noise_levels": [float(x) for x in noise_levels],
                                      "seeds": seeds, "baseline": baseline, "diagnosis": diagnosis, **kw}, seed=0)
    record["obs_noise"] = sweep
    write_json(path, record)
    return sweep


def add_drop(policy: str | os.PathLike, out: str | os.PathLike | None = None) -> dict[str, Any]:
    """Run the 0.55 m drop (:data:`DROP_HEIGHT_M`, as :func:`evaluate` does) for the policy and its
    preset's PD hold, and merge each as ``drop_0p55m`` into the ``policy`` and ``pd_baseline`` blocks of
    an existing evaluation file (default ``<policy folder>/evaluation.json``), its other keys kept; the
    runs carry their own provenance under ``drop_provenance``. Refuses a file whose
    ``policy.policy_digest`` is not this policy's. Returns ``{"policy": ..., "pd_baseline": ...}``."""
    import json

    path = Path(out) if out is not None else Path(policy) / "evaluation.json"
    if not path.is_file():
        raise MissingInputError(f"{path}: no evaluation file to add the drop to (run vpush evaluate first)")
    record = json.loads(path.read_text())
    pol = policies.load(str(policy))
    digest = record.get("policy", {}).get("policy_digest")
    if digest is not None and digest != pol.digest:
        raise ParameterError(f"{path} evaluates policy digest {digest}, but {policy} has digest {pol.digest}")
    runs = {}
    for block, p in (("policy", pol), ("pd_baseline", policies.load(get_preset(pol.preset).pd_spec))):
        if block not in record:
            continue
        env = eval_env(p)
        try:
            runs[block] = record[block]["drop_0p55m"] = drop(p, env)
        finally:
            env.close()
    record["drop_provenance"] = provenance({"policy": str(policy), "drop_height_m": DROP_HEIGHT_M}, seed=0)
    write_json(path, record)
    return runs


def add_quality(policy: str | os.PathLike, out: str | os.PathLike | None = None) -> dict[str, Any]:
    """Measure :func:`quality_block` and merge it, as ``quality`` with its own provenance, into an
    existing evaluation file (default ``<policy folder>/evaluation.json``), its other keys untouched."""
    import json

    path = Path(out) if out is not None else Path(policy) / "evaluation.json"
    if not path.is_file():
        raise MissingInputError(f"{path}: no evaluation file to add the quality block to (run vpush evaluate first)")
    record = json.loads(path.read_text())
    digest = record.get("policy", {}).get("policy_digest")
    loaded = policies.load(str(policy))
    if digest is not None and digest != loaded.digest:
        raise ParameterError(f"{path} evaluates policy digest {digest}, but {policy} has digest {loaded.digest}")
    mi = record.get("max_impulse_ns", {})
    block = quality_block(policy, {k: v["policy"] for k, v in mi.items()} or None,
                          {k: v["pd_baseline"] for k, v in mi.items() if "pd_baseline" in v} or None)
    from .quality import IMPULSES_NS

    block["provenance"] = provenance({"policy": str(policy), "impulses_ns": IMPULSES_NS}, seed=0)
    record["quality"] = block
    write_json(path, record)
    return block
