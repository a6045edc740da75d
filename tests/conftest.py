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


#: Fixtures that build or load the simulated robot: a test that asks for one is not in the fast tier.
ROBOT_FIXTURES = frozenset({"valkyrie_dir", "env_factory"})
#: Tests (node-id prefixes: files, or a file's test) left out of the fast tier although they need no
#: robot: each takes longer than a few seconds (``make test``'s ``--durations``).
NOT_QUICK = ("tests/test_notebooks.py", "tests/test_decode_cli.py", "tests/decoding/test_decoder.py",
             "tests/decoding/test_sensitivity.py", "tests/decoding/test_reference_trials.py",
             "tests/decoding/test_a0_fitted.py",
             "tests/decoding/test_mjmpc.py::test_active_set_path_equals_cvxpy_on_random_bounded_cases",
             "tests/envs/test_lab.py::test_the_bounded_policy_keeps_its_std_within_the_bounds",
             "tests/learning/test_trpo.py::test_per_joint_log_std")


def _quick(item) -> bool:
    """Whether ``item`` is in the fast tier (``make test-quick``, marker ``quick``): marked so by
    hand, or asking for none of :data:`ROBOT_FIXTURES` outside :data:`NOT_QUICK`."""
    if item.get_closest_marker("quick") is not None:
        return True
    return not (ROBOT_FIXTURES & set(getattr(item, "fixturenames", ()))) and not item.nodeid.startswith(NOT_QUICK)


def pytest_collection_modifyitems(items):
    """Mark the fast tier (:func:`_quick`) and order the collected tests so that
    :data:`LONGEST_FIRST` come first (stable otherwise)."""
    for item in items:
        if _quick(item) and item.get_closest_marker("quick") is None:
            item.add_marker(pytest.mark.quick)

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
