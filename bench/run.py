"""`make bench`: throughput and solve-time benchmarks, written as JSON under bench/results/.

* env.json: policy steps/s of the environment and raw stepSimulation steps/s of the same model,
  measured in the same run (the ratio is the environment's overhead); the lab preset too.
* lab_hold.json: the lab preset's PD hold, standing and pushed, per torque path and joint-state filter.
* mjmpc.json: median solve time of the CVXPY reference and of the fast path (horizon 50), and of
  the step optimiser.
* wbc.json: median and p95 time of one whole-body controller tick (pinocchio terms + QP assembly
  + solve) on the locked model, on one standing state and over a pushed episode replayed, with
  the working set and with every row handed to DAQP.
* collect.json: trials/s of the collection with all local cores (written by bench/collect.py).
* exploration_noise.json: the unpushed robot under white PD-target noise (PD hold).
* policy_noise.json: the shipped policy under its own Gaussian exploration, per log-std profile.
* controller_pd.json: the engineered controller expressed as PD targets at a policy rate.
"""

from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
OUT = ROOT / "bench" / "results"


def _write(name: str, result: dict) -> None:
    from vpush_lib.provenance import provenance, write_json

    write_json(OUT / name, provenance({}, seed=0, **result))
    print(name, json.dumps(result, indent=1))


def timeit(fn, n: int) -> np.ndarray:
    out = np.empty(n)
    for i in range(n):
        t = time.perf_counter()
        fn()
        out[i] = time.perf_counter() - t
    return out


def bare_steps_per_s(env, m: int = 5000) -> float:
    """``stepSimulation`` calls per second on ``env``'s world with no torques (the bare denominator)."""
    import pybullet as p

    t = time.perf_counter()
    for _ in range(m):
        p.stepSimulation(physicsClientId=env.client)
    return m / (time.perf_counter() - t)


def bench_env() -> None:
    """Policy steps/s of the environment, and its physics-step rate against raw ``stepSimulation``.

    "Raw" is measured two ways in the same run: ``stepSimulation`` timed inside the environment's
    own steps (the same contacts and torques: the honest denominator), and a bare loop of
    ``stepSimulation`` on the same model with no torques (the robot sags; fewer contacts).

    Each setting runs twice in the same run: with the compiled PD loop (``sim/pdloop.c``; its
    ``stepSimulation`` calls are timed in C, around the server call alone) and with the
    interpreted one (``sim.compiled = False``; timed around pybullet's Python call)."""
    import pybullet as p

    from vpush_lib.envs.push_env import ValkyriePushEnv
    from vpush_lib.sim import world

    fast = world.compiled_module()

    def measure(env, n: int = 200, reps: int = 3, action=None) -> dict:
        real_step, spent = p.stepSimulation, [0.0]

        def timed(*a, **k):
            t0 = time.perf_counter()
            out = real_step(*a, **k)
            spent[0] += time.perf_counter() - t0
            return out

        runs = []  # the median over 3 runs of 200 policy steps (the other core is often busy)
        p.stepSimulation = timed
        try:
            for _ in range(reps):
                spent[0] = 0.0
                if fast is not None:
                    fast.step_time(True)
                t = time.perf_counter()
                act = np.zeros(11) if action is None else action
                for _ in range(n):
                    env.step(act)
                wall = time.perf_counter() - t
                runs.append((wall, spent[0] + (fast.step_time(True) if fast is not None else 0.0)))
        finally:
            p.stepSimulation = real_step
        ratios = [s_ / w_ for w_, s_ in runs]
        wall, stepping = runs[int(np.argsort(ratios)[reps // 2])]
        policy_steps = n / wall
        physics = policy_steps * env.substeps
        in_env_raw = n * env.substeps / stepping
        return {"policy_steps_per_s": policy_steps, "env_physics_steps_per_s": physics,
                "raw_stepSimulation_in_env_per_s": in_env_raw, "ratio_to_raw": physics / in_env_raw,
                "ratio_to_raw_runs": sorted(ratios)}

    res = {"compiled_available": fast is not None}
    for name, kw in (("training_100hz", dict(sense_hz=100.0, ground_truth=False)),
                     ("paper_500hz", dict(sense_hz=500.0, ground_truth=False)),
                     ("analysis_100hz_ground_truth", dict(sense_hz=100.0, ground_truth=True))):
        env = ValkyriePushEnv(episode_s=600.0, **kw)
        compiled = env.sim.compiled
        env.reset(seed=0)
        row = measure(env)
        env.sim.compiled = False
        env.reset(seed=0)
        row["interpreted"] = measure(env)
        env.sim.compiled = compiled
        row["compiled"] = compiled
        row["speedup_over_interpreted"] = row["policy_steps_per_s"] / row["interpreted"]["policy_steps_per_s"]
        env.reset(seed=0)
        bare = bare_steps_per_s(env)
        row.update(raw_stepSimulation_bare_per_s=bare, ratio_to_bare_raw=row["env_physics_steps_per_s"] / bare,
                   solver_iterations=env.config.solver_iterations)
        res[name] = row
        env.close()
    # the lab preset (vpush_lib.envs.lab): 1000 Hz physics, the PD at 500 Hz on Kalman estimates
    # through a velocity motor, the reward at every PD tick; the PD hold's action
    from vpush_lib.envs.lab import LabConfig, LabPushEnv

    env = LabPushEnv(LabConfig(pushes=[], ground_truth=False, episode_s=600.0))
    env.reset(seed=0)
    row = measure(env, action=env.hold_action)
    env.reset(seed=0)
    bare = bare_steps_per_s(env)
    row.update(raw_stepSimulation_bare_per_s=bare, ratio_to_bare_raw=row["env_physics_steps_per_s"] / bare,
               solver_iterations=env.lab.solver_iterations, compiled=False)
    res["lab_preset"] = row
    env.close()
    res["targets"] = {"policy_steps_per_s": 350, "ratio_to_raw": {"training_100hz": 0.80, "paper_500hz": 0.65,
                                                                  "lab_preset": 0.75}}
    _write("env.json", res)


def bench_lab_hold() -> None:
    """The lab preset's low level holding the nominal pose (``lab_protocol.md``'s last table): whether it
    stands 10 s unpushed, and the largest pelvis push (40 ms, 10 N s grid, pushed 1 s after the
    settled start, watched 3 s) it holds in each direction, for the velocity motor or raw torque,
    with or without the Kalman filters."""
    from vpush_lib.envs.lab import KalmanConfig, LabConfig, LabPushEnv
    from vpush_lib.sim.pushes import DIRECTIONS, Push

    res = {}
    for name, mode, kalman in (("velocity_motor_kalman", "velocity_motor", True), ("torque_kalman", "torque", True),
                               ("velocity_motor_raw", "velocity_motor", False), ("torque_raw", "torque", False)):
        env = LabPushEnv(LabConfig(pushes=[], ground_truth=False, torque_mode=mode, episode_s=60.0,
                                   kalman=KalmanConfig(enabled=kalman)))

        def run(pushes, n, env=env):
            _, info = env.reset(seed=0, options={"pushes": pushes})
            s0 = np.r_[info["left_foot"], info["right_foot"]]
            for _ in range(n):
                _, _, term, _, info = env.step(env.hold_action)
                if term:
                    return False, None
            return True, float(np.abs(np.r_[info["left_foot"], info["right_foot"]] - s0).max())

        stands, sole_move = run([], 250)
        row = {"stands_10s": stands, "sole_move_m": sole_move, "holds_ns": {}, "falls_at_ns": {}}
        for d, deg in DIRECTIONS.items():
            held, fell = 0.0, None
            for j in range(10, 160, 10) if stands else ():
                ok, _ = run([Push(float(j), deg, "pelvis", 1.0, 0.04)], 100)
                if not ok:
                    fell = float(j)
                    break
                held = float(j)
            row["holds_ns"][d], row["falls_at_ns"][d] = held, fell
        res[name] = row
        env.close()
    res["lab_protocol_probe"] = {"velocity_motor_kalman": {"holds_ns": {"forward": 60, "backward": 40, "left": 80,
                                                                         "right": 80}}}
    _write("lab_hold.json", res)


def bench_noise() -> None:
    """Why exploration is hard here: survival time and foot travel of the unpushed robot when its PD
    targets get white Gaussian noise at 25 Hz (the policy's exploration), 4 seeds x 5 s per level."""
    from vpush_lib.envs.push_env import ValkyriePushEnv

    env = ValkyriePushEnv(sense_hz=100.0, ground_truth=False, episode_s=5.0)
    scale = float(np.mean(env.action_scale))
    res = {}
    for std_rad in (0.01, 0.025, 0.05, 0.07, 0.1):
        runs = []
        for seed in range(4):
            _, info = env.reset(seed=seed)
            rng = np.random.default_rng(seed)
            start = np.r_[info["left_foot"][:2], info["right_foot"][:2]]
            t_end = 5.0
            for _ in range(125):
                _, _, term, _, info = env.step(rng.normal(0.0, std_rad / scale, 11))
                if term:
                    t_end = float(info["t"])
                    break
            feet = np.r_[info["left_foot"][:2], info["right_foot"][:2]] - start
            runs.append({"survived_s": t_end, "max_foot_move_m": float(max(np.linalg.norm(feet[:2]), np.linalg.norm(feet[2:])))})
        res[f"{std_rad:g}_rad"] = {"std_rad": std_rad, "runs": runs,
                                   "falls": sum(r["survived_s"] < 5.0 for r in runs),
                                   "mean_survived_s": float(np.mean([r["survived_s"] for r in runs]))}
    env.close()
    _write("exploration_noise.json", {"levels": res, "log_std_init_default_rad": scale * float(np.exp(-3.0))})


#: log-std profiles (torso, then one leg: hip roll, hip pitch, knee, ankle pitch, ankle roll)
NOISE_PROFILES = {"uniform_-3": [-3.0] * 6, "uniform_-2.5": [-2.5] * 6, "uniform_-2": [-2.0] * 6,
                  "legs_-2.5_ankles_-3.5": [-3.5, -3.5, -2.5, -2.5, -3.5, -4.0],
                  "legs_-2.3": [-3.5, -3.0, -2.3, -2.3, -3.5, -3.5]}


def bench_policy_noise() -> None:
    """The shipped policy, unpushed, acting with its Gaussian exploration at each log-std profile
    (action units; 1 unit = 0.5 rad): falls and survival time over 4 seeds x 5 s."""
    import torch

    from vpush_lib.envs.push_env import EnvConfig, ValkyriePushEnv
    from vpush_lib.learning.trpo import joint_log_std, load_policy

    model, norm, kw = load_policy(ROOT / "data" / "policy")
    env = ValkyriePushEnv(EnvConfig(**dict(kw, episode_s=5.0)))
    res = {}
    for name, prof in NOISE_PROFILES.items():
        with torch.no_grad():
            model.policy.log_std.copy_(torch.as_tensor(joint_log_std(prof)))
        model.set_random_seed(0)
        times = []
        for seed in range(4):
            obs, _ = env.reset(seed=seed)
            t_end = 5.0
            for _ in range(125):
                a, _ = model.predict(norm.normalize_obs(obs), deterministic=False)
                obs, _, term, _, info = env.step(a)
                if term:
                    t_end = float(info["t"])
                    break
            times.append(t_end)
        res[name] = {"log_std": prof, "survived_s": times, "falls": sum(t < 5.0 for t in times)}
    env.close()
    _write("policy_noise.json", {"profiles": res, "rad_per_unit": 0.5})


def bench_controller_pd() -> None:
    """The engineered controller's torques turned into PD targets once per policy period
    (``q + (tau + K_d qdot) / K_p``, the reference that gives its torque at that instant), at
    several policy rates: does the PD-target interface carry a recovery step?"""
    from vpush_lib.control.controller import ControllerParams, EngineeredController
    from vpush_lib.envs.push_env import ValkyriePushEnv
    from vpush_lib.sim.pushes import Push

    res = []
    for impulse, hz, ramp in ((70.0, 25.0, 1.0), (90.0, 25.0, 1.0), (90.0, 100.0, 0.0)):
        env = ValkyriePushEnv(sense_hz=100.0, episode_s=3.0, pushes=[Push(impulse, 0.0, "pelvis", 0.3)],
                              target_ramp=ramp, policy_hz=hz, action_scale=1.0)
        ctl = EngineeredController(env, ControllerParams(plan_every=1))
        _, info = env.reset(seed=0)
        ctl.reset()
        kp = np.asarray(env.config.kp)
        term = trunc = False
        while not (term or trunc):
            js = env.sim.joint_states()
            q, qd = np.array([s[0] for s in js]), np.array([s[1] for s in js])
            tau = np.clip(ctl.tick(info["t"]), -env.tau_max, env.tau_max)
            a = (q + (tau + np.asarray(env._kd_now) * qd) / kp - env.q_nominal) / env.action_scale
            _, _, term, trunc, info = env.step(np.clip(a, -1.0, 1.0))
        res.append({"impulse_ns": impulse, "policy_hz": hz, "target_ramp": ramp, "survived": not term,
                    "t_end_s": float(info["t"]), "steps": ctl.steps})
        env.close()
    wbc_eval = json.loads((ROOT / "data" / "results" / "wbc_eval.json").read_text())
    _write("controller_pd.json", {"cases": res, "action_scale_rad": 1.0,
                                  "torque_control_500hz_max_impulse_ns": wbc_eval["max_impulse_ns"],
                                  "torque_control_source": "data/results/wbc_eval.json"})


def bench_mjmpc() -> None:
    from vpush_lib.decoding import mjmpc
    from vpush_lib.decoding.mpc_loop import closed_loop
    from vpush_lib.decoding.step_optimizer import plan_step

    s0, dt, n = np.array([0.0, 0.5, 0.0]), 0.02, 50
    b = mjmpc.Bounds(x=(-1, 0.12), v=(-1, 1), a=(-3, 3), j=(-40, 40))
    bv = mjmpc.Bounds(v=(-1.0, 0.45))  # binds: the free plan from rest to 0.3 m in 1 s peaks at 0.56 m/s
    ref = mjmpc.CvxpyMJMPC(n * dt, dt, b)
    unb = float(np.median(timeit(lambda: mjmpc.solve(s0, 0.1, n * dt, dt), 2000)))
    pos = float(np.median(timeit(lambda: mjmpc.solve(s0, 0.1, n * dt, dt, b), 1000)))
    vel = float(np.median(timeit(lambda: mjmpc.solve(np.zeros(3), 0.3, n * dt, dt, bv), 1000)))
    cold = float(np.median(timeit(lambda: mjmpc.solve(np.zeros(3), 0.3, n * dt, dt, bv, warm=False), 300)))
    # closed loop (receding horizon, re-solved every step from the state it reached): warm starts
    # from the previous tick's active set, as in use
    t = time.perf_counter()
    closed_loop(np.zeros(3), 0.3, n * dt, dt, 2.0, bounds=bv, horizon="receding")
    loop = (time.perf_counter() - t) / int(round(2.0 / dt))
    res = {
        "horizon": n,
        "cvxpy_reference_median_s": float(np.median(timeit(lambda: ref.solve(s0, 0.1), 30))),
        "fast_path_unbounded_median_s": unb,
        "fast_path_bounds_active_median_s": pos,
        "fast_path_velocity_bound_binding_median_s": vel,
        "fast_path_velocity_bound_cold_median_s": cold,
        "closed_loop_receding_velocity_bound_per_solve_s": loop,
        "ratio_bounds_active_to_unbounded": pos / unb,
        "ratio_velocity_bound_to_unbounded": vel / unb,
        "ratio_velocity_bound_cold_to_unbounded": cold / unb,
        "ratio_closed_loop_per_solve_to_unbounded": loop / unb,
        "step_optimizer_median_s": float(np.median(timeit(
            lambda: plan_step([0.02, 0.0], [1.0, 0.1], [0.04, 0.138], [0.04, -0.138]), 2000))),
        "targets_s": {"fast_path": 50e-6, "step_optimizer": 0.3e-3},
        "targets": {"ratio_velocity_bound_to_unbounded": 3.0},
    }
    _write("mjmpc.json", res)


def bench_wbc() -> None:
    """One whole-body QP tick (pinocchio terms, compiled assembly, the working set's KKT solve or
    DAQP, check) against the pinocchio terms alone, in the same run: 3 rounds of 500 ticks on one
    standing state, each round's ratio of medians, with the tick's parts (assembly without the
    terms, DAQP alone on every row). Then the same over the 1500 ticks of a pushed episode of the
    engineered controller (80 N s forward, a step), replayed: the tick with the working set, the
    tick with every row handed to DAQP (``lazy_rows = False``), and the terms, each round's ratios,
    with the share of ticks that needed DAQP."""
    import copy

    import daqp

    from vpush_lib.control import wbc as wbc_module
    from vpush_lib.control.controller import EngineeredController
    from vpush_lib.control.wbc import Reference
    from vpush_lib.envs.push_env import ValkyriePushEnv
    from vpush_lib.sim.pushes import Push

    env = ValkyriePushEnv(sense_hz=100.0)
    ctl = EngineeredController(env)
    env.reset(seed=0)
    ctl.reset()
    s = ctl.read_state()
    w = ctl.wbc
    ref = Reference(com=w.com_of(s))
    w.solve(s, ref)  # compile (numba) and warm up
    rounds = []
    for _ in range(3):
        times = timeit(lambda: w.solve(s, ref), 500)
        terms = timeit(lambda: w.terms(s), 500)
        rounds.append((float(np.median(times)), float(np.median(terms)), float(np.percentile(times, 95))))
    t = w.terms(s)
    build = timeit(lambda: w.build(s, ref, t), 500)
    H, f, A, lo, hi, _ = w.build(s, ref, t)
    sense = w.sense
    qp = timeit(lambda: daqp.solve(H, f, A, hi, lo, sense), 500)
    # a pushed episode, replayed tick by tick
    ticks = []
    solve = w.solve
    w.solve = lambda s_, r_: (ticks.append((copy.deepcopy(s_), copy.deepcopy(r_))), solve(s_, r_))[1]
    for _ in ctl.episode([Push(80.0, 0.0, "pelvis", 0.5)], 3.0, seed=0):
        pass
    steps = int(ctl.steps)
    del w.solve
    env.close()
    calls = [0]

    def counted(*a, **k):
        calls[0] += 1
        return daqp.solve(*a, **k)

    def replay(lazy: bool) -> np.ndarray:
        w.lazy_rows = lazy
        out = np.empty(len(ticks))
        for i, (s_, r_) in enumerate(ticks):
            t0 = time.perf_counter()
            w.solve(s_, r_)
            out[i] = time.perf_counter() - t0
        return out

    def replay_terms() -> np.ndarray:
        out = np.empty(len(ticks))
        for i, (s_, _) in enumerate(ticks):
            t0 = time.perf_counter()
            w.terms(s_)
            out[i] = time.perf_counter() - t0
        return out

    replay(True)
    episode = []
    for _ in range(3):
        lazy, full, terms_e = np.median(replay(True)), np.median(replay(False)), np.median(replay_terms())
        episode.append((lazy / terms_e, full / terms_e, lazy, full, terms_e))
    wbc_module.daqp = type("counting", (), {"solve": staticmethod(counted)})
    try:
        replay(True)
    finally:
        wbc_module.daqp = daqp
    w.lazy_rows = True
    ratios = sorted(tk / tm for tk, tm, _ in rounds)
    mid = sorted(rounds, key=lambda r: r[0] / r[1])[1]
    e_mid = sorted(episode)[1]
    _write("wbc.json", {"tick_median_s": mid[0], "tick_p95_s": mid[2], "pinocchio_terms_median_s": mid[1],
                        "assembly_without_terms_median_s": float(np.median(build)),
                        "daqp_every_row_median_s": float(np.median(qp)), "model_dof": int(w.nv),
                        "ratio_tick_to_terms": ratios[1], "ratio_tick_to_terms_runs": ratios,
                        "pushed_episode": {
                            "push": "80 N s forward at the pelvis, 3 s", "ticks": len(ticks), "steps": steps,
                            "ratio_tick_to_terms": e_mid[0], "ratio_tick_every_row_to_daqp_to_terms": e_mid[1],
                            "tick_median_s": e_mid[2], "tick_every_row_to_daqp_median_s": e_mid[3],
                            "pinocchio_terms_median_s": e_mid[4],
                            "ratio_tick_to_terms_runs": sorted(e[0] for e in episode),
                            "share_of_ticks_calling_daqp": calls[0] / len(ticks)},
                        "solver": "the working set's KKT system (wbc_kernels.kkt), DAQP where it does not settle",
                        "assembly": "numba (vpush_lib.control.wbc_kernels)",
                        "target_median_s": 70e-6, "target_ratio_tick_to_terms": 3.0})


def bench_collect() -> None:
    """The paper's 2000 trials from the shipped policy with all local cores (the book reuses the file)."""
    from vpush_lib.trials.rollouts import CollectConfig, collect, read_provenance

    cfg = CollectConfig()
    t = time.perf_counter()
    path = collect(ROOT / "data" / "policy", cfg, out_dir=ROOT / "data" / "trials", use_cache=False)
    wall = time.perf_counter() - t
    prov = read_provenance(path)
    _write("collect.json", {"n_trials": cfg.n_trials, "wall_s": wall, "trials_per_s": cfg.n_trials / wall,
                            "cores": os.cpu_count(), "rows": prov["n_rows"], "file": path.name,
                            "file_mb": path.stat().st_size / 1e6, "target_wall_s": 600})


_COLLECT_SNIPPET = """
import json, sys, time, tempfile
from vpush_lib.{module} import CollectConfig, collect
cfg = CollectConfig(n_trials={n}, n_jobs=1)
with tempfile.TemporaryDirectory() as d:
    t = time.perf_counter()
    collect({policy!r}, cfg, out_dir=d, progress=False, use_cache=False)
    print(json.dumps({{"wall_s": time.perf_counter() - t}}))
"""


def bench_collect_compare() -> None:
    """Collection before and after the speed work, on the same machine in the same run: the same
    policy (run j, shipped then; ``data/runs/j_shipped`` now) and the same ``n`` trials on one
    process each, the old code first, then the new, twice (ABAB). The old code is a worktree at
    ``VPUSH_BENCH_OLD_TREE`` (default ``../runs/wt_old``; made by ``git worktree add --detach PATH
    8b55d25``, the revision that recorded the trace before the speed-ups); ``VPUSH_BENCH_COLLECT_TRIALS``
    (default 200) trials each."""
    import subprocess

    old = Path(os.environ.get("VPUSH_BENCH_OLD_TREE", ROOT.parent / "runs" / "wt_old")).resolve()
    n = int(os.environ.get("VPUSH_BENCH_COLLECT_TRIALS", "200"))
    if not (old / "vpush_lib").is_dir():
        raise SystemExit(f"VPUSH_BENCH_OLD_TREE={old} holds no vpush_lib: make the worktree first (docstring)")
    rev = subprocess.run(["git", "-C", str(old), "rev-parse", "HEAD"], capture_output=True, text=True).stdout.strip()
    runs = {"old": [], "new": []}
    for _ in range(2):
        for name, tree, module, policy in (("old", old, "rollouts", str(old / "data" / "policy")),
                                           ("new", ROOT, "trials.rollouts", str(ROOT / "data" / "runs" / "j_shipped"))):
            env = dict(os.environ, PYTHONPATH=str(tree), OMP_NUM_THREADS="1")
            code = _COLLECT_SNIPPET.format(module=module, n=n, policy=policy)
            out = subprocess.run([sys.executable, "-c", code], cwd=tree, env=env, capture_output=True, text=True,
                                 check=True).stdout.strip().splitlines()[-1]
            runs[name].append(json.loads(out)["wall_s"])
    best = {k: min(v) for k, v in runs.items()}
    _write("collect_compare.json", {"n_trials": n, "processes": 1, "old_revision": rev, "policy": "run j",
                                    "wall_s_runs": runs, "trials_per_s": {k: n / v for k, v in best.items()},
                                    "speedup_new_over_old": best["old"] / best["new"]})


def bench_decode() -> None:
    """The decoder (:func:`vpush_lib.decoding.decoder.decode_frame`, the paper's model, t_f the only open
    parameter) on the shipped policy's 2000 trials (collected first if absent), all local cores, with
    each reading of eq. (5) (``DecoderParams.reading``); target 300 s on 2 cores for both together
    (issue 37). ``VPUSH_BENCH_DECODE_TRIALS`` decodes the first N only."""
    from vpush_lib.decoding import decoder
    from vpush_lib.trials.rollouts import CollectConfig, collect, read_trials

    path = collect(ROOT / "data" / "policy", CollectConfig(), out_dir=ROOT / "data" / "trials")
    df = read_trials(path)
    n = int(os.environ.get("VPUSH_BENCH_DECODE_TRIALS", "0")) or df["trial_id"].nunique()
    df = df[df["trial_id"] < n]
    walls, decoded = {}, 0
    for reading in decoder.READINGS:
        t = time.perf_counter()
        res = decoder.decode_frame(df, k=5, n_jobs=-1, params=decoder.DecoderParams(reading=reading))
        walls[reading] = time.perf_counter() - t
        decoded = len(res["trials"])
    wall = sum(walls.values())
    _write("decode.json", {"n_trials": int(n), "n_decoded": decoded, "wall_s_by_reading": walls,
                           "wall_s": wall, "s_per_decoded_trial": wall / max(1, decoded), "cores": os.cpu_count(),
                           "file": path.name, "target_wall_s_2000_trials": 300})


def bench_decode_path() -> None:
    """How many modules of vpush_lib call into each module on ``vpush decode``'s path (issue 38: at
    most 4), traced on a decoding of the shipped policy's 6 pushes: per module, its distinct callers
    within vpush_lib (a module reached again from another module is one more visit; what a module
    runs as it is imported, such as a default ``DecoderParams()``, is no visit)."""
    import collections
    import tempfile

    from vpush_lib.decode import DecodeConfig, decode

    edges = collections.Counter()

    def tracer(frame, event, arg):
        if event == "call":
            mod = frame.f_globals.get("__name__", "")
            back = frame.f_back
            caller = back.f_globals.get("__name__", "") if back else ""
            at_import = back is not None and back.f_code.co_name == "<module>"  # a default built as a module loads
            if mod.startswith("vpush_lib") and caller.startswith("vpush_lib") and caller != mod and not at_import:
                edges[(caller, mod)] += 1
        return None

    out = Path(tempfile.mkdtemp()) / "decoded"
    cfg = DecodeConfig(n_trials=6, k=3, n_jobs=1, impulse_range_ns=(0.0, 60.0), max_impulse=False, duration_s=1.5)
    sys.settrace(tracer)
    try:
        decode(str(ROOT / "data" / "policy"), out, cfg, progress=False)
    finally:
        sys.settrace(None)
    callers = collections.defaultdict(set)
    for caller, mod in edges:
        callers[mod].add(caller)
    infrastructure = ("vpush_lib._lazy", "vpush_lib.provenance", "vpush_lib.paths", "vpush_lib.errors")
    visits = {m: len(c) for m, c in sorted(callers.items(), key=lambda kv: -len(kv[1]))}
    path_visits = {m: v for m, v in visits.items() if m not in infrastructure}
    _write("decode_path.json", {"visits_per_module": visits, "callers": {m: sorted(c) for m, c in callers.items()},
                                "infrastructure": list(infrastructure),
                                "max_visits_on_the_path": max(path_visits.values()),
                                "module_with_most_visits": max(path_visits, key=path_visits.get), "target": 4})


if __name__ == "__main__":
    OUT.mkdir(parents=True, exist_ok=True)
    which = sys.argv[1:] or ["env", "mjmpc", "wbc", "noise", "policy_noise", "controller_pd", "collect", "decode"]
    for name in which:
        globals()[f"bench_{name}"]()
