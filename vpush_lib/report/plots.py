"""Plotly figures of the study; :func:`show` embeds one in a notebook without the plotly library
(the book serves one local ``plotly.min.js``), so pages render offline."""

from __future__ import annotations

import numpy as np
import pandas as pd
import plotly.graph_objects as go
from plotly.subplots import make_subplots

from ..decoding.tf_law import TfModel
from ..trials.strategies import COLORS, STRATEGIES

__all__ = ["fig10", "fig9_models", "html", "show", "learning_curve", "LEARNING_ROWS", "learning_curves", "tsne_figure", "fig9",
           "trajectories", "height_and_contacts", "table_html"]


def html(fig: go.Figure) -> str:
    """The figure as an HTML fragment that relies on a page-level ``plotly.min.js``."""
    return fig.to_html(include_plotlyjs=False, include_mathjax=False, full_html=False)


def show(fig: go.Figure):
    """Display ``fig`` in a notebook as offline HTML (and return the display object)."""
    from IPython.display import HTML, display

    obj = HTML(html(fig))
    display(obj)
    return obj


def learning_curve(log: pd.DataFrame, title: str = "TRPO training") -> go.Figure:
    """Mean return and curriculum level over timesteps."""
    fig = make_subplots(specs=[[{"secondary_y": True}]])
    fig.add_scatter(x=log["timesteps"], y=log["mean_return"], name="mean return", mode="lines")
    fig.add_scatter(x=log["timesteps"], y=log["level_ns"], name="curriculum level (N s)", mode="lines",
                    secondary_y=True)
    fig.update_layout(title=title, xaxis_title="policy steps (25 Hz)", height=380)
    fig.update_yaxes(title_text="mean episode return", secondary_y=False)
    fig.update_yaxes(title_text="max push (N s)", secondary_y=True)
    return fig


LEARNING_ROWS = (("level_ns", "curriculum level (N s)"), ("survival_rate", "survival (share of episodes)"),
                 ("mean_return", "mean episode return"))
"""The rows of :func:`learning_curves`: training-log column and axis title."""


def learning_curves(logs: dict[str, pd.DataFrame], title: str = "Learning curves") -> go.Figure:
    """One line per run (``{name: training log}``) in each row of :data:`LEARNING_ROWS`, over the
    run's own policy steps (25 Hz); a log lacking a row's column is left out of that row."""
    fig = make_subplots(rows=len(LEARNING_ROWS), cols=1, shared_xaxes=True, vertical_spacing=0.04)
    palette = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f",
               "#bcbd22", "#17becf")
    for i, (name, log) in enumerate(logs.items()):
        color = palette[i % len(palette)]
        for row, (col, _) in enumerate(LEARNING_ROWS, start=1):
            if col in log:
                fig.add_scatter(x=log["timesteps"], y=log[col], name=name, legendgroup=name, mode="lines",
                                line=dict(color=color, width=1), showlegend=row == 1, row=row, col=1)
    for row, (_, label) in enumerate(LEARNING_ROWS, start=1):
        fig.update_yaxes(title_text=label, row=row, col=1)
    fig.update_xaxes(title_text="policy steps of the run (25 Hz)", row=len(LEARNING_ROWS), col=1)
    fig.update_layout(title=title, height=260 * len(LEARNING_ROWS))
    return fig


def tsne_figure(embedding: np.ndarray, labels, title: str = "t-SNE of the actor's activations (Fig. 7)",
                hover=None) -> go.Figure:
    """2-D embedding coloured by strategy."""
    labels = np.asarray(labels)
    fig = go.Figure()
    for s in STRATEGIES:
        m = labels == s
        if m.any():
            fig.add_scattergl(x=embedding[m, 0], y=embedding[m, 1], mode="markers", name=f"{s} ({m.sum()})",
                              marker=dict(size=4, color=COLORS[s], opacity=0.7),
                              text=None if hover is None else np.asarray(hover)[m])
    fig.update_layout(title=title, xaxis_title="t-SNE 1", yaxis_title="t-SNE 2", height=520)
    return fig


def fig9(fits: pd.DataFrame, models: dict, title: str = "Fig. 9: t_f over CoM displacement") -> go.Figure:
    """Fitted ``t_f`` against displacement per axis, with the fitted model curves."""
    fig = make_subplots(rows=1, cols=2, subplot_titles=("x (along the push)", "z (height)"))
    for col, axis in enumerate(("x", "z"), start=1):
        f = fits[fits["axis"] == axis]
        if "above_floor" in f.columns:
            low = f[~f["above_floor"]]
            if len(low):
                fig.add_scatter(x=low["displacement"], y=low["t_f"], mode="markers", name="below noise floor",
                                legendgroup="floor", showlegend=(col == 1), marker=dict(color="lightgrey", size=4),
                                row=1, col=col)
            f = f[f["above_floor"]]
        for s in STRATEGIES:
            g = f[f["strategy"] == s]
            if len(g):
                fig.add_scatter(x=g["displacement"], y=g["t_f"], mode="markers", name=s, legendgroup=s,
                                showlegend=(col == 1), marker=dict(color=COLORS[s], size=5), row=1, col=col)
        if len(f):
            d = np.linspace(0, f["displacement"].max(), 100)
            for kind, model in models.get(axis, {}).items():
                if model is None:
                    continue  # too few trials above the noise floor
                fig.add_scatter(x=d, y=model.predict(d), mode="lines", name=f"{kind} fit", legendgroup=kind,
                                showlegend=(col == 1), line=dict(dash="dash" if kind == "quadratic" else "solid",
                                                                 color="black"), row=1, col=col)
        fig.update_xaxes(title_text="peak displacement (m)", row=1, col=col)
        fig.update_yaxes(title_text="t_f (s)", row=1, col=col)
    fig.update_layout(title=title, height=420)
    return fig


def fig9_models(tf_models: dict, abscissa: str = "peak_displacement",
                title: str = "Fig. 9: t_f over CoM displacement (decoder, in-sample t_f per trial)") -> go.Figure:
    """:func:`fig9` from one variant of ``tf_models.json`` (:func:`vpush_lib.decoding.decoder.tf_models`):
    its per-trial points over ``abscissa`` (``"peak_displacement"``, the paper's, or
    ``"start_displacement"``, the cross-validation's) and its two laws on that abscissa."""
    rows = []
    for axis, pts in tf_models["points"].items():
        for i in range(len(pts["t_f"])):
            rows.append(dict(axis=axis, t_f=pts["t_f"][i], displacement=pts[abscissa][i], strategy=pts["strategy"][i],
                             above_floor=bool(pts["above_floor"][i])))
    models = {axis: {kind: None if law is None else TfModel(kind, np.asarray(law["coef"]), law["knot"])
                     for kind, law in tf_models[axis][abscissa].items()} for axis in tf_models["points"]}
    fig = fig9(pd.DataFrame(rows), models, title)
    fig.update_xaxes(title_text=abscissa.replace("_", " ") + " (m)")
    return fig


def trajectories(curves: list[dict], title: str, rows: tuple[str, ...] = ("position", "velocity"),
                 units: tuple[str, ...] = ("m", "m/s")) -> go.Figure:
    """Fig. 10 / Fig. 13 style panels: one column per axis, MJMPC solid, recording dashed.

    Each curve: ``dict(t, axis ('x' or 'z'), row, y, strategy, source ('mjmpc' or 'policy'))``.
    """
    fig = make_subplots(rows=len(rows), cols=2, shared_xaxes=True,
                        column_titles=("x (along the push)", "z (height)"))
    shown = set()
    for c in curves:
        col = 1 if c["axis"] == "x" else 2
        r = rows.index(c["row"]) + 1
        key = (c["strategy"], c["source"])
        fig.add_scatter(x=c["t"], y=c["y"], mode="lines", name=f"{c['strategy']} ({c['source']})",
                        legendgroup=c["strategy"], showlegend=key not in shown,
                        line=dict(color=COLORS.get(c["strategy"], "gray"),
                                  dash="solid" if c["source"] == "mjmpc" else "dash"), row=r, col=col)
        shown.add(key)
    for r, (name, unit) in enumerate(zip(rows, units), start=1):
        fig.update_yaxes(title_text=f"{name} ({unit})", row=r, col=1)
    fig.update_xaxes(title_text="time after the push (s)", row=len(rows))
    fig.update_layout(title=title, height=260 * len(rows))
    return fig


def fig10(curves: dict, title: str = "Fig. 10: the policy (dashed) and the decoded MJMPC (solid), per strategy") -> go.Figure:
    """Fig. 10 from ``fig10.json``'s ``paper_model`` (:func:`vpush_lib.decoding.decoder.fig10_curves`):
    left column x (along the push) position, velocity and the inverted pendulum's kick force;
    right column z position, velocity and pivot torque; one colour per strategy."""
    rows = []
    for s, c in curves.get("strategies", {}).items():
        for source in ("mjmpc", "policy"):
            d = c[source]
            for axis, series in (("x", ("x", "xdot", "force")), ("z", ("z", "zdot", "torque"))):
                for row, key in zip(("position", "velocity", "force | torque"), series):
                    rows.append(dict(t=c["t"], axis=axis, row=row, y=d[key], strategy=s, source=source))
    return trajectories(rows, title, rows=("position", "velocity", "force | torque"), units=("m", "m/s", "N | N m"))


def height_and_contacts(trials: list[dict], title: str) -> go.Figure:
    """One row per trial: the CoM height (recording dashed, MJMPC solid; m) and the normal force
    under each foot (kN) against time after the push (s).

    Each trial: ``dict(trial_id, t, z, z_fit, force_left, force_right)`` (arrays on the same ``t``).
    """
    fig = make_subplots(rows=len(trials), cols=2, shared_xaxes=True,
                        column_titles=("CoM height (m)", "normal force (kN)"))
    for r, tr in enumerate(trials, start=1):
        first = r == 1
        fig.add_scatter(x=tr["t"], y=tr["z"], mode="lines", name="policy", legendgroup="policy", showlegend=first,
                        line=dict(color="black", dash="dash"), row=r, col=1)
        fig.add_scatter(x=tr["t"], y=tr["z_fit"], mode="lines", name="MJMPC", legendgroup="mjmpc", showlegend=first,
                        line=dict(color="royalblue"), row=r, col=1)
        for side, color in (("left", "firebrick"), ("right", "seagreen")):
            fig.add_scatter(x=tr["t"], y=np.asarray(tr[f"force_{side}"]) / 1000.0, mode="lines", name=f"{side} foot",
                            legendgroup=side, showlegend=first, line=dict(color=color), row=r, col=2)
        fig.update_yaxes(title_text=f"trial {tr['trial_id']}", row=r, col=1)
    fig.update_xaxes(title_text="time after the push (s)", row=len(trials))
    fig.update_layout(title=title, height=max(260, 200 * len(trials)))
    return fig


def table_html(df: pd.DataFrame, caption: str = "") -> str:
    """A small HTML table (pandas) with a caption."""
    return (f"<p><b>{caption}</b></p>" if caption else "") + df.to_html(float_format=lambda v: f"{v:.3f}")
