"""The discrimination rung of the validation ladder (``controller_decoding.json``): can the
comparison of the MJMPC with its rivals tell the controllers apart on trials whose truth is known?

Three sets, each made without the decoders' code:

* ``minimum_jerk``: :func:`~.reference_trials.reference_trials` (the receding-horizon minimum-jerk
  loop, ``reading="fixed_horizon"``, integrated by scipy): the MJMPC must win;
* ``pd``: :func:`~.rival_trials.rival_trials` of ``kind="pd"`` (a critically damped return): the
  MJMPC must not win;
* ``lqr``: ``kind="lqr"`` (the LQR of the linear inverted pendulum, CoP bounded by the feet): the
  MJMPC must not win;

and the measured sets of :data:`MEASURED`, trials a simulated controller made (passed in: this floor
does not simulate):

* ``pd_hold``: the PD hold's own push trials (every joint held at the nominal pose by its PD, no
  plan of the CoM at all; ``vpush_lib.report.book_settings.pd_hold_trials_path``): the MJMPC must
  not win. No decoder is its truth, so ``true_model_wins`` is ``None`` for it.

Every registered decoder (:mod:`.registry`) decodes each set as Table II does
(:func:`~.fit.decode_frame`: in-sample fit per trial, k-fold laws fitted on the training folds
only, the same folds for all). Per set, model and axis the cross-validated R^2 of the total in
three readings (:func:`~.scores.readings`: mean +- std, median, pooled); the winner of an axis is
the model with the highest pooled cross-validated R^2. Whether the MJMPC and its best rival are told
apart on an axis is a paired bootstrap over the trials (:func:`pooled_gap`): the 95 % interval of
the difference of their pooled R^2 excludes 0.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from ...errors import ParameterError
from ..fit import decode_frame, sst_by_trial
from ..params import DecoderParams
from ..registry import MODELS, decoder
from ..scores import AXES
from .reference_trials import reference_trials
from .rival_trials import rival_trials

__all__ = ["SETS", "MEASURED", "EXPECTED", "discrimination_sets", "pooled_gap", "score_models", "discrimination_rung"]

#: The rung's synthetic sets, and for each the model that made it.
SETS = {"minimum_jerk": "mjmpc", "pd": "pd", "lqr": "lqr"}
#: The rung's measured sets (simulated controllers' trials, passed to :func:`discrimination_rung`), and
#: for each the controller that made it.
MEASURED = {"pd_hold": "the PD hold (joint PD to the nominal pose)"}
#: What the MJMPC must do on each set.
EXPECTED = {"minimum_jerk": "mjmpc wins", "pd": "mjmpc does not win", "lqr": "mjmpc does not win",
            "pd_hold": "mjmpc does not win"}


def discrimination_sets(n_trials: int = 60, seed: int = 1, noise_m: float = 1e-4, sets=tuple(SETS)) -> dict:
    """``{set: (trials, truth)}`` of ``sets`` (of :data:`SETS`), ``n_trials`` each (module docstring)."""
    out = {}
    for name in sets:
        if name == "minimum_jerk":
            out[name] = reference_trials(n_trials, reading="fixed_horizon", seed=seed, noise_m=noise_m)
        else:
            out[name] = rival_trials(n_trials, kind=name, seed=seed, noise_m=noise_m)
    return out


def pooled_gap(res_a: dict, res_b: dict, axis: str, n_boot: int = 2000, seed: int = 0) -> dict:
    """The pooled cross-validated R^2 of decoding ``res_a`` less that of ``res_b`` (two
    :func:`~.fit.decode_frame` results of the same trials) on ``axis``, over the trials both scored,
    with a paired bootstrap over those trials (``n_boot`` resamples, ``seed``): ``{"gap", "ci95":
    [lo, hi], "n", "told_apart"}``, ``told_apart`` when the interval excludes 0 (``gap`` ``None``
    and not told apart below 2 common trials). Per trial ``SSE_i = (1 - R^2_i) SST_i``, so that
    ``gap = (sum SSE_b - sum SSE_a) / sum SST`` over a resample."""
    sst = sst_by_trial(res_a["trials"])
    a, b = ({int(r.trial_id): float(r.r2_cv) for r in res["cv"][res["cv"]["axis"] == axis].itertuples()}
            for res in (res_a, res_b))
    ids = sorted(set(a) & set(b))
    if len(ids) < 2:
        return {"gap": None, "ci95": None, "n": len(ids), "told_apart": False}
    w = np.array([sst[(i, axis)] for i in ids])
    sse_a, sse_b = (1.0 - np.array([a[i] for i in ids])) * w, (1.0 - np.array([b[i] for i in ids])) * w
    idx = np.random.default_rng(seed).integers(0, len(ids), size=(n_boot, len(ids)))
    with np.errstate(divide="ignore", invalid="ignore"):
        boots = (sse_b[idx].sum(axis=1) - sse_a[idx].sum(axis=1)) / w[idx].sum(axis=1)
    lo, hi = (float(v) for v in np.nanquantile(boots, [0.025, 0.975]))
    return {"gap": float((sse_b.sum() - sse_a.sum()) / w.sum()), "ci95": [lo, hi], "n": len(ids),
            "told_apart": bool(lo > 0.0 or hi < 0.0)}


def score_models(df, models=MODELS, k: int = 5, seed: int = 0, params: DecoderParams = DecoderParams(),
                 n_jobs: int = 1) -> dict:
    """Each model of ``models`` decoding ``df`` (:func:`~.fit.decode_frame`): ``{"models": {name:
    {"parameter", "unit", axis: {"n", "in_sample", "cross_validated"}}}, "winner": {axis: name}}``
    with the readings of the total (``in_sample``, ``cross_validated``: mean, std, median, pooled);
    the winner of an axis has the highest pooled cross-validated R^2 (``None``: no model scored);
    ``mjmpc_gap`` (with the MJMPC among ``models``): per axis its :func:`pooled_gap` over the best of the
    other models (``versus``): > 0 where the MJMPC is ahead."""
    out: dict = {"models": {}}
    results = {}
    for name in models:
        dec = decoder(name, params)
        res = results[name] = decode_frame(df, k=k, seed=seed, params=params, n_jobs=n_jobs, decoder=dec)
        row = {"parameter": dec.parameter, "unit": dec.unit}
        for axis in AXES:
            tot = res["table"][axis]["total"]
            row[axis] = {"n": tot["n"], "in_sample": tot["in_sample"], "cross_validated": tot[dec.held_out_name()]}
        out["models"][name] = row
    out["winner"] = {}
    for axis in AXES:
        scored = {n: m[axis]["cross_validated"]["pooled"] for n, m in out["models"].items()
                  if m[axis]["cross_validated"].get("pooled") is not None}
        out["winner"][axis] = max(scored, key=scored.get) if scored else None
    rivals = [n for n in models if n != "mjmpc"]
    if "mjmpc" in results and rivals:
        out["mjmpc_gap"] = {}
        for axis in AXES:
            pooled = {n: out["models"][n][axis]["cross_validated"].get("pooled") for n in rivals}
            scored = {n: v for n, v in pooled.items() if v is not None}
            best = max(scored, key=scored.get) if scored else rivals[0]
            out["mjmpc_gap"][axis] = {"versus": best, **pooled_gap(results["mjmpc"], results[best], axis)}
    return out


def discrimination_rung(n_trials: int = 60, seed: int = 1, k: int = 5, fold_seed: int = 0,
                        params: DecoderParams = DecoderParams(), noise_m: float = 1e-4, n_jobs: int = 1,
                        sets=tuple(SETS), measured: dict[str, tuple[pd.DataFrame, str]] | None = None) -> dict:
    """The rung (module docstring; ``sets``: which of :data:`SETS`; ``measured``: ``{name: (trials,
    source)}`` of :data:`MEASURED`'s sets): per set its :func:`score_models`, what made it (``made_by``),
    what the MJMPC must do (``expected``), per axis whether the MJMPC won (``mjmpc_wins``) and whether
    the truth's model won (``true_model_wins``; ``None`` for a measured set), whether the expectation
    is met on both axes (``met``: by the winner) and whether the MJMPC and its best rival are told
    apart (``told_apart``, per axis: :func:`pooled_gap`); a measured set also its ``source`` and
    ``n_trials``; ``all_met``."""
    unknown = sorted(set(measured or {}) - set(MEASURED))
    if unknown:
        raise ParameterError(f"discrimination_rung: measured sets {unknown} are unknown; allowed: {sorted(MEASURED)}")
    out: dict = {"source": f"reference_trials / rival_trials({n_trials}, seed={seed}), {noise_m} m noise, "
                           f"k={k}, fold seed {fold_seed}", "sets": {}}
    frames = {name: (df, SETS[name], None) for name, (df, _) in discrimination_sets(n_trials, seed, noise_m, sets).items()}
    frames.update({name: (df, MEASURED[name], source) for name, (df, source) in (measured or {}).items()})
    for name, (df, made_by, source) in frames.items():
        got = score_models(df, k=k, seed=fold_seed, params=params, n_jobs=n_jobs)
        wins = {a: got["winner"][a] == "mjmpc" for a in AXES}
        want = EXPECTED[name] == "mjmpc wins"
        got.update(made_by=made_by, expected=EXPECTED[name], mjmpc_wins=wins,
                   true_model_wins=None if source is not None else {a: got["winner"][a] == made_by for a in AXES},
                   met=all(w == want for w in wins.values()),
                   told_apart={a: got["mjmpc_gap"][a]["told_apart"] for a in AXES})
        if source is not None:
            got.update(source=source, n_trials=int(df["trial_id"].nunique()))
        out["sets"][name] = got
    out["all_met"] = all(s["met"] for s in out["sets"].values())
    return out
