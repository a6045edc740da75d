"""t-SNE of activations: separated synthetic clusters give a high silhouette; errors are named."""

import pandas as pd
import pytest

from vpush_lib.decoding.tsne import activation_columns, embed


def _frame(rng, n=60):
    rows = []
    for j, (label, centre) in enumerate((("ankle", 0.0), ("step", 5.0), ("toe", -5.0))):
        acts = rng.normal(centre, 0.3, (n, 20))
        df = pd.DataFrame(acts, columns=[f"n_{i}" for i in range(20)])
        df["strategy"] = label
        df["t"] = 1.0
        df["push_time_s"] = 0.3
        df["trial_id"] = [j * n + i // 5 for i in range(n)]  # trials of 5 time steps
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


def test_neighbour_purity_separates_regions_from_mixtures(rng):
    import numpy as np

    from vpush_lib.decoding.tsne import neighbour_purity

    # two ring-shaped regions (no convex clusters) and one label mixed into both rings at random
    a = rng.uniform(0, 2 * np.pi, 300)
    ring = np.c_[np.cos(a), np.sin(a)]
    b = rng.uniform(0, 2 * np.pi, 150)
    mixed = np.c_[np.cos(b), np.sin(b)] * rng.choice([1.0, 3.0], 150)[:, None]
    xy = np.r_[ring * 1.0, ring * 3.0, mixed]
    labels = np.array(["ankle"] * 300 + ["step"] * 300 + ["toe"] * 150)
    pur = neighbour_purity(xy, labels, k=10)
    assert pur["step"]["purity"] > 0.7 and pur["step"]["lift"] > 1.7  # its ring, shared with the mixed label
    assert pur["toe"]["lift"] < 1.5  # mixed into the others: about the chance level
    assert pur["ankle"]["frequency"] == 0.4
    with pytest.raises(ValueError, match="k must be"):
        neighbour_purity(xy[:5], labels[:5], k=5)


def test_embedding_reports_purity(rng):
    emb = embed(_frame(rng), max_points=180, perplexity=20, seed=0)
    assert all(v["lift"] > 2.5 for v in emb.purity.values())  # three separated blobs: about 3x chance


def test_purity_ignores_neighbours_from_the_same_trial(rng):
    import numpy as np

    from vpush_lib.decoding.tsne import neighbour_purity

    # each trial is a tight blob of one random label: neighbours within a trial agree, across do not
    centres = rng.uniform(-50, 50, (60, 2))
    xy = np.repeat(centres, 20, axis=0) + rng.normal(0, 0.01, (1200, 2))
    trial_labels = rng.choice(["ankle", "step"], 60)
    labels = np.repeat(trial_labels, 20)
    groups = np.repeat(np.arange(60), 20)
    assert neighbour_purity(xy, labels, k=10)["step"]["purity"] == 1.0  # the trial vouches for itself
    lift = neighbour_purity(xy, labels, k=10, groups=groups)["step"]["lift"]
    assert 0.5 < lift < 1.5  # across trials: chance
