"""t-SNE of the actor's activations (paper Sec. III-A, Fig. 7).

Each 25 Hz time step is one point: the activations of all hidden neurons of the actor (175 for the
study's 100-50-25 network). scikit-learn's exact-gradient-free Barnes-Hut t-SNE projects them to 2-D;
the silhouette of the strategy labels in the embedding measures how well the strategies separate.
The same score in the activation space itself (Euclidean, 175-D) tells whether a weak separation
comes from the network or from the projection.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
from sklearn.manifold import TSNE
from sklearn.metrics import silhouette_score

from .strategies import STRATEGIES, Thresholds, calibrate, label_steps


@dataclass
class Embedding:
    """The embedding ``xy`` (n x 2), its ``labels``, the rows it came from and the silhouette."""

    xy: np.ndarray
    labels: np.ndarray
    rows: pd.DataFrame
    silhouette: float
    silhouette_present: dict[str, float]
    silhouette_activations: float = float("nan")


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
        raise ValueError("the trial data hold no activation columns n_*: collect from a network policy")
    if max_points < 10:
        raise ValueError(f"max_points must be >= 10, got {max_points}")
    if "strategy" not in df.columns:
        df = df.assign(strategy=label_steps(df, thresholds or calibrate(df)))
    rows = df[df[cols[0]].notna()]
    if after_push_only:
        rows = rows[rows["t"] >= rows["push_time_s"]]
    if len(rows) > max_points:
        rows = rows.sample(max_points, random_state=seed)
    if len(rows) < 10:
        raise ValueError(f"only {len(rows)} time steps with activations; need at least 10")
    X = rows[cols].to_numpy(dtype=np.float32)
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
                     silhouette_activations=sil_act)
