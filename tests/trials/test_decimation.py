"""The decoder scores the CoM the trial table records: ground truth sampled every policy period
(25 Hz) without an anti-alias filter. Does that decimation alias?

One 500 Hz recording of the absolute CoM per push (the shipped policy acting at 25 Hz on its
100 Hz-filtered observation, as in ``tests/envs/test_sensing.py``; pelvis pushes of 40 and 80 N s,
force forward, backward, left, at 0.5 s) is compared at the 25 Hz instants with itself low-passed
below the 12.5 Hz Nyquist frequency by a zero-phase 8th-order Butterworth (scipy ``sosfiltfilt``,
no lag): the difference is what decimation folds in. Its energy over the variance of the low-passed
samples is what it costs an R^2 at most. Measured (pybullet 3.2.7, the policy shipped in session 10):
x along the push <= 4e-6 of the variance (max 0.14 mm), height z <= 3.2e-3 (max 1.0 mm); on the
stepping policy shipped in session 29 (lab_step_edge120_s0), whose steps carry the faster content
along the push, x up to 1.1e-4 and z up to 2e-5. Tolerance: 1e-3 in x and 1e-2 in z, i.e. decimation moves no R^2 of the decoder by more
than 0.001 / 0.01; so the decoder reads the recorded ground truth as it is.
"""

import numpy as np
import pytest
from scipy.signal import butter, sosfiltfilt

from tests.envs.test_sensing import PUSHES, ROOT, record_policy


def test_recorded_com_does_not_alias_at_the_policy_rate(valkyrie_dir):
    policy_dir = ROOT / "data" / "policy"
    if not (policy_dir / "model.zip").is_file():
        pytest.skip("no shipped policy in data/policy")
    sos = butter(8, 12.5, fs=500.0, output="sos")
    share = {"x": [], "z": []}
    for (_, d), com in zip(PUSHES, record_policy(policy_dir, com=True)):
        u = np.array([np.cos(np.radians(d)), np.sin(np.radians(d))])
        for axis, s in (("x", (com[:, :2] - com[0, :2]) @ u), ("z", com[:, 2])):
            low = sosfiltfilt(sos, s)
            idx = np.arange(20, len(s) - 40, 20)  # the policy instants, clear of the filter's edges
            folded = s[idx] - low[idx]
            share[axis].append(np.sum(folded ** 2) / np.sum((low[idx] - low[idx].mean()) ** 2))
    assert len(share["x"]) == len(PUSHES)
    assert max(share["x"]) <= 1e-3 and max(share["z"]) <= 1e-2, share
