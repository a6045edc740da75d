"""t-SNE of the actor's activations (paper Sec. III-A, Fig. 7).

Each 25 Hz time step is one point: the activations of all hidden neurons of the actor (175 for the
study's 100-50-25 network). scikit-learn's exact-gradient-free Barnes-Hut t-SNE projects them to 2-D;
the silhouette of the strategy labels in the embedding measures how well the strategies separate.
The same score in the activation space itself (Euclidean, 175-D) tells whether a weak separation
comes from the network or from the projection.

The silhouette assumes compact, convex clusters; t-SNE draws regions of any shape. The
neighbourhood purity (:func:`neighbour_purity`) asks the question of Fig. 7 directly: of the
``k`` nearest points of a strategy's point, how many share its strategy, against the share a
random neighbour would (the strategy's frequency). A lift ``purity / frequency`` well above 1
means the strategy occupies regions of its own. Only neighbours from other trials count, so that
a trial's consecutive time steps do not vouch for each other.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
from sklearn.manifold import TSNE
from sklearn.metrics import silhouette_score
from threadpoolctl import threadpool_limits

from ..errors import ParameterError
from ..trials.strategies import STRATEGIES, Thresholds, calibrate, label_steps

__all__ = ["Embedding", "neighbour_purity", "activation_columns", "embed"]


@dataclass
class Embedding:
    """The embedding ``xy`` (n x 2), its ``labels``, the rows it came from and the silhouette."""

    xy: np.ndarray
    labels: np.ndarray
    rows: pd.DataFrame
    silhouette: float
    silhouette_present: dict[str, float]
    silhouette_activations: float = float("nan")
    purity: dict[str, dict[str, float]] | None = None


def neighbour_purity(xy: np.ndarray, labels: np.ndarray, k: int = 10,
                     groups: np.ndarray | None = None) -> dict[str, dict[str, float]]:
    """Per label: mean fraction of each point's ``k`` nearest neighbours (Euclidean in ``xy``, the
    point itself excluded) with the same label, the label's frequency (the chance level) and their
    ratio, the lift. With ``groups`` (e.g. trial ids) only neighbours of other groups count: the
    time steps of one trial lie next to each other and share a label, which alone would make a
    strategy look clustered."""
    from sklearn.neighbors import NearestNeighbors

    labels = np.asarray(labels)
    n = len(labels)
    if not 1 <= k < n:
        raise ParameterError(f"k must be in [1, {n - 1}] (points - 1), got {k}")
    if groups is None:
        idx = NearestNeighbors(n_neighbors=k + 1).fit(xy).kneighbors(xy, return_distance=False)[:, 1:]
        same = labels[idx] == labels[:, None]
        valid = np.ones_like(same)
    else:
        groups = np.asarray(groups)
        if len(groups) != n:
            raise ParameterError(f"groups has {len(groups)} entries for {n} points")
        k_big = min(n - 1, k + int(np.bincount(np.unique(groups, return_inverse=True)[1]).max()))
        idx = NearestNeighbors(n_neighbors=k_big + 1).fit(xy).kneighbors(xy, return_distance=False)[:, 1:]
        other = groups[idx] != groups[:, None]
        valid = other & (np.cumsum(other, axis=1) <= k)  # the k nearest of other groups
        same = (labels[idx] == labels[:, None]) & valid
    out = {}
    for s in STRATEGIES:
        mask = labels == s
        if mask.sum() == 0:
            continue
        purity, freq = float(same[mask].sum() / max(valid[mask].sum(), 1)), float(mask.mean())
        out[s] = {"purity": purity, "frequency": freq, "lift": purity / freq}
    return out


def activation_columns(df: pd.DataFrame) -> list[str]:
    """The ``n_*`` columns, in neuron order."""
    cols = [c for c in df.columns if c.startswith("n_") and c[2:].isdigit()]
    return sorted(cols, key=lambda c: int(c[2:]))


def embed(df: pd.DataFrame, max_points: int = 6000, perplexity: float = 30.0, seed: int = 0,
          after_push_only: bool = False, thresholds: Thresholds | None = None) -> Embedding:
    """t-SNE of the activations of the rows that carry them (sub-sampled to ``max_points``); labels
    with ``thresholds`` (default: :func:`calibrate` on the whole table)."""
    cols = activation_columns(df)
    if not cols:
        raise ParameterError("the trial data hold no activation columns n_*: collect from a network policy")
    if max_points < 10:
        raise ParameterError(f"max_points must be >= 10, got {max_points}")
    if "strategy" not in df.columns:
        df = df.assign(strategy=label_steps(df, thresholds or calibrate(df)))
    rows = df[df[cols[0]].notna()]
    if after_push_only:
        rows = rows[rows["t"] >= rows["push_time_s"]]
    if len(rows) > max_points:
        rows = rows.sample(max_points, random_state=seed)
    if len(rows) < 10:
        raise ParameterError(f"only {len(rows)} time steps with activations; need at least 10")
    X = rows[cols].to_numpy(dtype=np.float32)
    with threadpool_limits(limits=1):  # one OpenMP and BLAS thread: the embedding depends on the thread count
        # (the Barnes-Hut gradient sums over threads); one thread gives the same bits on any machine, and spares
        # OpenMP's spin-waits beside another process
        xy = TSNE(n_components=2, perplexity=min(perplexity, (len(rows) - 1) / 3), init="pca",
                  random_state=seed).fit_transform(X)
    labels = rows["strategy"].astype(str).to_numpy()
    present = [s for s in STRATEGIES if (labels == s).sum() >= 2]
    sil = float(silhouette_score(xy, labels)) if len(present) >= 2 else float("nan")
    per = {}
    if len(present) >= 2:
        from sklearn.metrics import silhouette_samples

        samples = silhouette_samples(xy, labels)
        per = {s: float(samples[labels == s].mean()) for s in present}
    sil_act = float(silhouette_score(X, labels)) if len(present) >= 2 else float("nan")
    return Embedding(xy=xy, labels=labels, rows=rows.drop(columns=cols), silhouette=sil, silhouette_present=per,
                     silhouette_activations=sil_act,
                     purity=neighbour_purity(xy, labels, groups=rows["trial_id"].to_numpy()))
