"""Every file of ``data/results/``, computed and written by the library (``vpush results``).

One function per result file (:data:`RESULTS`: file name -> function); each (re)computes its file
from the trials, the policy and the lower floors' writers, and writes it atomically with provenance
(:func:`vpush_lib.provenance.write_json`). :func:`build_all` runs them in dependency order with the
parameters of the paper (``"full"``) or the book's small settings (``"small"``); ``book/build.py``
runs it before executing the notebooks, which only read these files (and the trials) and plot.

Floor 7 (report): imports trials, decoding, control and human, never the CLI.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from ..decoding.outputs import RESULT_FILES
from ..errors import ParameterError
from ..learning.policy_facts import FORCE_ORDER
from ..paths import CACHE, PREVIOUS_DIR, SECOND_DIR, load_result, relative, resolve
from ..sim.stance import nominal_com_height
from .book_settings import (
    SETTINGS,
    Settings,
    controller_trials_path,
    pd_hold_trials_path,
    policy_collect_config,
    policy_trials,
    settings_for,
)
from .book_settings import controller_k as _controller_k
from .human_steps import PAPER_TABLE_III, human_trials, table_iii, table_iii_frame, write_noise_robustness
from .policy_basis import policy_basis
from .policy_steps import N_STEPS, capturability, fig1, tsne, wbc_eval

__all__ = ["Settings", "SETTINGS", "Step", "STEPS", "RESULTS", "ORDER", "decoded", "sensitivity", "second_policy_tables", "previous_policy_tables", "SECOND_DIR", "PREVIOUS_DIR", "trial_environment", "controller_law", "settings_for", "policy_trials", "controller_trials_path",
           "wbc_eval", "capturability", "tsne", "fig1", "decoder_tables", "controller_decoding",
           "table_ii_a0_fitted", "z_gait", "table_iii", "noise_robustness", "human_trials", "gait_view", "largest_height_excursions",
           "build_all", "steps_to_run", "load", "table_iii_frame", "GAIT_COLUMNS", "N_STEPS", "PAPER_TABLE_III"]


GAIT_COLUMNS = ["trial_id", "t", "survived", "push_time_s", "direction_deg", "impulse_ns", "contact_left",
                "contact_right", *[f"com_{c}" for c in ("x", "y", "z", "vx", "vy", "vz", "ax", "ay", "az")],
                "left_foot_x", "left_foot_y", "right_foot_x", "right_foot_y", "cop_x", "cop_y"]
STRATEGY_COLUMNS = ("ankle", "hip", "toe", "step", "total")


def _a0_fitted(path: Path, s: Settings, **kw) -> dict:
    """The documented negative (:mod:`vpush_lib.experiments.a0_fitted`) decoded by :mod:`vpush_lib.decoding.fit`
    with Table II's z_f and noise floor, cached as :func:`decoded` caches (``kw``: ``accel``, ``horizon``)."""
    from ..experiments.a0_fitted import A0FittedDecoder

    basis = policy_basis(s)
    dec = A0FittedDecoder(basis.params(), **kw)
    return decoded(path, dec.params, s.k, s.seed, floor=basis.floor_m, decoder=dec)


def decoded(path: Path, params=None, k: int = 5, seed: int = 0, n_jobs: int = -1,
            floor: dict[str, float] | None = None, decoder=None, axes: tuple[str, ...] | None = None) -> dict:
    """:func:`vpush_lib.decoding.fit.decode_frame` of the trial file ``path`` with ``params``
    (default: the paper's model with Valkyrie's nominal CoM height as ``z_f``; the policy's trials
    pass their :class:`~.policy_basis.PolicyBasis`'s) and the noise floor ``floor`` (m per axis;
    ``None``: calibrated on the file's small pushes), cached in ``data/cache`` by the file's hash, the
    parameters, the floor and the decoding code's digest. ``decoder``: a
    :class:`~vpush_lib.decoding.interface.Decoder` in place of the MJMPC (its ``repr`` in the key).
    ``axes``: only these axes decoded (in the key; ``None``: both)."""
    import pickle

    from ..decoding import fit as fit_module
    from ..decoding.params import DecoderParams
    from ..provenance import FIT_CODE, atomic_path, code_digest, file_sha256, load_pickle, params_hash
    from ..trials.rollouts import read_trials

    params = DecoderParams(z_nominal_m=nominal_com_height()) if params is None else params
    key = params_hash({"file": file_sha256(path), "params": dataclasses.asdict(params), "k": k, "seed": seed,
                       "code": code_digest(FIT_CODE), **({} if floor is None else {"floor": floor}),
                       **({} if decoder is None else {"decoder": repr(decoder)}),
                       **({} if axes is None else {"axes": list(axes)})})
    cache = CACHE / f"decoded_{key}.pkl"
    if cache.is_file():
        with open(cache, "rb") as fh:
            return load_pickle(fh)
    res = fit_module.decode_frame(read_trials(path), k=k, seed=seed, params=params, n_jobs=n_jobs, floor=floor,
                                  decoder=decoder, **({} if axes is None else {"axes": tuple(axes)}))
    cache.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(cache) as tmp:
        with open(tmp, "wb") as fh:
            pickle.dump(res, fh)
    return res




# --- one function per result file -----------------------------------------------------------------


def table_ii_a0_fitted(s: Settings) -> Path:
    """``table_ii_a0_fitted.json``: the old fit's Table II (mean, std, trials per cell), its in-sample
    ceiling, the noise floor, and R^2 by the start-acceleration estimate and the horizon; the paper's
    beside. Kept as the documented negative: its held-out plan fits the held-out trial's start
    acceleration and plans to that trial's own recorded rest, so it reads the trial it scores
    (``tests/decoding/test_decoder.py::test_a0_fitted_cross_validation_leaks``). Fitted, folded and
    scored by :mod:`vpush_lib.decoding.fit` (:class:`~vpush_lib.experiments.a0_fitted.A0FittedDecoder`).
    Table II is :func:`decoder_tables` (``table_ii.json``)."""
    from ..decoding import decoder
    from ..experiments import a0_fitted
    from ..provenance import provenance, write_json

    path = policy_trials(s)
    res = _a0_fitted(path, s)
    held = a0_fitted.HELD_OUT

    def cells(r, col, stat):  # {strategy: {AXIS: value}}, as the file has always held them
        return {st: {ax.upper(): (r["table"][ax][st]["n"] if stat == "n" else r["table"][ax][st][col][stat])
                     for ax in ("x", "z")} for st in STRATEGY_COLUMNS}

    modes = {}

    def add(label, r):
        for ax in ("x", "z"):
            tot = r["table"][ax]["total"]
            modes[f"{label}_{ax.upper()}"] = {"CV total": tot[held]["mean"], "in-sample mean": tot["in_sample"]["mean"],
                                              "in-sample median": tot["in_sample"]["median"]}

    for accel in a0_fitted.ACCEL_MODES:
        add(accel, res if accel == "fit" else _a0_fitted(path, s, accel=accel))
    add("fit, receding", _a0_fitted(path, s, horizon="receding"))
    paper = {st: {ax.upper(): decoder.PAPER_TABLE_II[ax][st] for ax in ("x", "z")} for st in STRATEGY_COLUMNS}
    return write_json(s.results / "table_ii_a0_fitted.json", provenance(
        {"k": s.k, "trials": relative(path), "decoder": repr(res["decoder"])}, seed=s.seed,
        ours=cells(res, held, "mean"), std=cells(res, held, "std"), n=cells(res, held, "n"),
        median=cells(res, held, "median"), pooled=cells(res, held, "pooled"),
        in_sample=cells(res, "in_sample", "mean"), noise_floor_m=res["noise_floor_m"],
        excluded_below_floor={ax: int(res["table"][ax].get("below_noise_floor", 0)) for ax in ("x", "z")},
        accel="fit", accel_modes=modes, held_out=held, paper=paper))


def decoder_tables(s: Settings) -> Path:
    """``table_ii.json``, Table II (with ``tf_models.json``, ``feasibility.json`` and ``fig10.json``,
    which the same decoding writes): :func:`vpush_lib.decoding.decoder.write_results` on the policy's
    trials, the paper's closed-loop MJMPC with ``t_f`` its only parameter, cross-validated."""
    from ..decoding import decoder
    from ..trials.rollouts import read_trials

    path = policy_trials(s)
    off = policy_trials(s, off_com=True) if s.off_com_trials > 0 else None
    basis = policy_basis(s)  # z_f the policy's standing height, the floor from its unpushed trials
    cfg = policy_collect_config(s)
    by_dir = cfg.impulse_max_by_direction_ns
    source = {"trials": relative(path), "policy": s.policy, "impulse_range_ns": list(cfg.impulse_range_ns),
              "trial_range": ({"rule": "paper: uniform over impulse_range_ns"} if by_dir is None else
                              {"rule": f"matched: uniform from {cfg.impulse_range_ns[0]:g} N s to {s.matched_margin:g} x "
                                       "the policy's max impulse in its direction (evaluation.json)",
                               "impulse_max_by_direction_ns": dict(zip(FORCE_ORDER, by_dir))}),
              "environment": trial_environment(path), "basis": basis.record()}
    decoder.write_results(read_trials(path), s.results, source, k=s.k, seed=s.seed, n_jobs=-1,
                          z_nominal_m=basis.z_f_m, progress=False, noise_floor_m=basis.floor_m,
                          decode=lambda df, params, **kw: decoded(path, params, kw["k"], kw["seed"], floor=kw.get("floor")),
                          off_com_df=None if off is None else read_trials(off),
                          off_com_source="" if off is None else f"{s.off_com_trials} pushes off the CoM ({relative(off)})",
                          models=s.models)  # the MJMPC against its rivals (Table II's rivals block)
    return s.results / "table_ii.json"


def trial_environment(path: Path) -> str:
    """The environment a trial file was collected in: its provenance's env preset (``"lab"``: the
    lab's own, :class:`vpush_lib.envs.lab.LabPushEnv`), else ``"study"`` (the paper's, the default)."""
    from ..trials.rollouts import read_provenance

    return read_provenance(path).get("env_kwargs", {}).get("preset") or "study"


#: The files one decoding writes (:func:`vpush_lib.decoding.decoder.write_results`), for the shipped
#: policy and, in :data:`SECOND_DIR`, for the second.
DECODER_FILES = RESULT_FILES


def _beside_tables(s: Settings, policy: str, n_trials: int, sub_dir: str) -> Path | None:
    """:func:`decoder_tables`'s decoding of ``policy`` (in its own environment) into ``sub_dir`` of the
    results folder, on ``n_trials`` pushes drawn by Table II's rule (its seed, pelvis pushes, each
    direction's impulses matched to that policy's own max impulse, no off-CoM set), so that policies
    are compared on pushes each can survive; ``None`` when ``n_trials`` is 0."""
    if n_trials <= 0:
        return None
    sub = dataclasses.replace(s, policy=policy, n_trials=n_trials, off_com_trials=0,
                              results_dir=str(Path(s.results_dir) / sub_dir))
    sub.results.mkdir(parents=True, exist_ok=True)
    return decoder_tables(sub)


def second_policy_tables(s: Settings) -> Path | None:
    """``second_policy/table_ii.json`` (with ``tf_models.json``, ``feasibility.json`` and ``fig10.json``
    beside it): the second policy ``s.second_policy`` on ``s.second_trials`` pushes (:func:`_beside_tables`)."""
    return _beside_tables(s, s.second_policy, s.second_trials, SECOND_DIR)


def previous_policy_tables(s: Settings) -> Path | None:
    """``previous_policy/table_ii.json`` and its three companions: the policy shipped before ``data/policy``,
    ``s.previous_policy``, on ``s.previous_trials`` pushes (:func:`_beside_tables`), so that its Table II
    row stands beside the shipped policy's."""
    return _beside_tables(s, s.previous_policy, s.previous_trials, PREVIOUS_DIR)


def _controller_model():
    """``(DecoderParams, t_f)``: the model the engineered controller implements and its own ``t_f`` (s)."""
    from ..control.controller import EngineeredController
    from ..control.controller_trials import decoder_params
    from ..envs.push_env import ValkyriePushEnv

    env = ValkyriePushEnv(sense_hz=100.0)
    try:
        ctl = EngineeredController(env)
        return decoder_params(ctl), float(ctl.cp.t_f)
    finally:
        env.close()


def controller_decoding(s: Settings) -> Path | None:
    """``controller_decoding.json``: the decoder's validation ladder (rung a: a known closed loop;
    rung b: the engineered controller's own trials, decoded with the model it implements, and
    ``rung_b_diagnosis.loss_split``: its R^2 at the controller's own ``t_f`` split by whether the CoP
    reached the soles' edge), by :func:`vpush_lib.decoding.validation.write_validation`; ``None`` when
    ``s.controller_trials`` is 0."""
    from ..control.controller_trials import loss_sources, tracking_innovation
    from ..control.wbc import WBCParams
    from ..decoding import validation
    from ..trials.rollouts import read_trials

    if s.controller_trials <= 0:
        return None
    cpath = controller_trials_path(s)
    cparams, t_f = _controller_model()
    wp = WBCParams()
    out = s.results / "controller_decoding.json"
    cdf = read_trials(cpath)
    off = {}
    if s.controller_off_com_trials > 0:
        opath = controller_trials_path(s, off_com=True)
        odf = read_trials(opath)
        tracking = {}
        for frame in (cdf, odf):  # the pelvis's, then each other link's
            part = tracking_innovation(frame, per_link=s.tracking_per_link, seed=s.seed)
            tracking = {**part, "trial_ids": {**tracking.get("trial_ids", {}), **part["trial_ids"]},
                        "by_link": {**tracking.get("by_link", {}), **part["by_link"]}}
        off = dict(off_com_df=odf, off_com_tracking=tracking,
                   off_com_source=f"engineered controller, {s.controller_off_com_trials} pushes off the CoM over "
                                  f"0-{s.controller_impulse_max:.0f} N s ({relative(opath)})")
    hold = pd_hold_trials_path(s)  # the PD hold's own trials: a measured set of the discrimination rung
    measured = None if hold is None else {"pd_hold": (read_trials(hold), f"{s.pd_hold_trials} trials of the policy's "
                                                      f"PD hold, each direction up to {s.matched_margin:g} x its own "
                                                      f"max impulse ({relative(hold)})")}
    validation.write_validation(cdf, out, cparams, k=_controller_k(s), seed=s.seed, n_synthetic=s.rung_a_trials,
                             discrimination_measured=measured, n_jobs=-1,
                             n_reference=s.rung_a_reference_trials,
                             decode_b=lambda: decoded(cpath, cparams, _controller_k(s), s.seed),
                             source=f"engineered controller, {s.controller_trials} trials over "
                                    f"0-{s.controller_impulse_max:.0f} N s ({relative(cpath)})",
                             controller_t_f_s=t_f, sole_half_m=(wp.half_length, wp.half_width),
                             diagnose=lambda res: loss_sources(res, cdf, cparams, t_f, per_strategy=s.loss_sources_per_strategy,
                                                               seed=s.seed), **off)
    return out


def gait_view(trial_path, result: dict):
    """Per held-out (trial, axis) of ``result`` (a :func:`decoded` decoding of ``trial_path``): its
    cross-validated R^2 with the trial's touchdowns, its share of power above 2 Hz and that of its
    actions (joint targets), where the file holds them."""
    import pyarrow.parquet as pq

    from ..decoding import gait
    from ..trials.rollouts import read_trials

    actions = [c for c in pq.read_schema(trial_path).names if c.startswith("a_") and c[2:].isdigit()]
    return gait.view(read_trials(trial_path, columns=GAIT_COLUMNS + actions), result["cv"])


def z_gait(s: Settings) -> Path:
    """``z_gait.json``: why z fits worse than x, for the policy and the engineered controller
    (touchdowns and the share of power above 2 Hz, :mod:`vpush_lib.decoding.gait`)."""

    from ..decoding import gait
    from ..provenance import provenance, write_json

    path = policy_trials(s)
    basis = policy_basis(s)
    sources = {"policy": gait_view(path, decoded(path, basis.params(), k=s.k, seed=s.seed, floor=basis.floor_m))}
    cpath = None
    if s.controller_trials > 0:
        cpath = controller_trials_path(s)
        sources["engineered controller"] = gait_view(cpath, decoded(cpath, _controller_model()[0],
                                                                    k=_controller_k(s), seed=s.seed))
    summary = {(name, ax): row for name, cv in sources.items() for ax, row in gait.summarize(cv).items()}
    by_td = {name: gait.r2_by_touchdowns(cv.loc[cv.axis == "z", ["trial_id", "r2"]],
                                         cv.loc[cv.axis == "z", ["trial_id", "touchdowns"]])
             for name, cv in sources.items()}
    return write_json(s.results / "z_gait.json", provenance(
        {"trials": relative(path), "controller_trials": relative(cpath) if cpath is not None else None,
         "cutoff_hz": 2.0},
        seed=s.seed, summary={f"{n}_{a}": v for (n, a), v in summary.items()},
        z_by_touchdowns={n: t.reset_index().astype({"touchdowns": str}).to_dict(orient="records")
                         for n, t in by_td.items()}))


def noise_robustness(s: Settings) -> Path:
    """``noise_robustness.json``: marker noise against the low-pass (:mod:`vpush_lib.human.noise_robustness`;
    :func:`vpush_lib.report.human_steps.write_noise_robustness`), its policy cells on Table II's trials."""
    return write_noise_robustness(s, policy_trials(s))


def largest_height_excursions(trial_path, res: dict, view, n: int = 4) -> list[dict]:
    """The ``n`` trials of ``view`` (:func:`gait_view`) whose height moves most: per trial its recorded
    height, the decoded plan at its cross-validated ``t_f`` (``res``: a :func:`decoded` decoding of
    ``trial_path``), the foot forces over the decoder's window and its cross-validated R^2 in z."""
    import numpy as np

    from ..decoding import decoder
    from ..trials.rollouts import read_trials

    params = res["params"]
    fits = res["fits"]
    zfits = fits[(fits.axis == "z") & fits["kept"]].set_index("trial_id")
    by_id = {tr.start.trial_id: tr for tr in res["trials"]}
    cv = res["cv"][res["cv"].axis == "z"].set_index("trial_id")
    top = (zfits.loc[zfits.index.isin(view.loc[view.axis == "z", "trial_id"]) & zfits.index.isin(cv.index)]
           ["peak_displacement"].sort_values(ascending=False).index[:n])
    forces = read_trials(trial_path, columns=["trial_id", "t", "force_left", "force_right"])
    panels = []
    for tid in top:
        tr = by_id[int(tid)]
        st = tr.start
        g = forces[forces.trial_id == tid].sort_values("t")
        fr = g[g.t >= st.t_start - 1e-6].iloc[:st.n]
        panels.append(dict(trial_id=int(tid), t=st.dt * np.arange(st.n), z=tr.z, impulse_ns=float(st.impulse_ns),
                           direction_deg=float(np.degrees(np.arctan2(st.u[1], st.u[0]))) % 360.0,
                           z_fit=decoder.plan(st, "z", float(cv.loc[tid, "t_f_cv"]), params),
                           force_left=fr["force_left"].to_numpy(), force_right=fr["force_right"].to_numpy(),
                           cv_r2=float(cv.loc[tid, "r2_cv"])))
    return panels


def _decode_cached(path: Path, floor: dict[str, float] | None = None):
    """A :func:`vpush_lib.decoding.fit.decode_frame`-like callable that decodes the trial file ``path``
    through the cache of :func:`decoded` with the noise floor ``floor`` (its ``df`` argument is ``path``'s table)."""
    return lambda df, params, k, seed, axes=None, **_: decoded(path, params, k, seed, floor=floor, axes=axes)


def sensitivity(s: Settings) -> Path:
    """``sensitivity.json`` (chapter III-B): how Table II's totals move with the noise floor in x,
    the end of the ``t_f`` search and the reading of eq. (5)
    (:func:`vpush_lib.experiments.sensitivity.sensitivity`), and where x's score is lost: the step
    optimiser's ``x_f`` against each trial's rest per strategy (:func:`~vpush_lib.experiments.sensitivity.x_f_error`)
    and the chain in-sample -> cross-validated with both ``x_f`` (:func:`~vpush_lib.experiments.sensitivity.where_x_is_lost`),
    for both readings."""
    from ..decoding import decoder
    from ..experiments import sensitivity as sens
    from ..provenance import provenance, write_json
    from ..trials.rollouts import read_trials

    path = policy_trials(s)
    df = read_trials(path)
    basis = policy_basis(s)  # Table II's z_f and noise floor
    decode = _decode_cached(path, basis.floor_m)
    params = basis.params()
    table = sens.sensitivity(df, params, k=s.k, seed=s.seed, decode=decode, n_jobs=-1)  # CV on every core, as decoded()
    oracle = decoded(path, basis.params(x_f_source="oracle"), s.k, s.seed, floor=basis.floor_m)
    lost = {}
    for reading in decoder.READINGS:
        res = decoded(path, dataclasses.replace(params, reading=reading), s.k, s.seed, floor=basis.floor_m)
        lost[reading] = {"x_f_error": sens.x_f_error(res),
                         "chain": {a: sens.where_x_is_lost(res["table"], oracle["table"], a) for a in ("x", "z")}}
    return write_json(s.results / "sensitivity.json", provenance(
        {"k": s.k, "trials": relative(path), "decoder": dataclasses.asdict(params)}, seed=s.seed,
        sensitivity=table, where_lost=lost, oracle_reading=oracle["params"].reading))


def controller_law(s: Settings) -> Path | None:
    """``controller_law.json``: rung (c), a known ``t_f`` law. The engineered controller runs with
    ``t_f = a + b d`` (``s.controller_law``; :attr:`vpush_lib.control.controller.ControllerParams.t_f_law`)
    over ``s.controller_law_trials`` pelvis pushes; each trial's true ``t_f`` is the law at the
    capture offset of its recorded start sample. Decoded with the model the controller implements
    (both readings): Table II, the in-sample and cross-validated ``t_f`` against the truth
    (median relative error, m s), and the span of the true ``t_f``. ``None`` when the count is 0."""
    from ..control.controller import ControllerParams
    from ..control.controller_trials import collect_controller, settled
    from ..decoding import decoder
    from ..experiments import known_law
    from ..provenance import provenance, write_json
    from ..trials.rollouts import CollectConfig

    if s.controller_law_trials <= 0:
        return None
    cp = ControllerParams(t_f_law=tuple(s.controller_law))
    cfg = settled(CollectConfig(n_trials=s.controller_law_trials, impulse_range_ns=(0.0, s.controller_impulse_max),
                                seed=s.seed + 1, grid=min(44, s.controller_law_trials)), cp)
    path = collect_controller(cfg, cp, out_dir=resolve(s.out_dir), progress=False)
    base, _ = _controller_model()
    k = min(s.k, max(2, s.controller_law_trials // 4))
    out = {}
    for reading in decoder.READINGS:
        res = decoded(path, dataclasses.replace(base, reading=reading), k, s.seed)
        out[reading] = known_law.score(res, cp)
    return write_json(s.results / "controller_law.json", provenance(
        {"controller": dataclasses.asdict(cp), "n_trials": s.controller_law_trials, "k": k,
         "trials": relative(path)}, seed=s.seed, n_survived_decoded=len(res["trials"]), **out))


@dataclass(frozen=True)
class Step:
    """One step of :func:`build_all`: its name, the function that writes its files and the files."""

    name: str
    run: Callable[[Settings], Path | None]
    files: tuple[str, ...]


#: The steps of :func:`build_all`, in dependency order (capturability reads wbc_eval.json; sensitivity
#: and z_gait reuse the decodings decoder_tables cached).
STEPS: tuple[Step, ...] = (
    Step("wbc_eval", wbc_eval, ("wbc_eval.json",)),
    Step("capturability", capturability, ("capturability.json",)),
    Step("tsne", tsne, ("tsne.json",)),
    Step("fig1", fig1, ("fig1.json",)),
    Step("decoder_tables", decoder_tables, DECODER_FILES),
    Step("second_policy_tables", second_policy_tables, tuple(f"{SECOND_DIR}/{f}" for f in DECODER_FILES)),
    Step("previous_policy_tables", previous_policy_tables, tuple(f"{PREVIOUS_DIR}/{f}" for f in DECODER_FILES)),
    Step("sensitivity", sensitivity, ("sensitivity.json",)),
    Step("controller_decoding", controller_decoding, ("controller_decoding.json",)),
    Step("controller_law", controller_law, ("controller_law.json",)),
    Step("table_ii_a0_fitted", table_ii_a0_fitted, ("table_ii_a0_fitted.json",)),
    Step("z_gait", z_gait, ("z_gait.json",)),
    Step("table_iii", table_iii, ("table_iii.json",)),
    Step("noise_robustness", noise_robustness, ("noise_robustness.json",)),
)
#: Each result file and the function that writes it (the decoder's four files come from one call).
RESULTS: dict[str, Callable[[Settings], Path | None]] = {f: st.run for st in STEPS for f in st.files}
ORDER = tuple(st.name for st in STEPS)


def build_all(settings: str | Settings = "full", only: list[str] | None = None, log: Callable[[str], None] | None = print,
              reuse: bool = False, clock=None) -> dict[str, Path | None]:
    """Run the steps of :data:`ORDER` (or those named in ``only``: step names, or result file names
    with or without ``.json``) with ``settings``; a line per step through ``log``, with the time so
    far and the time left (``clock``: a :class:`~.progress.TimeLeft` whose plan holds these steps,
    e.g. the whole book's; default one over these steps from the last measured build,
    ``bench/results/timings.json``). ``wbc_eval`` runs only where ``settings.wbc`` (the small
    settings keep ``data/results/wbc_eval.json``). Returns ``{step: written path or None}``.

    With ``reuse`` (and no ``only``) nothing runs when the last complete build of these settings on
    this checkout had the same :func:`vpush_lib.report.inputs.inputs_digest` and its files are all there (a stamp in
    ``data/cache``, never committed: a fresh clone always computes)."""
    from ..trials import store
    from . import inputs, progress

    s = settings_for(settings)
    steps = steps_to_run(s, only)
    clock = progress.TimeLeft.measured(steps, fresh=store.fresh()) if clock is None else clock
    digest = inputs.inputs_digest(s) if only is None else None
    if reuse and digest is not None and (paths := inputs.reusable(s, digest)) is not None:
        clock.skip(steps)
        if log:
            log(f"results ({s.name} settings): inputs unchanged since their last build (digest {digest}), reused")
        return paths
    if s.clean_tree:
        from ..provenance import git_revision

        rev = git_revision()
        if rev.endswith("-dirty"):
            raise ParameterError(f"results with settings {s.name!r} are built from a clean tree only (clean_tree=True), "
                                 f"and the checkout is {rev}: commit or stash the changes first (git status)")
    by_name = {st.name: st for st in STEPS}
    s.results.mkdir(parents=True, exist_ok=True)
    done, t0 = {}, time.time()
    for i, name in enumerate(steps, 1):
        t1 = time.time()
        if log:
            log(f"[{i}/{len(steps)}] {name} ({s.name} settings, {time.time() - t0:.0f} s so far{clock.text()})")
        done[name] = by_name[name].run(s)
        clock.finished(name, time.time() - t1)
        if log:
            where = relative(done[name]) if done[name] is not None else "skipped (no controller trials)"
            log(f"  {name}: {where} in {time.time() - t1:.0f} s")
    if digest is not None:  # a complete build: what the next reuse compares against
        inputs.record(s, digest, done)
    return done


def steps_to_run(settings: str | Settings, only: list[str] | None = None) -> list[str]:
    """The names of the steps :func:`build_all` runs, in :data:`STEPS`' order: those named in ``only``
    (step names, or result file names with or without ``.json``), else all (``wbc_eval`` only where
    ``settings.wbc``); an unknown name is a :class:`~vpush_lib.errors.ParameterError` naming the known."""
    s = settings_for(settings)
    order = [st.name for st in STEPS]
    if not only:
        return [n for n in order if n != "wbc_eval" or s.wbc]
    names = set()
    for o in only:
        o = o[:-5] if o.endswith(".json") else o
        name = next((st.name for st in STEPS if f"{o}.json" in st.files), o)
        if name not in order:
            raise ParameterError(f"unknown result {o!r}: one of {', '.join(order)} or a file of "
                                 f"{', '.join(sorted(RESULTS))}")
        names.add(name)
    return [n for n in order if n in names]


def load(settings: str | Settings, name: str):
    """The JSON of the result file ``name`` in the results folder of ``settings``."""
    return load_result(settings_for(settings).results / name)
