"""Callables used as ``module:callable`` policies by the tests."""

import numpy as np


def hold(obs):
    """Hold the nominal pose (the PD baseline as a callable)."""
    return np.zeros(11)


def broken(obs):
    """A policy that fails: its trials must be recorded as failures."""
    raise RuntimeError("this policy always fails")
