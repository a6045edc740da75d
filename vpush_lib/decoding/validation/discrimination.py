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
the model with the highest pooled cross-validated R^2.
"""

from __future__ import annotations

import pandas as pd

from ...errors import ParameterError
from ..fit import decode_frame
from ..params import DecoderParams
from ..registry import MODELS, decoder
from ..scores import AXES
from .reference_trials import reference_trials
from .rival_trials import rival_trials

__all__ = ["SETS", "MEASURED", "EXPECTED", "discrimination_sets", "score_models", "discrimination_rung"]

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


def score_models(df, models=MODELS, k: int = 5, seed: int = 0, params: DecoderParams = DecoderParams(),
                 n_jobs: int = 1) -> dict:
    """Each model of ``models`` decoding ``df`` (:func:`~.fit.decode_frame`): ``{"models": {name:
    {"parameter", "unit", axis: {"n", "in_sample", "cross_validated"}}}, "winner": {axis: name}}``
    with the readings of the total (``in_sample``, ``cross_validated``: mean, std, median, pooled);
    the winner of an axis has the highest pooled cross-validated R^2 (``None``: no model scored)."""
    out: dict = {"models": {}}
    for name in models:
        dec = decoder(name, params)
        res = decode_frame(df, k=k, seed=seed, params=params, n_jobs=n_jobs, decoder=dec)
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
    return out


def discrimination_rung(n_trials: int = 60, seed: int = 1, k: int = 5, fold_seed: int = 0,
                        params: DecoderParams = DecoderParams(), noise_m: float = 1e-4, n_jobs: int = 1,
                        sets=tuple(SETS), measured: dict[str, tuple[pd.DataFrame, str]] | None = None) -> dict:
    """The rung (module docstring; ``sets``: which of :data:`SETS`; ``measured``: ``{name: (trials,
    source)}`` of :data:`MEASURED`'s sets): per set its :func:`score_models`, what made it (``made_by``),
    what the MJMPC must do (``expected``), per axis whether the MJMPC won (``mjmpc_wins``) and whether
    the truth's model won (``true_model_wins``; ``None`` for a measured set) and whether the expectation
    is met on both axes (``met``); a measured set also its ``source`` and ``n_trials``; ``all_met``."""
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
                   met=all(w == want for w in wins.values()))
        if source is not None:
            got.update(source=source, n_trials=int(df["trial_id"].nunique()))
        out["sets"][name] = got
    out["all_met"] = all(s["met"] for s in out["sets"].values())
    return out
