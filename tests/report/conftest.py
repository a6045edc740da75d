"""Fixtures of the report tests."""

import pytest

from vpush_lib.report import inputs, results


@pytest.fixture
def fake_steps(monkeypatch, tmp_path) -> list[str]:
    """``results.STEPS`` replaced by two steps, ``first`` and ``second``, that each write one file and
    count their runs (the list returned); the stamps of ``build_all(reuse=True)`` go to ``tmp_path``."""
    calls = []

    def make(name):
        def run(s):
            calls.append(name)
            out = s.results / f"{name}.json"
            out.write_text("{}")
            return out
        return results.Step(name, run, (f"{name}.json",))

    monkeypatch.setattr(results, "STEPS", (make("first"), make("second")))
    monkeypatch.setattr(inputs, "CACHE", tmp_path / "cache")
    return calls
