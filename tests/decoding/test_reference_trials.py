"""Rung (a) from the independent generator: each reading of eq. (5) recovers its own trials, and the
two readings are told apart (issue 37)."""

import ast
from pathlib import Path

import numpy as np
import pytest

from vpush_lib.decoding import decoder
from vpush_lib.decoding.validation import reference_trials as ref
from vpush_lib.decoding.validation import t_f_recovery
from vpush_lib.errors import ParameterError

N = 60


@pytest.fixture(scope="module")
def decoded():
    """Each generated reading decoded with each reading: {(generated, decoded): (result, truth)}."""
    out = {}
    for gen in ref.READINGS:
        df, truth = ref.reference_trials(N, reading=gen, seed=1)
        for rd in ref.READINGS:
            out[gen, rd] = decoder.decode_frame(df, k=5, seed=0, params=decoder.DecoderParams(reading=rd)), truth
    return out


def test_the_generator_shares_no_code_with_the_decoder():
    """The generator imports nothing of the decoder's model: no mjmpc, step optimiser, model or fit."""
    tree = ast.parse(Path(ref.__file__).read_text())
    names = {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    names |= {(n.module or "") for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
    assert not {m for m in names if any(k in m for k in ("mjmpc", "step_optimizer", "model", "fit", "synthetic",
                                                        "decoder", "support"))}, names


def test_the_quintic_meets_its_boundary_conditions():
    c = ref.quintic_coefficients((0.02, 0.3, -1.0), (0.1, 0.0, 0.0), 0.8)
    p = np.polynomial.polynomial
    assert [p.polyval(0.0, c), p.polyval(0.0, p.polyder(c)), p.polyval(0.0, p.polyder(c, 2))] == pytest.approx(
        [0.02, 0.3, -1.0], abs=1e-12)
    assert [p.polyval(0.8, c), p.polyval(0.8, p.polyder(c)), p.polyval(0.8, p.polyder(c, 2))] == pytest.approx(
        [0.1, 0.0, 0.0], abs=1e-12)


def test_the_two_readings_differ_at_t_f():
    """The arrival-time motion is at rest at t_f; the fixed-horizon loop is not (it comes to rest
    exponentially), so the readings are distinguishable in the data."""
    t = np.linspace(0.0, 2.0, 201)
    arrive = ref.quintic_states((0.0, 0.2, 0.0), 0.0, 0.6, t)
    loop = ref.receding_ode((0.0, 0.2, 0.0), 0.0, 0.6, t)
    i = int(np.argmin(np.abs(t - 0.6)))
    assert np.abs(arrive[i]).max() < 1e-9
    assert abs(loop[i, 0]) > 0.1 * np.abs(loop[:, 0]).max() and abs(loop[-1, 0]) < 1e-4


@pytest.mark.parametrize("reading", ref.READINGS)
def test_each_reading_recovers_its_own_trials(decoded, reading):
    """CV R^2 >= 0.98 in x and z, beside a worse null, and the in-sample t_f within half a sample at
    the median (rung (a)'s thresholds)."""
    res, truth = decoded[reading, reading]
    rec = t_f_recovery(res, truth)
    for axis in ("x", "z"):
        total = res["table"][axis]["total"]
        assert total["n"] >= 30
        assert total["cross_validated"]["mean"] >= 0.98
        assert total["null_constant_t_f"]["mean"] < total["cross_validated"]["mean"]
        assert rec[axis]["abs_error_median_s"] <= rec[axis]["half_sample_s"]
        assert rec[axis]["share_within_half_sample"] >= 0.8


@pytest.mark.parametrize("generated, read", [("arrival_time", "fixed_horizon"), ("fixed_horizon", "arrival_time")])
def test_the_other_reading_gives_t_f_back_off(decoded, generated, read):
    """Decoded with the other reading, t_f comes back off by more than two samples in x and one in z,
    on the side each reading implies: a fixed horizon reads arrival-time trials as shorter (its loop
    is slower to settle), the arrival time reads fixed-horizon trials as longer."""
    res, truth = decoded[generated, read]
    rec = t_f_recovery(res, truth)
    sign = -1.0 if read == "fixed_horizon" else 1.0
    assert sign * rec["x"]["error_median_s"] > 0.08
    assert sign * rec["z"]["error_median_s"] > 0.04


def test_bad_input_is_named():
    with pytest.raises(ParameterError, match="reading"):
        ref.reference_trials(4, reading="shrinking")
    with pytest.raises(ParameterError, match="impulse_range_ns"):
        ref.reference_trials(4, impulse_range_ns=(0.0, 200.0))
    with pytest.raises(ParameterError, match="reading"):
        decoder.DecoderParams(reading="shrinking")
