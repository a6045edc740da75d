"""vpush_lib.decoding.outputs.median_trial: one pick of a strategy's median trial for fig10.json and report.md."""

import pandas as pd
import pytest

from vpush_lib.decoding.outputs import median_trial
from vpush_lib.errors import ParameterError


def test_an_even_count_picks_the_lower_median():
    r2 = pd.Series([0.9, 0.1, 0.5, 0.7], index=[11, 12, 13, 14])  # sorted: 12 (0.1), 13 (0.5), 14 (0.7), 11 (0.9)
    assert median_trial(r2) == 13


def test_an_odd_count_picks_the_median_and_ties_keep_the_trial_order():
    assert median_trial(pd.Series([0.3, 0.2, 0.1], index=[5, 6, 7])) == 6
    assert median_trial(pd.Series([0.5, 0.5, 0.5, 0.5], index=[4, 3, 2, 1])) == 3  # stable: the second listed


def test_no_trial_is_a_clear_error():
    with pytest.raises(ParameterError, match="at least one"):
        median_trial(pd.Series([], dtype=float))
