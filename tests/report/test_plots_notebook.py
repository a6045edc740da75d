"""Plot helpers emit offline HTML; notebook parameter checks name the parameter."""

import numpy as np
import pandas as pd
import pytest

from vpush_lib.report import plots
from vpush_lib.report.notebook import check_params


def test_html_has_no_library_or_cdn():
    fig = plots.learning_curve(pd.DataFrame({"timesteps": [1, 2], "mean_return": [0.1, 0.2], "level_ns": [20, 30]}))
    html = plots.html(fig)
    assert "plotly-graph-div" in html and "cdn.plot.ly" not in html and len(html) < 100_000


def test_figure_builders():
    fig = plots.tsne_figure(np.zeros((4, 2)), ["ankle", "step", "step", "toe"])
    assert len(fig.data) == 3
    curves = [dict(t=np.arange(3), axis="x", row="position", y=np.zeros(3), strategy="ankle", source="mjmpc")]
    assert len(plots.trajectories(curves, "t").data) == 1
    trial = dict(trial_id=3, t=np.arange(4) * 0.04, z=np.ones(4), z_fit=np.ones(4), force_left=np.full(4, 500.0),
                 force_right=np.zeros(4))
    fig = plots.height_and_contacts([trial, {**trial, "trial_id": 4}], "h")
    assert len(fig.data) == 8  # height, plan and two feet per trial
    assert fig.data[2].y.max() == 0.5  # N shown as kN


def test_learning_curves_draw_one_line_per_run_and_row():
    full = pd.DataFrame({"timesteps": [1, 2], "mean_return": [0.1, 0.2], "level_ns": [20, 30], "survival_rate": [0.5, 0.6]})
    fig = plots.learning_curves({"a": full, "b": full.drop(columns="survival_rate")})
    assert len(fig.data) == 2 * len(plots.LEARNING_ROWS) - 1  # b has no survival column
    assert [t.name for t in fig.data if t.showlegend] == ["a", "b"]


def test_check_params():
    check_params(n=(5, 1, 10), x=(0.5, 0.0, None))
    with pytest.raises(ValueError, match=r"n_trials=-1 is out of range: allowed \[1, 10\]"):
        check_params(n_trials=(-1, 1, 10))
    with pytest.raises(ValueError, match="k"):
        check_params(k=(float("nan"), 2, 50))
