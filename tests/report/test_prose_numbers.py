"""Every number in the book's hand-written prose is a setting or a constant with a source, never a
result typed by hand: results enter the prose through the chapters' generated sentences, read from
their files (``vpush_lib.report.fit_tables``, ``discussion``, ``result_lines.result_line``). The README's
numbers are its generated block (``tests/report/test_report.py``).

A new number in the prose of the intro or chapters II, III-B, IV and V fails here until it is either
generated from its file or listed below with where it comes from."""

import json
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

#: The numbers each document may type, by where they come from (settings, the paper, citations).
ALLOWED: dict[str, dict[str, tuple[str, ...]]] = {
    "book/intro.md": {
        "the paper: year, state size, neurons, chapters, sections, figures and tables": (
            "0", "1", "5", "6", "7", "8", "9", "10", "11", "13", "175", "2020"),
        "the paper's settings: 2000 trials, 60 human trials, the ranges of chapter III-A": ("60", "2000"),
        "NASA Open Source Agreement 1.3; Python 3.11": ("1.3", "3.11"),
    },
    "notebooks/01_train.ipynb": {
        "the paper: 47 channels, 11 joints, 25 Hz policy, 500 Hz PD, 10 Hz filter, 100-50-25 networks, "
        "Fig. 5's 108 N s shin push and 0.55 m drop, 2000 trials, Koolen et al. 2012": (
            "10", "11", "25", "47", "50", "100", "108", "500", "0.55", "2000", "2012"),
        "the quality block's settings (learning/quality.py): 10 s, pushes of 30 / 60 / 90 N s, flights of "
        "2 samples (80 ms), at rest 3 s after": ("1", "2", "3", "4", "5", "30", "60", "80", "90"),
        "capturability's settings: 0.25 s steps, the step optimiser's 0.6 / 0.45 m limits, the 0.1 s push": (
            "0.1", "0.25", "0.45", "0.6"),
        "registered runs' commands (data/runs/*/run.json): exploration std, gamma = lambda, the batch change at "
        "350 k steps, the feet gate 0.3 m/s, the 60 % promotion, j's start at 0.45 M steps and 30 % reference starts": (
            "0.01", "0.025", "0.04", "0.07", "0.3", "0.95", "350"),
    },
    "notebooks/05_fit_tables.ipynb": {
        "the decoder's settings: 25 Hz rows, 50 Hz control, 12.5 Hz Nyquist, 10 Hz filter, 500 Hz recording, "
        "the 0.99 rung (a) mark, the 0.1 s push": ("0.1", "0.99", "10", "12.5", "25", "50", "100", "500"),
        "the probe runs' settings (data/runs/*/run.json): k_rise, k_rate, flight limit, drop starts, 400 pushes": (
            "0.1", "0.55", "1", "2", "3", "5", "6", "9", "10", "11", "30", "80", "400"),
    },
    "notebooks/08_human.ipynb": {
        "the paper: its 60 human trials and Fig. 13": ("13", "60"),
        "the low-pass's citation, Winter (2009) (vpush_lib.human.filtering.DEFAULT_CUTOFF_HZ)": ("2009",),
    },
    "notebooks/09_discussion.ipynb": {
        "the paper's 129 kg and 60 recordings; the model's mass (VALKYRIE_MASS, tests/sim/test_robot.py)": (
            "60", "129", "135.9"),
        "settings: 5 N s quiet pushes, 8 cm step displacement floor, Fig. 7, 400 / 2000 trials, 320 / 1600 per fold": (
            "5", "7", "8", "320", "400", "1600", "2000"),
    },
}


def _numbers(text: str) -> list[str]:
    """The numbers of a Markdown text outside code blocks, inline code and math."""
    text = re.sub(r"```.*?```", "", text, flags=re.S)
    text = re.sub(r"\$[^$]*\$", "", text)
    text = re.sub(r"`[^`]*`", "", text)
    return re.findall(r"(?<![\w.\-])\d+(?:\.\d+)?(?!\w|\.\d)", text)


def _prose(doc: str) -> str:
    path = ROOT / doc
    if path.suffix == ".md":
        return path.read_text()
    cells = json.loads(path.read_text())["cells"]
    return "\n".join("".join(c["source"]) for c in cells if c["cell_type"] == "markdown")


@pytest.mark.parametrize("doc", sorted(ALLOWED))
def test_prose_types_no_result(doc):
    allowed = {n for group in ALLOWED[doc].values() for n in group}
    typed = sorted(set(_numbers(_prose(doc))) - allowed, key=float)
    assert not typed, f"{doc}: numbers typed in the prose that no listed setting explains: {typed}"


def test_the_check_sees_a_typed_result():
    assert _numbers("Table II reads X 0.94 / Z 0.18 (`table_ii.json`), $R^2 = 0.5$, 210 N s. Or 0.9.") == ["0.94", "0.18", "210", "0.9"]
