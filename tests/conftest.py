"""Shared fixtures: the Valkyrie description must be available (CI sets VPUSH_VALKYRIE_DIR).

``make test`` runs the suite on two processes (pytest-xdist, ``--dist loadfile``: a file's tests and
its module and session fixtures stay on one worker); :data:`LONGEST_FIRST` files are collected first,
so that the longest file starts at once instead of last.
"""

import os
from pathlib import Path

import numpy as np
import pytest

SHARED = Path(__file__).resolve().parents[2] / "shared" / "robots" / "valkyrie"
if not os.environ.get("VPUSH_VALKYRIE_DIR") and (SHARED / "valkyrie_sim.urdf").is_file():
    os.environ["VPUSH_VALKYRIE_DIR"] = str(SHARED)


#: The files that take longest (``make test``'s ``--durations``), started first on the workers.
LONGEST_FIRST = ("test_notebooks.py", "decoding/test_decoder.py", "test_decode_cli.py")


def pytest_collection_modifyitems(items):
    """Order the collected tests so that :data:`LONGEST_FIRST` come first (stable otherwise)."""
    def rank(item) -> int:
        path = Path(str(item.fspath)).as_posix()
        return next((i for i, name in enumerate(LONGEST_FIRST) if path.endswith(f"tests/{name}")), len(LONGEST_FIRST))

    items.sort(key=rank)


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
