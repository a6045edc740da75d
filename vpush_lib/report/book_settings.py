"""The book's settings (:class:`Settings`: the parameters the chapters and the results use) and the
trial tables they name (:func:`policy_trials`, :func:`controller_trials_path`). The scale (trials,
impulses, seed, folds) is :mod:`vpush_lib.settings`'s; the two builds are :data:`SETTINGS`
``"full"`` (the paper's) and ``"small"`` (the tests' and a quick book). Every field carries its
origin (:mod:`vpush_lib.origins`)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

from ..origins import origins
from ..paths import resolve, resolve_policy
from ..settings import FULL, SMALL

__all__ = ["Settings", "SETTINGS", "settings_for", "policy_trials", "matched_max_ns", "policy_collect_config",
           "quiet_trials_path", "pd_hold_trials_path", "controller_trials_path", "controller_k"]


@origins(
    paper=("n_trials", "impulse_min", "impulse_max", "human_trials"),  # Sec. III-A's 2000 pushes over 0-210 N s; 60 recordings
    study=("k", "max_points", "perplexity", "off_com_trials", "human_k", "tol_ns"),
    addition=("controller_trials", "rung_a_trials", "rung_a_reference_trials", "controller_impulse_max",
              "controller_off_com_trials", "controller_law_trials", "side_push_probe", "controller_law",
              "tracking_per_link", "loss_sources_per_strategy", "second_policy", "second_trials",
              "previous_policy", "previous_trials",
              "noise_synthetic_trials", "noise_surrogate_trials", "noise_policy_trials", "noise_k", "wbc", "models",
              "matched_margin", "quiet_trials", "policy_settle_s", "pd_hold_trials"),
    run=("name", "policy", "seed", "out_dir", "results_dir", "clean_tree"),
)
@dataclass(frozen=True)
class Settings:
    """The parameters the chapters use (their parameter cells; ``book/build.py`` small settings)."""

    name: str = "full"
    policy: str = "data/policy"
    n_trials: int = FULL.n_trials  # the scale (trials, impulses, seed, folds): vpush_lib.settings
    impulse_min: float = FULL.impulse_min
    impulse_max: float = FULL.impulse_max
    seed: int = FULL.seed
    out_dir: str = "data/trials"
    results_dir: str = "data/results"
    max_points: int = 6000          # t-SNE (chapter 03)
    perplexity: float = 30.0
    k: int = FULL.k                 # folds of Table II (chapter 05)
    off_com_trials: int = 200       # the policy pushed off the CoM (torso, thighs, shins; 0: none), beside Table II
    controller_trials: int = 300    # the positive control (chapter 05; 0: skip)
    rung_a_trials: int = 60         # rung (a): the paper's closed loop with a known t_f law
    rung_a_reference_trials: int = 100  # rung (a) from the independent generator, per reading
    controller_impulse_max: float = 100.0
    controller_off_com_trials: int = 60  # the controller pushed off the CoM, beside rung (b)
    controller_law_trials: int = 200  # rung (c): the controller with a known t_f law (0: skip)
    side_push_probe: bool = True    # capturability: replay the policy's side pushes at the bound and its max
    controller_law: tuple[float, float] = (0.4, 4.0)  # its t_f = a + b d (s, d in m)
    tracking_per_link: int = 6      # trials per pushed link run again for the controller's tracking innovation
    loss_sources_per_strategy: int = 10  # rung (b) trials per strategy run again beside the controller's plan
    second_policy: str = "data/runs/protocol_s500_516k"  # decoded beside Table II on pushes drawn alike (chapter 05)
    second_trials: int = 400        # its trials, drawn as Table II's (equal counts: the same pushes; 0: skip); 400 keeps a fresh make book short
    previous_policy: str = "data/runs/lab_offset_push1000_s0"  # the policy shipped before data/policy, decoded alike
    previous_trials: int = 400      # its trials, drawn as Table II's (0: skip; the small settings skip it)
    human_trials: int = 60          # the human surrogate (chapter 08)
    human_k: int = 5
    noise_synthetic_trials: int = 30  # the noise-robustness sweep (chapter 08): synthetic trials per rate,
    noise_surrogate_trials: int = 60  # surrogate trials per noise level (human_trials and human_k: Table III's),
    noise_policy_trials: int = 200    # and the policy's, of Table II's trials
    noise_k: int = 5
    wbc: bool = True                # evaluate the engineered controller (chapter 07); else keep data/results'
    tol_ns: float = 5.0
    models: tuple[str, ...] = ("mjmpc", "pd", "lqr", "first_order")  # Table II's decoders: the MJMPC and its rivals
    matched_margin: float = 1.1     # each direction's impulses up to this x the policy's max impulse there (0: impulse_min..max)
    policy_settle_s: float = 1.5    # the policy's pushes no earlier (s after the reset): its hand-over from the reset's hold settles first
    quiet_trials: int = 20          # unpushed trials in Table II's window: the noise floor (0: the pushes <= 5 N s)
    pd_hold_trials: int = 200       # the PD hold's own trials: a measured set of the discrimination rung (0: skip)
    clean_tree: bool = True         # refuse to write from a modified checkout (the committed results are the code's)

    @property
    def results(self) -> Path:
        return resolve(self.results_dir)


#: The full settings are the paper's (2000 pushes over 0-210 N s); the small ones, for tests and a quick
#: book, push over 0-100 N s so that a policy which survives up to about 85 N s (the lab preset's) leaves
#: a sample on both axes among 24 trials.
SETTINGS = {
    "full": Settings(),
    "small": Settings(name="small", n_trials=SMALL.n_trials, impulse_min=SMALL.impulse_min,
                      impulse_max=SMALL.impulse_max, out_dir="data/cache/trials_small",
                      results_dir="data/cache/results_small", max_points=400, perplexity=15.0, k=SMALL.k,
                      off_com_trials=6, controller_trials=8, rung_a_trials=12, rung_a_reference_trials=12,
                      controller_impulse_max=60.0, controller_off_com_trials=4,
                      controller_law_trials=8, side_push_probe=False,
                      tracking_per_link=1, loss_sources_per_strategy=1, second_trials=12, previous_trials=0, human_trials=20,
                      human_k=3, noise_synthetic_trials=10, noise_surrogate_trials=20, noise_policy_trials=24,
                      noise_k=3, wbc=False, clean_tree=False, quiet_trials=4, pd_hold_trials=6),
}


def settings_for(settings: str | Settings | None = None, **overrides) -> Settings:
    """``"full"``, ``"small"`` or a :class:`Settings`, with ``overrides`` replaced."""
    s = SETTINGS[settings or "full"] if not isinstance(settings, Settings) else settings
    return dataclasses.replace(s, **overrides) if overrides else s


def policy_trials(s: Settings, off_com: bool = False) -> Path:
    """The policy's trials of chapter III-A (collected once, reused from ``s.out_dir``): pushes on
    the pelvis (``CollectConfig``'s default), or with ``off_com`` the ``s.off_com_trials`` pushes off
    the CoM that chapter III-B decodes beside them."""
    from ..trials.rollouts import collect

    cfg = policy_collect_config(s)
    if off_com:
        cfg = cfg.off_com(s.off_com_trials)
    return collect(resolve_policy(s.policy), cfg, out_dir=resolve(s.out_dir), progress=False)


def matched_max_ns(s: Settings, of: str = "policy") -> tuple[float, float, float, float] | None:
    """The largest impulse (N s) of the policy's trials per direction (force forward, left, backward,
    right): ``s.matched_margin`` times the policy's max impulse there (its ``evaluation.json``), or
    ``None`` (the fixed range ``impulse_min..impulse_max``) when the margin is 0 or the policy has
    no evaluation. ``of="pd_baseline"``: the same for the policy's PD hold, measured beside it."""
    from ..learning.policy_facts import max_impulse_by_direction

    if s.matched_margin <= 0.0:
        return None
    found = max_impulse_by_direction(resolve_policy(s.policy), of=of)
    return None if found is None else tuple(round(s.matched_margin * v, 6) for v in found)  # type: ignore[return-value]


def policy_collect_config(s: Settings):
    """The :class:`~vpush_lib.trials.rollouts.CollectConfig` of the policy's trials: ``s.n_trials``
    pelvis pushes, each impulse uniform from ``s.impulse_min`` up to its direction's
    :func:`matched_max_ns` (issue 47: trials the policy can survive), else over ``impulse_min..impulse_max``
    (the paper's 0-210 N s), pushed no earlier than ``s.policy_settle_s`` after the reset: the
    lab policy's CoM drifts by centimetres in the first second after the reset's hold hands over to it,
    which a push at 0.3 s would put inside the decoded window."""
    from ..trials.rollouts import CollectConfig

    by_dir = matched_max_ns(s)
    hi = s.impulse_max if by_dir is None else max(by_dir)
    return CollectConfig(n_trials=s.n_trials, impulse_range_ns=(s.impulse_min, hi), seed=s.seed,
                         impulse_max_by_direction_ns=by_dir).pushed_after(s.policy_settle_s)


def quiet_trials_path(s: Settings) -> Path | None:
    """The policy's ``s.quiet_trials`` unpushed trials (a 0 N s push, Table II's window and trial
    length, the seed after the off-CoM set's), from which the noise floor is taken; ``None`` when 0."""
    from dataclasses import replace

    from ..trials.rollouts import collect

    if s.quiet_trials <= 0:
        return None
    cfg = replace(policy_collect_config(s), n_trials=s.quiet_trials, impulse_range_ns=(0.0, 0.0),
                  impulse_max_by_direction_ns=None, grid=0, seed=s.seed + 2)
    return collect(resolve_policy(s.policy), cfg, out_dir=resolve(s.out_dir), progress=False)


def pd_hold_trials_path(s: Settings) -> Path | None:
    """The PD hold's own push trials, a measured set of the discrimination rung: the PD hold of the
    policy's preset (``lab-pd`` for the lab's), ``s.pd_hold_trials`` pelvis pushes drawn as the
    policy's are, each direction's impulses up to ``s.matched_margin`` times the PD hold's own max
    impulse there (measured beside the policy: its ``evaluation.json``, ``pd_baseline``), the seed
    after the quiet set's; ``None`` when 0, when ``s.matched_margin`` is 0 or when the evaluation lacks the PD
    hold's max impulse."""
    from dataclasses import replace

    from ..learning import policies
    from ..learning.presets import get_preset
    from ..trials.rollouts import collect

    by_dir = matched_max_ns(s, of="pd_baseline") if s.pd_hold_trials > 0 else None
    if by_dir is None:
        return None
    cfg = replace(policy_collect_config(s), n_trials=s.pd_hold_trials, impulse_range_ns=(s.impulse_min, max(by_dir)),
                  impulse_max_by_direction_ns=by_dir, seed=s.seed + 3)
    spec = get_preset(policies.load(resolve_policy(s.policy)).preset).pd_spec
    return collect(spec, cfg, out_dir=resolve(s.out_dir), progress=False)


def controller_trials_path(s: Settings, off_com: bool = False) -> Path:
    """The engineered controller's push trials of the positive control (chapter III-B), on the
    pelvis, or with ``off_com`` the ``s.controller_off_com_trials`` pushes off the CoM beside them."""
    from ..control.controller_trials import collect_controller, settled
    from ..trials.rollouts import CollectConfig

    cfg = settled(CollectConfig(n_trials=s.controller_trials, impulse_range_ns=(0.0, s.controller_impulse_max),
                                seed=s.seed, grid=min(44, s.controller_trials)))
    if off_com:
        cfg = cfg.off_com(s.controller_off_com_trials)
    return collect_controller(cfg, out_dir=resolve(s.out_dir), progress=False)


def controller_k(s: Settings) -> int:
    return min(s.k, max(2, s.controller_trials // 4))
