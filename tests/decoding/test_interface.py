"""The one decoder interface (decoding/interface.py): every implementation fits, plans and gives its
law's feature alike, the MJMPC behind it is the paper's decoder unchanged, and all decoders are
folded on the same trials."""

import math

import numpy as np
import pandas as pd
import pytest

from vpush_lib.decoding import decoder, model, registry
from vpush_lib.decoding.interface import Decoder
from vpush_lib.decoding.mjmpc_decoder import MJMPC, MJMPCArrivalTime, OracleXf
from vpush_lib.decoding.trial import noise_floor, start_displacement, trials_from_frame
from vpush_lib.decoding.validation.reference_trials import reference_trials
from vpush_lib.errors import ParameterError

#: Every implementation: the registered decoders and the MJMPC's other readings.
IMPLEMENTATIONS = [*(lambda n=n: registry.decoder(n) for n in registry.MODELS), MJMPCArrivalTime, OracleXf]
UNITS = {"t_f": "s", "omega_n": "rad/s", "rho": "-", "tau": "s"}


@pytest.fixture(scope="module")
def frame():
    df, _ = reference_trials(20, reading="fixed_horizon", seed=4)
    return df, trials_from_frame(df)


@pytest.mark.parametrize("make", IMPLEMENTATIONS, ids=lambda m: m().name)
def test_every_implementation_fits_plans_and_gives_its_feature(frame, make):
    """fit: a parameter inside its bounds whose plan scores the returned R^2; plan_many: one row of
    n samples per value, in the recording's unit (m: the plan starts where the trial does);
    feature: the start displacement (m); a law's prediction stays in the bounds."""
    df, trials = frame
    dec = make()
    assert isinstance(dec, Decoder) and dec.name and UNITS[dec.parameter] == dec.unit
    lo, hi = dec.bounds
    assert 0 < lo < hi
    floor = noise_floor(df)
    tr = next(t for t in trials if np.ptp(t.x) > 3 * floor["x"] and np.ptp(t.z) > 3 * floor["z"])
    for axis in ("x", "z"):
        y = tr.y(axis)
        value, score = dec.fit(tr, axis)
        assert lo <= value <= hi and math.isfinite(score) and score <= 1.0
        assert decoder.r2(y, dec.plan(tr, axis, value)) == pytest.approx(score, abs=1e-9)
        values = np.geomspace(lo, hi, 5)[1:4]
        rows = dec.plan_many(tr, axis, values)
        assert rows.shape == (3, tr.start.n) and np.all(np.isfinite(rows))
        np.testing.assert_allclose(rows[1], dec.plan(tr, axis, values[1]), rtol=0, atol=1e-12)
        assert abs(rows[0, 0] - y[0]) < 0.01 and np.max(np.abs(rows - y)) < 0.2  # metres, from the trial's start
        d = dec.feature(tr.start, axis)
        assert d == start_displacement(tr.start, axis, dec.params) and d >= 0
        assert np.allclose(dec.from_law(dec.to_law(values)), values)
        law = decoder.fit_tf_model(np.array([0.0, 0.05, 0.1, 0.2]), dec.to_law([lo, lo, hi, hi]))
        law.t_range = dec.law_range()
        assert lo - 1e-9 <= dec.predict(law, 10.0) <= hi + 1e-9 and lo - 1e-9 <= dec.predict(law, -10.0) <= hi + 1e-9


def test_the_mjmpc_behind_the_interface_is_the_decoders_model(frame):
    """MJMPC.plan is model.plan, and decode_frame through the interface gives the default path's
    fits, held-out rows and Table II for each reading (the old function path, now its default)."""
    df, trials = frame
    for P in (decoder.DecoderParams(), decoder.DecoderParams(reading="arrival_time")):
        dec = MJMPC(P)
        tr = trials[5]
        for axis in ("x", "z"):
            np.testing.assert_array_equal(dec.plan(tr, axis, 0.6), model.plan(tr.start, axis, 0.6, P))
        a = decoder.decode_frame(df, k=3, params=P)
        b = decoder.decode_frame(df, k=3, decoder=MJMPC(P))
        pd.testing.assert_frame_equal(a["fits"], b["fits"], check_exact=True)
        pd.testing.assert_frame_equal(a["cv"], b["cv"], check_exact=True)
        assert a["table"] == b["table"]
    assert OracleXf().held_out_name() == "held_out_t_f_oracle_x_f" and MJMPC().held_out_name() == "cross_validated"


def test_every_decoder_is_folded_on_the_same_trials(frame):
    """A rival's held-out rows are the MJMPC's: the same (fold, trial, axis), the same strategy labels."""
    df, _ = frame
    keys = None
    for name in registry.MODELS:
        cv = decoder.decode_frame(df, k=3, decoder=registry.decoder(name))["cv"]
        got = set(zip(cv["fold"], cv["trial_id"], cv["axis"], cv["strategy"]))
        assert got
        keys = got if keys is None else keys
        assert got == keys, name


def test_the_registry_names_the_known_models():
    assert registry.check_models(["pd", "mjmpc", "pd"]) == ("pd", "mjmpc")
    with pytest.raises(ParameterError, match="mjmpc, pd, lqr, first_order"):
        registry.check_models(["mjmpc", "nope"])
    with pytest.raises(ParameterError, match="oracle"):
        registry.decoder("pd", decoder.DecoderParams(x_f_source="oracle"))
