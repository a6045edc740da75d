"""The protocol page: the paper against the authors' lab and this study, row by row.

This study's values are read from their sources: what the shipped policy was trained with from its
``provenance.json`` and ``train_state.json`` (and :func:`vpush_lib.learning.registry.protocol_summary`),
everything else from the configuration dataclasses' defaults (:class:`~vpush_lib.learning.trpo.TrainConfig`,
:class:`~vpush_lib.envs.config.EnvConfig`, :class:`~vpush_lib.envs.rewards.RewardConfig`). The
paper's and the lab's values are quoted in :data:`REFERENCE` with their section:
``../shared/paper/yuan2020_decoding_motor_skills.md`` (Yuan et al. 2020) and
``../shared/paper/lab_protocol.md`` (the lab's public code; its practice, not the paper's exact run).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pandas as pd

from ..errors import InputError, ParameterError
from ..paths import ROOT

__all__ = ["REFERENCE", "COLUMNS", "LAB_PRESET_DEVIATIONS", "study_policy", "protocol_table", "protocol_result",
           "configuration_origins"]

NOT_STATED = "not stated"
#: Row -> (paper's value, lab's value, where each is stated; the reason when this study differs). The
#: paper is Yuan et al. 2020 (Sec. ...), the lab is lab_protocol.md (its section heading).
REFERENCE: dict[str, tuple[str, str, str, str]] = {
    "physics rate": (NOT_STATED, "1000 Hz", "lab: Simulation and control",
                     "one physics step per PD tick, so no torque is held over two steps"),
    "PD rate": ("500 Hz", "500 Hz", "paper: Sec. II-B; lab: Simulation and control", ""),
    "policy rate": ("25 Hz", "25 Hz", "paper: Sec. II-B; lab: Simulation and control", ""),
    "target between actions": (NOT_STATED, "cubic with zero end velocities over the 40 ms", "lab: Action",
                               "a step every 40 ms makes the feet bounce; linear instead of cubic for simplicity"),
    "PD gains Kp (N m/rad)": (NOT_STATED, "torso 3000; hip roll 1500, hip pitch 2000, knee 2000, ankle pitch 2000, "
                              "ankle roll 1000", "lab: Simulation and control (training gains)",
                              "with explicit torques at 500 Hz the lab's damping is unstable (next row)"),
    "PD gains Kd (N m s/rad)": (NOT_STATED, "torso 300; hip roll 150, hip pitch 180, knee 120, ankle pitch 120, "
                                "ankle roll 100", "lab: Simulation and control (training gains)",
                                "the lab's gains fall unpushed at 500 Hz here (lab_protocol.md, last table); "
                                "higher swing damping makes the stance bounce"),
    "torque application": (NOT_STATED, "a velocity motor, target sign(tau) v_max, force |tau|",
                           "lab: Simulation and control", "explicit torque control: the same torques away from v_max"),
    "joint-state estimate": (NOT_STATED, "scalar Kalman filters (q: Q 1e-6, R 1e-4; qdot: Q 1e-5, R 1e-3)",
                             "lab: Simulation and control",
                             "the PD reads the raw joint states; its gains are set for that (the lab's need the filters)"),
    "default pose": (NOT_STATED, "straight legs and torso, base at 1.175 m", "lab: Simulation and control",
                     "a crouch (hip -0.2, knee 0.4, ankle -0.23 rad): straight knees sit at their stop"),
    "settling before the first action": (NOT_STATED, "1 s under position hold", "lab: Episodes, falls and pushes",
                                         "the episode starts at rest in the nominal pose"),
    "action": ("11 target joint angles", "absolute targets, [-1, 1] rescaled to the joint bounds",
               "paper: Sec. II-B; lab: Action",
               "offsets around the nominal pose: a = 0 holds the standing robot, so exploration starts there"),
    "observation entries": ("47", "51", "paper: Sec. II-B; lab: Observation", ""),
    "sensing rate": ("500 Hz", "500 Hz", "paper: Sec. II-B; lab: Observation",
                     "speed (about twice as fast); tests/envs/test_sensing.py: on the policy shipped before "
                     "the protocol campaign slow channels agreed within 0.2 std and fast ones (joint velocities, "
                     "contact forces) aliased; on the shipped protocol policy the pelvis velocity differs up to "
                     "0.48 std (tolerance 0.3), so the next training should sense at 500 Hz"),
    "observation filter": ("first-order Butterworth, 10 Hz", "first-order Butterworth, 10 Hz",
                           "paper: Sec. II-B; lab: Observation", ""),
    "observation normalisation": (NOT_STATED, "none", "lab: Observation",
                                  "SB3 practice (VecNormalize); it makes the policy fragile to noise on "
                                  "nearly constant channels"),
    "observation noise in training": (NOT_STATED, "none", "lab: Observation",
                                      "domain randomisation against sensor noise (the paper claims robustness to 'large "
                                      "sensor noises'): the protocol run without it fell unpushed from 0.005 per raw "
                                      "sample, its normaliser's 0.5 mm spread on torso_pos amplifying the noise "
                                      "(data/runs/protocol_g_s101/evaluation.json, key obs_noise)"),
    "reward: torso pose (w, alpha)": ("RBF term", "1 each (torso, pelvis pitch and roll), alpha 4.68",
                                      "paper: Sec. II-A, eq. (4); lab: Reward", "weights not in the paper"),
    "reward: CoM position (w, alpha)": ("RBF term", "xy 2, alpha 19.51; z 3, alpha 113.84",
                                        "paper: Sec. II-A, eq. (4); lab: Reward", "one term for xy and z"),
    "reward: CoM velocity (w, alpha)": ("RBF term", "xy 2, alpha 0.57 (capture-point target); z 1, alpha 3.69",
                                        "paper: Sec. II-A, eq. (4); lab: Reward",
                                        "target 0, the paper's 'close to the nominal values'"),
    "reward: GRF (w, alpha)": ("RBF term, equal distribution", "each foot to m g / 2: 1 each, alpha 2e-5",
                               "paper: Sec. II-A, eq. (4); lab: Reward", "weights not in the paper"),
    "reward: contact (c_foot, c_body)": ("constant penalty", "-1 with no foot down, -10 on a fall",
                                         "paper: Sec. II-A, eq. (4); lab: Reward", ""),
    "reward: power (k_power)": ("proportional penalty", "computed, not added", "paper: Sec. II-A, eq. (4); lab: Reward",
                                ""),
    "reward: still feet (w_feet, feet_gate_mps)": ("-", "-", "not in the paper nor the lab",
                                                   "without it policies shuffle; the gate frees a pushed robot to step"),
    "reward: capture point (w_dcm)": ("-", "(the CoM-velocity target)", "lab: Reward",
                                      "rewards moving the support under the DCM"),
    "reward: flight (c_flight)": ("-", "-", "not in the paper nor the lab",
                                  "a charge per policy step with both feet off the ground: the protocol policy "
                                  "hopped (a flight of 2 or more samples) in 54 % of its trials against the target "
                                  "of 20 % (issue 20)"),
    "reward: start's stance (w_stance)": ("-", "-", "not in the paper nor the lab",
                                          "the start's stance while the CoM is slow: unpushed, the 500 Hz policy "
                                          "widened and staggered its feet by about 10 cm in its first 0.5 s, all of "
                                          "its quiet-stance travel (issue 20)"),
    "reward: stepping (lift_penalty, touchdown_bonus)": (
        "-", "-", "not in the paper nor the lab",
        "a foot lift costs only while the capture point (CoM + v / omega) is inside the stance polygon, and a "
        "touch-down that captures a needed step pays once: the lab preset's calm policy never stepped fore or aft "
        "(issue 46); off by default"),
    "algorithm": ("TRPO", "TRPO", "paper: Sec. II-A; lab: TRPO settings", ""),
    "network": ("actor and critic (Fig. 4)", "[100, 50, 25] ReLU", "paper: Sec. II-A; lab: TRPO settings", ""),
    "gamma, GAE lambda": (NOT_STATED, "0.95, 0.95", "lab: TRPO settings", ""),
    "KL limit": (NOT_STATED, "0.003", "lab: TRPO settings", "SB3's default"),
    "steps per update": (NOT_STATED, ">= 4096", "lab: TRPO settings", ""),
    "critic (learning rate, batch)": (NOT_STATED, "Adam 3e-4, batch 128", "lab: TRPO settings",
                                      "SB3 practice, batch doubled"),
    "initial exploration log std": (NOT_STATED, "log 2", "lab: TRPO settings",
                                    "the action is scaled by 0.5 rad: log std -2 is about 0.07 rad of target noise"),
    "training time": ("6-8 h (i7 6700K + Titan X)", "-", "paper: Sec. II-C", "the study's compute budget, a 2-core CPU"),
    "training push links": ("pelvis, torso (ref. [5]; Fig. 5's shin push untrained)", "pelvis",
                            "paper: Sec. II-C; lab: Episodes, falls and pushes",
                            "the shin and thigh stay out, so the shin push tests generalisation"),
    "training push curriculum": (NOT_STATED, "none: N(0, 300 N) for 40 ms at 1, 6, 11 s",
                                 "lab: Episodes, falls and pushes", "a curriculum instead of a fixed distribution"),
    "trial push links": ("close to the CoM (Sec. IV-A: the human trials' pushes, 'analogous to those applied to "
                         "robots during DRL testing')", "pelvis (its training pushes; no test set is recorded)",
                         "paper: Sec. IV-A; lab: Episodes, falls and pushes",
                         "pushes on the torso, thighs and shins as well: the decoded point mass is struck at its CoM"),
    "decoded t_f search": ("least squares over t_f (no range stated)", "-", "paper: Sec. III-B1", ""),
    "trial impulses": ("2000 pushes over 0-210 N s", "-", "paper: Sec. III-A",
                       "matched to the decoded policy: trials it cannot survive end in a fall, which no model of "
                       "a recovery decodes, and over 0-210 N s most trials of a policy whose max impulse lies well "
                       "below 210 N s fall (issue 47)"),
    "height target z_f": ("'regulates the CoM height to its nominal position' (Sec. III-B)", "-", "paper: Sec. III-B1",
                          "read as the policy's own standing CoM height: a policy that stands lower than Valkyrie's "
                          "nominal pose is not scored for failing to rise to that pose"),
    "trial push time": (NOT_STATED, "-", "paper: Sec. III-A (silent)",
                        "after the policy has settled from the reset's hold: its CoM drifts in the first second "
                        "(the policy's unpushed trials, table_ii.json basis), and a push inside that drift puts the "
                        "drift into the decoded window"),
    "decoder's noise floor": (NOT_STATED, "-", "paper: Sec. III-B (silent)",
                              "taken from the policy's unpushed trials in the same window, so that the floor is its "
                              "stance and not its reply to the smallest pushes"),
    "recordings' low-pass (human data)": (
        "not stated (VICON data post-processed with OpenSim and gait analysis tools [17])", "-",
        "paper: Sec. IV-A; Winter (2009), Biomechanics and Motor Control of Human Movement, 4th ed., Wiley",
        "origin study (the paper leaves its post-processing open): differencing amplifies marker noise, 1 mm at "
        "100 Hz is about 0.07 m/s and 6 m/s^2 after two central differences, and the decoder starts its plan from "
        "that velocity and acceleration; Winter's filter and cut-off for whole-body kinematics, the plans scored "
        "against the positions as recorded (data/results/noise_robustness.json, chapter IV)"),
    "controller-derived starts": ("none", "none", "paper: Sec. II-A (DRL from scratch); lab: Episodes",
                                  "the shipped policy's stepping was seeded by the engineered controller's states, "
                                  "a circularity when the decoder finds MJMPC in it"),
    "drop starts in training": ("none", "none", "paper: Sec. II-C (the drop is a test); lab: Episodes", ""),
    "episode length": (NOT_STATED, "16 s", "lab: Episodes, falls and pushes",
                       "one push per episode; shorter episodes give more pushes per hour"),
    "fall height (pelvis)": (NOT_STATED, "0.3 m", "lab: Episodes, falls and pushes",
                             "a pelvis far below its standing height ends an episode that cannot recover"),
    "engineered controller's stance": ("a gait not performed with stretched knees (Sec. III-C)", "-",
                                       "paper: Sec. III-C",
                                       "the nominal pose's legs are nearly straight: after a forward step the rear knee "
                                       "rested straight and the torso pitch at its stop, the QP had no joint left to "
                                       "move the CoM with, and it rested off its target for good "
                                       "(tests/control/test_controller.py); its trials push once the crouch is at "
                                       "rest, so that the pre-push pose the decoder starts from is its rest"),
    "engineered controller's landing": (NOT_STATED, "-", "paper: Sec. III-C",
                                        "the swing sole meets the ground descending at land_speed, tracked with "
                                        "stiffer swing gains: a path with zero velocity only at its end met the ground "
                                        "early and fast, and the impact kicked the CoM up at every touch-down, a "
                                        "disturbance no point-mass MJMPC holds (tests/control/test_controller.py)"),
    "whole-body QP constraints": ("eq. (7): the equations of motion; per contact |f_x|, |f_y| <= mu f_z, f_z > 0, "
                                  "the CoP in the sole, the yaw torque's bounds", "-", "paper: Sec. III-C, eqs. (6)-(7)",
                                  "PyBullet enforces the URDF's joint limits and applies its joint damping: without "
                                  "the limits the QP drove the torso pitch and the knees into their stops, without "
                                  "the damping a swinging foot tilted and landed on its edge, and the robot did not "
                                  "move as solved (tests/control/test_controller.py)"),
}
#: The table's columns: this study's own environment, then the lab preset (``vpush train --preset lab``).
COLUMNS = ["item", "paper", "lab", "this study", "source", "cited", "deviation", "reason", "lab preset",
           "lab preset's deviation from the lab"]

#: Where the lab preset (:mod:`vpush_lib.envs.lab`, :mod:`vpush_lib.learning.presets`) departs from
#: the lab, and why; rows not named here follow ``lab_protocol.md``.
LAB_PRESET_DEVIATIONS: dict[str, str] = {
    "default pose": "the study's crouch: the probe of lab_protocol.md's last table that reproduces the lab's PD hold "
                    "used it, and it keeps both presets' trials comparable",
    "settling before the first action": "the settling holds the pose with the lab's own PD and filters (not Bullet's "
                                        "position control): the low level the policy then acts through",
    "observation entries": "the paper's 47 entries (the decoder and Fig. 7 read that layout), scaled as the lab scales "
                           "its channels: joint velocities / v_max, foot forces / 800 N",
    "reward: torso pose (w, alpha)": "'upright (quaternion components)' read as the x and y components of the world "
                                     "quaternion of the torso and of the pelvis",
    "reward: contact (c_foot, c_body)": "the -1 is added at each PD tick with no foot loaded (> 1 N), the -10 to the "
                                        "step that ends in a fall",
}


def _leg(values, digits="g") -> str:
    v = [format(float(x), digits) for x in np.asarray(values, dtype=float)]
    return (f"torso {v[0]}; hip roll {v[1]}, hip pitch {v[2]}, knee {v[3]}, ankle pitch {v[4]}, "
            f"ankle roll {v[5]}")


def _training(policy_dir: Path) -> dict:
    """The shipped policy's training record: its ``provenance.json`` params and env, the chain of
    runs it descends from (``init_from``, :func:`~vpush_lib.learning.registry.protocol_summary`),
    steps and hours of each."""
    from ..learning.registry import protocol_summary

    prov = json.loads((policy_dir / "provenance.json").read_text())
    state_file = policy_dir / "train_state.json"
    state = json.loads(state_file.read_text()) if state_file.is_file() else {}
    summary = protocol_summary(policy_dir)  # the whole chain of runs, parents found as recorded or in the registry
    runs = [("the policy", prov)] + [
        (Path(c["folder"]).name, json.loads((Path(c["folder"]) / "provenance.json").read_text()))
        for c in summary["chain"][1:]]
    return {"params": prov.get("params", {}), "env": prov.get("params", {}).get("env", {}) or {},
            "state": state, "summary": summary, "runs": runs,
            "timesteps": sum(int(p.get("total_timesteps") or 0) for _, p in runs),
            "hours": sum(float(p.get("wall_time_s") or 0.0) for _, p in runs) / 3600.0}


def study_policy(policy_dir: str | os.PathLike = "data/policy") -> Path:
    """The policy whose training record the "this study" column reads: ``policy_dir`` when it was
    trained in the study's environment (``provenance.json``'s ``params.preset``, ``"study"`` by default),
    else the second policy decoded beside Table II (:attr:`vpush_lib.report.results.Settings.second_policy`)
    when that one was; ``ParameterError`` when neither was (the lab preset's own column is
    :func:`vpush_lib.report.protocol_lab.lab_preset_values`)."""
    from ..learning.presets import get_preset
    from .results import SETTINGS

    def preset(folder: Path):
        return get_preset(json.loads((folder / "provenance.json").read_text()).get("params", {}).get("preset"))

    tried = []
    for cand in (policy_dir, SETTINGS["full"].second_policy):
        folder = Path(cand) if Path(cand).is_absolute() else ROOT / cand
        tried.append(str(cand))
        if (folder / "provenance.json").is_file() and preset(folder).study_environment:
            return folder
    raise ParameterError(f"policy_dir={policy_dir}: no policy trained in the study's environment among {tried} "
                         "(the 'this study' column reads one; a lab-preset policy is the 'lab preset' column)")


def protocol_table(policy_dir: str | os.PathLike | None = None) -> pd.DataFrame:
    """One row per item of :data:`REFERENCE`: the paper's, the lab's and this study's value, the file
    or field this study's value is read from, the citation of the other two, whether this study
    deviates (from the paper where it states the item, else from the lab) and why. This study's
    values are the training record of ``policy_dir``, a policy trained in the study's environment
    (default :func:`study_policy`); a lab-preset policy is refused (``ParameterError``)."""
    from ..control.controller import ControllerParams
    from ..control.wbc import WBCParams
    from ..decoding.decoder import DecoderParams
    from ..decoding.trial import FLOOR_MARGIN, FLOOR_QUANTILE
    from ..envs.config import EnvConfig
    from ..envs.observation import OBS_DIM
    from ..envs.rewards import RewardConfig
    from ..human import filtering
    from ..learning.trpo import TrainConfig
    from ..sim.pushes import TRAINING_LINKS
    from ..trials.rollouts import CollectConfig
    from .book_settings import policy_collect_config
    from .results import SETTINGS

    trial, settings = CollectConfig(), SETTINGS["full"]
    policy_dir = study_policy() if policy_dir is None else Path(policy_dir) if Path(policy_dir).is_absolute() \
        else ROOT / policy_dir
    if study_policy(policy_dir) != policy_dir:
        raise ParameterError(f"policy_dir={policy_dir} was not trained in the study's environment (params.preset); "
                             "the 'this study' column reads one (study_policy() finds it)")
    run = _training(policy_dir)
    p, env_run = run["params"], run["env"]
    env = EnvConfig(**{k: v for k, v in env_run.items() if k in EnvConfig.__dataclass_fields__})
    reward = RewardConfig(**(p.get("reward") or {}))
    t = TrainConfig()
    wbc, ctl, dec = WBCParams(), ControllerParams(), DecoderParams()
    prov = f"{policy_dir.relative_to(ROOT) if policy_dir.is_relative_to(ROOT) else policy_dir}/provenance.json"
    links = run["summary"]["push_links"]
    weights = (p.get("pushes") or {}).get("link_weights") or TRAINING_LINKS
    # row -> (this study's value, its source, deviates?)
    ours = {
        "physics rate": (f"{env.sim_hz:g} Hz", "EnvConfig.sim_hz", env.sim_hz != 1000.0),
        "PD rate": (f"{env.sim_hz:g} Hz, one torque per physics step", "EnvConfig.sim_hz", env.sim_hz != 500.0),
        "policy rate": (f"{env.policy_hz:g} Hz", "EnvConfig.policy_hz", env.policy_hz != 25.0),
        "target between actions": (f"linear ramp over {env.target_ramp:g} of the 40 ms", "EnvConfig.target_ramp", True),
        "PD gains Kp (N m/rad)": (_leg(env.kp), "EnvConfig.kp", True),
        "PD gains Kd (N m s/rad)": (_leg(env.kd) + f"; ankles {env.kd_ankle_stance[0]:g} / {env.kd_ankle_stance[1]:g} "
                                    f"while the sole carries > {env.stance_force_n:g} N",
                                    "EnvConfig.kd, kd_ankle_stance, stance_force_n", True),
        "action": (f"11 offsets around the nominal pose, q* = q_nominal + {float(np.mean(env.action_scale)):g} a",
                   "EnvConfig.action_scale", True),
        "observation entries": (f"{OBS_DIM}", "envs.observation.OBS_DIM", OBS_DIM != 47),
        "sensing rate": (f"{env.sense_hz:g} Hz", f"{prov} params.env.sense_hz", env.sense_hz != 500.0),
        "observation filter": (f"first-order Butterworth, {env.filter_hz:g} Hz" if env.filter_hz else "none",
                               "EnvConfig.filter_hz", env.filter_hz != 10.0),
        "observation normalisation": ("running mean and std per channel (VecNormalize)", "learning.trpo", True),
        "observation noise in training": (
            f"std {env.obs_noise_std:g}" if env.obs_noise_max is None
            else f"std drawn per episode from U({env.obs_noise_std:g}, {env.obs_noise_max:g})",
            f"{prov} params.env.obs_noise_std, obs_noise_max", env.obs_noise_std != 0.0 or env.obs_noise_max is not None),
        "reward: torso pose (w, alpha)": (f"{reward.w_pose:g}, {reward.alpha_pose:g}", "RewardConfig", True),
        "reward: CoM position (w, alpha)": (f"{reward.w_com_pos:g}, {reward.alpha_com_pos:g}", "RewardConfig", True),
        "reward: CoM velocity (w, alpha)": (f"{reward.w_com_vel:g}, {reward.alpha_com_vel:g}", "RewardConfig", True),
        "reward: GRF (w, alpha)": (f"{reward.w_grf:g}, {reward.alpha_grf:g}", "RewardConfig", True),
        "reward: contact (c_foot, c_body)": (f"{reward.c_foot:g} per foot off, {reward.c_body:g}", "RewardConfig",
                                             False),
        "reward: power (k_power)": (f"{reward.k_power:g} per W", "RewardConfig", False),
        "reward: still feet (w_feet, feet_gate_mps)": (
            f"{reward.w_feet:g}, gate {'off' if reward.feet_gate_mps is None else f'{reward.feet_gate_mps:g} m/s'}",
            f"RewardConfig, {prov} params.reward", reward.w_feet != 0.0),
        "reward: capture point (w_dcm)": (f"{reward.w_dcm:g}", f"{prov} params.reward.w_dcm", reward.w_dcm != 0.0),
        "reward: flight (c_flight)": (f"{reward.c_flight:g} per policy step", f"{prov} params.reward.c_flight",
                                      reward.c_flight != 0.0),
        "reward: start's stance (w_stance)": (f"{reward.w_stance:g}, gated like the still feet",
                                              f"{prov} params.reward.w_stance", reward.w_stance != 0.0),
        "reward: stepping (lift_penalty, touchdown_bonus)": ("-", "the lab preset's only (envs.stepping)", False),
        "algorithm": ("TRPO (sb3-contrib)", "learning.trpo", False),
        "network": (str(list(p.get("net_arch", t.net_arch))) + " ReLU", f"{prov} params.net_arch",
                    tuple(p.get("net_arch", t.net_arch)) != (100, 50, 25)),
        "gamma, GAE lambda": (f"{p.get('gamma', t.gamma):g}, {p.get('gae_lambda', t.gae_lambda):g}",
                              f"{prov} params.gamma, gae_lambda",
                              (p.get("gamma", t.gamma), p.get("gae_lambda", t.gae_lambda)) != (0.95, 0.95)),
        "KL limit": (f"{p.get('target_kl', t.target_kl):g}", f"{prov} params.target_kl",
                     p.get("target_kl", t.target_kl) != 0.003),
        "steps per update": (f"{p.get('n_steps', t.n_steps)}", f"{prov} params.n_steps",
                             p.get("n_steps", t.n_steps) < 4096),
        "critic (learning rate, batch)": (f"{p.get('critic_lr', t.critic_lr):g}, {p.get('batch_size', t.batch_size)}",
                                          f"{prov} params.critic_lr, batch_size", True),
        "initial exploration log std": (f"{p.get('log_std_init', t.log_std_init):g}", f"{prov} params.log_std_init",
                                        True),
        "training time": (f"{run['hours']:.2f} h, {run['timesteps']:,} policy steps ("
                          + " + ".join(f"{name} {float(r.get('wall_time_s') or 0) / 3600:.2f} h" for name, r in run["runs"])
                          + ")", f"{prov} wall_time_s, total_timesteps; train_state.json init_from", True),
        "training push links": (", ".join(f"{k} {v:g}" for k, v in weights.items()) if links is not None
                                else "not recorded (the default of its code revision may push the legs too)",
                                f"{prov} params.pushes.link_weights, else sim.pushes.TRAINING_LINKS",
                                links is None or set(links) != {"pelvis", "torso"}),
        "training push curriculum": (f"U(0, level), level from {p.get('start_impulse_ns', t.start_impulse_ns):g} N s, "
                                     f"promoted at {p.get('promote_rate', t.promote_rate):g} survival, ended at "
                                     f"{run['state'].get('level_ns', float('nan')):g} N s",
                                     f"{prov} params.start_impulse_ns, promote_rate; train_state.json level_ns", True),
        "trial push links": (
            f"pelvis in {trial.pelvis_fraction:.0%} of the trials, else torso, thighs, shins; beside them, "
            f"{settings.off_com_trials} (policy) and {settings.controller_off_com_trials} (engineered controller) pushes "
            "off the CoM, decoded with the pelvis trials' t_f law (chapter III-B)",
            "trials.rollouts.CollectConfig.pelvis_fraction; report.results.Settings off_com_trials, "
            "controller_off_com_trials", trial.pelvis_fraction != 1.0),
        "decoded t_f search": (
            f"{dec.t_f_grid[0]:g}-{dec.t_f_grid[1]:g} s, a {dec.t_f_grid[2]:g} s grid refined to {dec.control_dt:g} s "
            f"around its best point; a fit at {dec.t_f_grid[1]:g} s is censored (table_ii.json counts them, "
            "in_sample_at_t_f_max)", "decoding.decoder.DecoderParams.t_f_grid, control_dt", False),
        "trial impulses": (
            (f"{settings.n_trials} pushes, each uniform from {settings.impulse_min:g} N s to {settings.matched_margin:g} x "
             "the policy's max impulse in its direction (its evaluation.json), interpolated in the angle"
             if settings.matched_margin > 0 else
             f"{settings.n_trials} pushes over {settings.impulse_min:g}-{settings.impulse_max:g} N s"),
            "report.book_settings.Settings.matched_margin, policy_collect_config; table_ii.json trial_range",
            settings.matched_margin > 0),
        "height target z_f": (
            "the policy's CoM height over 10 s unpushed (evaluation.json quality.policy.quiet_stance.com_height_m); "
            "Valkyrie's nominal pose's where the evaluation lacks it",
            "report.policy_basis.policy_basis; table_ii.json basis.z_f_m", True),
        "trial push time": (
            f"{policy_collect_config(settings).push_time_s:g} s after the reset, each trial "
            f"{policy_collect_config(settings).duration_s:g} s long (the window after the push as at "
            f"{CollectConfig().push_time_s:g} s)", "report.book_settings.Settings.policy_settle_s; "
            "trials.rollouts.CollectConfig.pushed_after", True),
        "decoder's noise floor": (
            f"per axis, {FLOOR_MARGIN:g} x the {FLOOR_QUANTILE:.0%} quantile of the peak displacement over "
            + (f"{settings.quiet_trials} unpushed trials of the policy in Table II's window" if settings.quiet_trials > 0
               else "the pushes of at most 5 N s"),
            "decoding.trial.noise_floor; report.book_settings.Settings.quiet_trials; table_ii.json noise_floor_m",
            True),
        "recordings' low-pass (human data)": (
            f"zero-lag Butterworth, order {filtering.ORDER} run forwards and backwards, cut-off "
            f"{filtering.DEFAULT_CUTOFF_HZ:g} Hz, on the CoM and feet positions before they are differenced; the "
            "positions themselves stay as recorded", "human.filtering.DEFAULT_CUTOFF_HZ, ORDER; human.loaders cutoff_hz",
            True),
        "controller-derived starts": (
            f"{float(env_run.get('reference_prob', 0.0)):.0%} of episodes from {env_run.get('reference_states')}"
            if run["summary"]["controller_derived_starts"] else "none",
            f"{prov} params.env.reference_states, reference_prob", run["summary"]["controller_derived_starts"]),
        "drop starts in training": (f"{env.drop_prob:.0%} of episodes" if run["summary"]["drop_starts"] else "none",
                                    f"{prov} params.env.drop_prob", run["summary"]["drop_starts"]),
        "episode length": (f"{env.episode_s:g} s", f"{prov} params.env.episode_s", env.episode_s != 16.0),
        "fall height (pelvis)": (f"{env.fall_height_m:g} m", "EnvConfig.fall_height_m", env.fall_height_m != 0.3),
        "engineered controller's stance": (
            f"CoM {ctl.crouch_m:g} m below the nominal pose's; its trials pushed at {ctl.settle_s:g} s, "
            f"the policy's at {policy_collect_config(settings).push_time_s:g} s",
            "control.controller.ControllerParams crouch_m, settle_s", True),
        "engineered controller's landing": (
            f"the swing sole lands descending at {ctl.land_speed:g} m/s; swing gains {wbc.kp_swing:g} / "
            f"{wbc.kd_swing:g}", "control.controller.ControllerParams land_speed, control.wbc.WBCParams kp_swing, kd_swing",
            True),
        "whole-body QP constraints": (
            f"eq. (7)'s with the URDF's joint damping, f_z >= {wbc.f_min:g} N, the CoP {wbc.half_length:g} x "
            f"{wbc.half_width:g} m about the sole centre, Table I torques"
            + (f", the URDF's joint limits over {wbc.limit_horizon:g} s" if wbc.limit_horizon > 0 else ""),
            "control.wbc.WBCParams", True),
    }
    ours.update({
        "torque application": ("explicit torque control", "sim.world.ValkyrieSim.apply_torques", True),
        "joint-state estimate": ("none: the raw joint states", "sim.world.ValkyrieSim.run_pd", True),
        "default pose": ("hip pitch -0.2, knee 0.4, ankle pitch -0.23 rad, soles flat", "sim.robot.NOMINAL_POSE", True),
        "settling before the first action": ("none: the first action acts at rest", "envs.push_env.ValkyriePushEnv.reset",
                                             True),
    })
    if set(ours) != set(REFERENCE):
        raise InputError(f"REFERENCE: protocol rows without both sides: {sorted(set(ours) ^ set(REFERENCE))}")
    from .protocol_lab import lab_preset_values

    lab = lab_preset_values()
    rows = []
    for item, (paper, lab_value, cited, reason) in REFERENCE.items():
        value, source, deviates = ours[item]
        rows.append({"item": item, "paper": paper, "lab": lab_value, "this study": value, "source": source,
                     "cited": cited, "deviation": bool(deviates), "reason": reason if deviates else "",
                     "lab preset": lab.get(item, "-"), "lab preset's deviation from the lab":
                     LAB_PRESET_DEVIATIONS.get(item, "")})
    return pd.DataFrame(rows, columns=COLUMNS)


def configuration_origins() -> pd.DataFrame:
    """The configuration by origin (:mod:`vpush_lib.origins`): one row per configuration class and
    origin (paper, lab, study, addition, run), its fields in declaration order. The study's
    environment, reward, training pushes and training run, the lab preset's environment, then the
    study's scale (:class:`vpush_lib.settings.RunScale`), the decoder's, the engineered controller's and
    the trials' settings."""
    from ..control.controller import ControllerParams
    from ..decoding.params import DecoderParams
    from ..envs.config import EnvConfig
    from ..envs.lab import LabConfig
    from ..envs.rewards import RewardConfig
    from ..learning.trpo import TrainConfig
    from ..origins import by_origin
    from ..settings import RunScale
    from ..sim.pushes import RandomPushSchedule
    from ..trials.rollouts import CollectConfig
    from .book_settings import Settings

    rows = []
    for cls in (EnvConfig, RewardConfig, RandomPushSchedule, TrainConfig, LabConfig, RunScale, DecoderParams,
                ControllerParams, CollectConfig, Settings):  # DecodeConfig (the CLI's, a floor above) reads RunScale
        for origin, names in by_origin(cls).items():
            if names:
                rows.append({"configuration": cls.__name__, "origin": origin, "fields": len(names),
                             "names": ", ".join(names)})
    return pd.DataFrame(rows)


def protocol_result(table: pd.DataFrame) -> str:
    """The chapter's one-line result."""
    n, m = len(table), int(table["deviation"].sum())
    return f"{n} rows, {m} deviations from the paper (or, where it states nothing, from the lab), each with its reason."


def policy_targets(policy_dir: str | os.PathLike = "data/policy", results_dir: str | os.PathLike = "data/results"
                   ) -> pd.DataFrame:
    """Issue 20's acceptance targets for the shipped policy, each beside its measured value and
    whether it is met, read from ``evaluation.json`` (max impulse, shin push, drop, quiet stance,
    observation-noise sweep), ``z_gait.json`` (the share of survived trials with a hop of 2 or more
    samples, both feet off) and ``table_ii.json`` (the strategy labels' counts) of ``results_dir``.
    A file that is missing leaves its rows out."""
    from ..paths import resolve

    policy_dir, results_dir = resolve(policy_dir), resolve(results_dir)

    def read(path):
        return json.loads(path.read_text()) if path.is_file() else None

    ev, zg, t2 = (read(policy_dir / "evaluation.json"), read(results_dir / "z_gait.json"),
                  read(results_dir / "table_ii.json"))
    rows = []

    def add(target, measured, met, source):
        rows.append({"target": target, "measured": measured, "met": bool(met), "file": source})

    ev_file = "evaluation.json"
    if ev:
        mi = ev["max_impulse_ns"]
        for d in ("forward", "backward"):
            p, b = mi[d]["policy"], mi[d]["pd_baseline"]
            add(f"max impulse {d} >= 150 N s and >= 2x the PD hold", f"{p:g} N s (PD {b:g})", p >= 150 and p >= 2 * b,
                ev_file)
        for d in ("left", "right"):
            add(f"max impulse {d} >= 90 N s", f"{mi[d]['policy']:g} N s", mi[d]["policy"] >= 90, ev_file)
        pol = ev["policy"]
        shin = pol["shin_push_108ns"]
        add("the untrained 108 N s shin push survived with >= 1 step",
            f"{'survived' if shin['survived'] else 'fell'}, {shin['steps']} steps", shin["survived"] and shin["steps"] >= 1,
            ev_file)
        if pol.get("drop_0p55m") is not None:  # not run on the lab preset, whose episodes start settled
            add("the 0.55 m drop survived", "survived" if pol["drop_0p55m"]["survived"] else "fell",
                pol["drop_0p55m"]["survived"], ev_file)
        qs = pol["quiet_stance_10s"]["travel_m"]
        add("quiet stance, 10 s: feet and pelvis each travel < 5 cm",
            ", ".join(f"{k.replace('_', ' ')} {100 * v:.1f} cm" for k, v in qs.items()),
            pol["quiet_stance_10s"]["survived"] and max(qs.values()) < 0.05, ev_file)
        on = ev.get("obs_noise")
        if on:
            rate = on["survival_rate"]["stance"]
            fails = [f"{lv:g}" for lv, p, b in zip(on["levels"], rate["policy"], rate["pd_baseline"]) if b == 1.0 and p < 1.0]
            add("stands unpushed at every observation-noise level the PD hold stands",
                "falls at " + ", ".join(fails) if fails else "stands at every level", on["stands_where_pd_does"], ev_file)
    if zg:
        share = zg["summary"]["policy_X"]["trials with a hop of 2+ samples"]
        add("a flight (both feet off, 2+ samples) in <= 20 % of survived trials", f"{100 * share:.0f} %", share <= 0.20,
            "z_gait.json")
    if t2 and "strategy_labels" in t2:
        counts = t2["strategy_labels"]["trials"]
        add("all four strategy labels occur", ", ".join(f"{k} {v}" for k, v in counts.items()),
            all(counts.get(s, 0) > 0 for s in ("ankle", "hip", "toe", "step")), "table_ii.json")
    return pd.DataFrame(rows, columns=["target", "measured", "met", "file"])
