"""Shared fixtures: the Valkyrie description must be available (CI sets VPUSH_VALKYRIE_DIR)."""

import os
from pathlib import Path

import numpy as np
import pytest

SHARED = Path(__file__).resolve().parents[2] / "shared" / "robots" / "valkyrie"
if not os.environ.get("VPUSH_VALKYRIE_DIR") and (SHARED / "valkyrie_sim.urdf").is_file():
    os.environ["VPUSH_VALKYRIE_DIR"] = str(SHARED)


@pytest.fixture(scope="session")
def valkyrie_dir() -> Path:
    d = os.environ.get("VPUSH_VALKYRIE_DIR")
    if not d:
        pytest.fail("VPUSH_VALKYRIE_DIR is not set and ../shared/robots/valkyrie is missing")
    return Path(d)


@pytest.fixture(scope="session")
def env_factory(valkyrie_dir):
    from vpush_lib.envs.push_env import ValkyriePushEnv

    made = []

    def make(**kw):
        env = ValkyriePushEnv(**kw)
        made.append(env)
        return env

    yield make
    for env in made:
        env.close()


@pytest.fixture
def rng():
    return np.random.default_rng(0)
