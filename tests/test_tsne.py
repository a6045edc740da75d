"""t-SNE of activations: separated synthetic clusters give a high silhouette; errors are named."""

import pandas as pd
import pytest

from vpush_lib.tsne import activation_columns, embed


def _frame(rng, n=60):
    rows = []
    for label, centre in (("ankle", 0.0), ("step", 5.0), ("toe", -5.0)):
        acts = rng.normal(centre, 0.3, (n, 20))
        df = pd.DataFrame(acts, columns=[f"n_{i}" for i in range(20)])
        df["strategy"] = label
        df["t"] = 1.0
        df["push_time_s"] = 0.3
        df["trial_id"] = 0
        df["impulse_ns"] = 10.0
        rows.append(df)
    return pd.concat(rows, ignore_index=True)


def test_separated_clusters(rng):
    emb = embed(_frame(rng), max_points=180, perplexity=20, seed=0)
    assert emb.xy.shape == (180, 2) and emb.silhouette > 0.5
    assert emb.silhouette_activations > 0.5  # the clusters are separated in the activation space too
    assert set(emb.silhouette_present) == {"ankle", "step", "toe"}
    assert activation_columns(_frame(rng))[:3] == ["n_0", "n_1", "n_2"]


def test_errors(rng):
    with pytest.raises(ValueError, match="activation"):
        embed(pd.DataFrame({"t": [0.0]}))
    with pytest.raises(ValueError, match="max_points"):
        embed(_frame(rng), max_points=5)
