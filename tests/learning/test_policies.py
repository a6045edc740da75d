"""Policy specifications: folders, zips, 'pd', module:callable, and their errors."""

import numpy as np
import pytest

from vpush_lib.learning import policies


def test_pd_and_callable():
    assert np.all(policies.load("pd")(np.zeros(47)) == 0)
    pol = policies.load("tests.policies_for_tests:hold")
    assert pol(np.zeros(47)).shape == (11,)


@pytest.mark.parametrize("spec, exc, match", [
    ("tests.policies_for_tests:nothing", ValueError, "no callable"),
    ("no_such_module_xyz:f", ModuleNotFoundError, "no_such_module_xyz"),
    ("/nonexistent/model.zip", FileNotFoundError, "does not exist"),
    ("just-a-word", FileNotFoundError, "neither"),
])
def test_bad_specs(spec, exc, match):
    with pytest.raises(exc, match=match):
        policies.load(spec)


def test_not_a_model(tmp_path):
    bad = tmp_path / "m.zip"
    bad.write_bytes(b"junk")
    with pytest.raises(ValueError, match="not a loadable"):
        policies.load(bad)
    (tmp_path / "empty").mkdir()
    with pytest.raises(FileNotFoundError, match="model.zip"):
        policies.load(tmp_path / "empty")


def test_evaluation_keeps_the_settings_a_policy_acts_through():
    p = policies.Policy()
    p.env_kwargs = {"sense_hz": 100.0, "action_filter_hz": 4.0, "reference_prob": 0.3, "episode_s": 5.0}
    kw = policies.eval_env_kwargs(p)
    assert kw == {"sense_hz": 100.0, "action_filter_hz": 4.0, "ground_truth": True}  # no training-only settings
