"""vpush_lib.learning.presets: a preset is an object that code asks; no module outside the presets
compares a preset's name."""

import ast
from pathlib import Path

import pytest

from vpush_lib.errors import ParameterError
from vpush_lib.learning.presets import PRESETS, LabPreset, StudyPreset, get_preset

PKG = Path(__file__).resolve().parents[2] / "vpush_lib"
#: The module allowed to know the presets' names.
PRESETS_MODULE = PKG / "learning" / "presets.py"


def _name_comparisons(tree) -> list[int]:
    """Lines of comparisons (``==``, ``!=``, ``in``, ``not in``) of a preset's name as a string constant
    with something that names a preset (its text says ``preset`` or ``environment``; ``"study"`` names
    nothing else). Other uses of the word ``lab`` (``push_sampler == "lab"``) are not presets."""
    names = set(PRESETS)
    lines = []
    for node in ast.walk(tree):
        if not isinstance(node, ast.Compare):
            continue
        text = ast.unparse(node)
        for side in [node.left, *node.comparators]:
            consts = [side] if isinstance(side, ast.Constant) else list(getattr(side, "elts", []))
            hit = {c.value for c in consts if isinstance(c, ast.Constant) and c.value in names}
            if hit and ("study" in hit or "preset" in text or "environment" in text or "env ==" in text):
                lines.append(node.lineno)
                break
    return lines


def test_no_module_outside_the_presets_compares_a_presets_name():
    found = {}
    for f in sorted(PKG.rglob("*.py")):
        if f == PRESETS_MODULE:
            continue
        lines = _name_comparisons(ast.parse(f.read_text()))
        if lines:
            found[str(f.relative_to(PKG))] = lines
    assert not found, f"compare a preset's name (ask vpush_lib.learning.presets.get_preset instead): {found}"


def test_the_check_finds_a_name_comparison():
    assert _name_comparisons(ast.parse('if cfg.preset == "lab":\n    pass')) == [1]
    assert _name_comparisons(ast.parse('x = p.preset in ("study", "other")')) == [1]
    assert _name_comparisons(ast.parse('ok = env == "lab"')) == [1]
    assert _name_comparisons(ast.parse('if get_preset(p).curriculum:\n    pass')) == []
    assert _name_comparisons(ast.parse('ok = self.push_sampler in ("lab", "mixture")')) == []


def test_each_preset_is_found_by_its_name_and_an_unknown_one_is_named_with_the_known():
    assert isinstance(get_preset("study"), StudyPreset) and isinstance(get_preset("lab"), LabPreset)
    assert get_preset(None) is get_preset("study")  # runs before presets recorded none
    with pytest.raises(ParameterError, match="preset='bogus'.*lab.*study"):
        get_preset("bogus")


def test_the_presets_differ_where_the_lab_differs():
    study, lab = get_preset("study"), get_preset("lab")
    assert (study.normalise, study.curriculum, study.pd_spec) == (True, True, "pd")
    assert (lab.normalise, lab.curriculum, lab.pd_spec) == (False, False, "lab-pd")
    assert study.free_fields is None and "timesteps" in lab.free_fields and "gamma" not in lab.free_fields
    with pytest.raises(ParameterError, match="fixed by the lab preset"):
        lab.train_fields(gamma=0.99)
    assert lab.train_fields(timesteps=5)["gamma"] == 0.95 and study.train_fields(timesteps=5) == {"timesteps": 5}
    assert lab.sense_hz({}) != study.sense_hz({})  # the lab senses at its PD's rate
    assert set(lab.protocol_values()) >= {"physics rate", "PD rate", "KL limit"}
