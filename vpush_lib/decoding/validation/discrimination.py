"""The discrimination rung of the validation ladder (``controller_decoding.json``): can the
comparison of the MJMPC with its rivals tell the controllers apart on trials whose truth is known?

Three sets, each made without the decoders' code:

* ``minimum_jerk``: :func:`~.reference_trials.reference_trials` (the receding-horizon minimum-jerk
  loop, ``reading="fixed_horizon"``, integrated by scipy): the MJMPC must win;
* ``pd``: :func:`~.rival_trials.rival_trials` of ``kind="pd"`` (a critically damped return): the
  MJMPC must not win;
* ``lqr``: ``kind="lqr"`` (the LQR of the linear inverted pendulum, CoP bounded by the feet): the
  MJMPC must not win.

Every registered decoder (:mod:`.registry`) decodes each set as Table II does
(:func:`~.fit.decode_frame`: in-sample fit per trial, k-fold laws fitted on the training folds
only, the same folds for all). Per set, model and axis the cross-validated R^2 of the total in
three readings (:func:`~.scores.readings`: mean +- std, median, pooled); the winner of an axis is
the model with the highest pooled cross-validated R^2.
"""

from __future__ import annotations

from ..fit import decode_frame
from ..params import DecoderParams
from ..registry import MODELS, decoder
from ..scores import AXES
from .reference_trials import reference_trials
from .rival_trials import rival_trials

__all__ = ["SETS", "EXPECTED", "discrimination_sets", "score_models", "discrimination_rung"]

#: The rung's sets, and for each the model that made it.
SETS = {"minimum_jerk": "mjmpc", "pd": "pd", "lqr": "lqr"}
#: What the MJMPC must do on each set.
EXPECTED = {"minimum_jerk": "mjmpc wins", "pd": "mjmpc does not win", "lqr": "mjmpc does not win"}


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
                        sets=tuple(SETS)) -> dict:
    """The rung (module docstring; ``sets``: which of :data:`SETS`): per set its :func:`score_models`,
    the truth's model (``made_by``), what the MJMPC must do (``expected``), per axis whether the MJMPC won
    (``mjmpc_wins``) and whether the expectation is met on both axes (``met``); ``all_met``."""
    out: dict = {"source": f"reference_trials / rival_trials({n_trials}, seed={seed}), {noise_m} m noise, "
                           f"k={k}, fold seed {fold_seed}", "sets": {}}
    for name, (df, _) in discrimination_sets(n_trials, seed, noise_m, sets).items():
        got = score_models(df, k=k, seed=fold_seed, params=params, n_jobs=n_jobs)
        wins = {a: got["winner"][a] == "mjmpc" for a in AXES}
        want = EXPECTED[name] == "mjmpc wins"
        got.update(made_by=SETS[name], expected=EXPECTED[name], mjmpc_wins=wins,
                   true_model_wins={a: got["winner"][a] == SETS[name] for a in AXES},
                   met=all(w == want for w in wins.values()))
        out["sets"][name] = got
    out["all_met"] = all(s["met"] for s in out["sets"].values())
    return out
