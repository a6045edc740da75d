"""Chapter III-B's gait tables and sentences: why z fits worse than x (``z_gait.json``), the largest
height excursions, and the probe runs' gait summaries (``decode_400_gait.json``). Each ``*_section``
returns items as :mod:`.fit_tables`' do (a ``(DataFrame, caption)`` pair or a Markdown string); every
number in a sentence is read from the file named beside it.
"""

from __future__ import annotations

import pandas as pd

from ..paths import load_result

__all__ = ["gait_section", "height_lines", "RUN_GAIT", "runs_gait_section"]


def gait_section(zg: dict) -> list:
    """Why z fits worse than x (``z_gait.json``)."""
    gait = pd.DataFrame({tuple(key.rsplit("_", 1)): v for key, v in zg["summary"].items()}).T
    by_td = {name: pd.DataFrame(recs).set_index("touchdowns") for name, recs in zg["z_by_touchdowns"].items()}
    pz, px = gait.loc[("policy", "Z")], gait.loc[("policy", "X")]
    text = (f"Policy, z: cross-validated R^2 against touchdowns r = {pz['corr(touchdowns, R^2)']:+.2f}, against the share "
            f"above 2 Hz r = {pz['corr(share, R^2)']:+.2f}; median share above 2 Hz {pz['median share > 2 Hz']:.2f} (x: "
            f"{px['median share > 2 Hz']:.2f}); its actions' {pz['actions: median share > 2 Hz']:.2f}."
            + (f" The trials with a hop score {pz['CV R^2, trials with a hop']:.2f} in z, those without "
               f"{pz['CV R^2, trials without']:.2f}." if pz.get("trials with a hop") else " No trial hops."))
    return [(gait, "What the CoM signal holds besides one plan (the decoder's cross-validated R^2)"),
            (pd.concat(by_td, axis=1), "z: the decoder's cross-validated R^2 by the touchdowns after the push"), text]


def height_lines(panels: list[dict]) -> list:
    """One sentence per trial of :func:`vpush_lib.report.results.largest_height_excursions`."""
    import numpy as np

    out = []
    for p in panels:
        off = (p["force_left"] < 1.0) & (p["force_right"] < 1.0)
        out.append(f"Trial {p['trial_id']}: {p['impulse_ns']:.0f} N s towards {p['direction_deg']:.0f} deg, height range "
                   f"{100 * np.ptp(p['z']):.1f} cm, both feet off in {off.mean():.0%} of the 2 s, cross-validated R^2 "
                   f"{p['cv_r2']:.2f}.")
    return out


#: The runs of the smoothness / hop / rise probes and the decodings of 400 pushes each (``vpush decode``,
#: the old fit's gait summary: these files predate the one decoder and say so in their name).
RUN_GAIT = {"j_shipped": "data/runs/shipped_j_decode_400/decode_400_gait.json", "m": "data/runs/m/decode_400_gait.json",
            "p": "data/runs/p/decode_400_gait.json", "q": "data/runs/q/decode_400_gait.json",
            "r": "data/runs/r/decode_400_gait.json", "s": "data/runs/s/decode_400_gait.json",
            "t": "data/runs/t/decode_400_gait.json", "u": "data/runs/u/decode_400_gait.json",
            "v": "data/runs/v/decode_400_gait.json", "w": "data/runs/w/decode_400_gait.json",
            "x": "data/runs/x/decode_400_gait.json"}


def runs_gait_section(files: dict[str, str] = RUN_GAIT) -> list:
    """The probe runs' gait summaries (``files``: run -> its ``decode_400_gait.json``), with the
    comparisons the chapter draws, each read from those files."""
    rows = {}
    for name, f in files.items():
        g = load_result(f)
        zs, xs = g["summary"]["Z"], g["summary"]["X"]
        rows[name] = {"survived": g["survived"], "X": xs["CV R^2"], "Z": zs["CV R^2"],
                      "z: share > 2 Hz": zs["median share > 2 Hz"],
                      "actions: squared change per step": zs["actions: median squared change per step"],
                      "trials with a hop": zs["trials with a hop"], "hop of 2+ samples": zs["trials with a hop of 2+ samples"],
                      "Z, trials with a hop": zs["CV R^2, trials with a hop"], "Z, without": zs["CV R^2, trials without"]}
    items = [(pd.DataFrame(rows).T.round(3), "Runs asked for smoother targets, no hops or no rise: 400 pushes each "
                                             "(the old fit's CV R^2, decode_400_gait.json)")]
    lines = []
    if {"j_shipped", "q"} <= set(rows):
        s, q = rows["j_shipped"], rows["q"]
        lines.append(f"q cut the squared change of the targets to "
                     f"{q['actions: squared change per step'] / s['actions: squared change per step']:.0%} of j_shipped's "
                     f"and long hops from {s['hop of 2+ samples']:.0%} to {q['hop of 2+ samples']:.0%} of the trials; Z went "
                     f"from {s['Z']:.2f} to {q['Z']:.2f}, and the survived share from {s['survived']:.0%} to {q['survived']:.0%}.")
    if {"j_shipped", "r"} <= set(rows):
        s, r = rows["j_shipped"], rows["r"]
        lines.append(f"r (k_rise 3): Z {s['Z']:.2f} -> {r['Z']:.2f}, X {s['X']:.2f} -> {r['X']:.2f}, survived "
                     f"{s['survived']:.0%} -> {r['survived']:.0%}; Z of the trials without a hop {s['Z, without']:.2f} -> "
                     f"{r['Z, without']:.2f}.")
    if {"j_shipped", "t", "u", "v"} <= set(rows):
        s, t, u, v = (rows[k] for k in ("j_shipped", "t", "u", "v"))
        lines.append(f"u (k_rise 2, another seed): Z {s['Z']:.2f} -> {u['Z']:.2f}, hops in {u['trials with a hop']:.0%} of "
                     f"the trials (j_shipped {s['trials with a hop']:.0%}); v (t trained longer): Z {t['Z']:.2f} -> {v['Z']:.2f}.")
    if {"r", "w", "x"} <= set(rows):
        r, w, x = (rows[k] for k in ("r", "w", "x"))
        lines.append(f"w (r with drop starts): Z {r['Z']:.2f} -> {w['Z']:.2f}; x (r's charge, drop starts, another seed): "
                     f"Z {x['Z']:.2f}.")
    if "j_shipped" in rows:
        s = rows["j_shipped"]
        lines.append(f"In j_shipped's 400 pushes the trials without a hop score Z {s['Z, without']:.2f} and those with one "
                     f"{s['Z, trials with a hop']:.2f}.")
    return items + [" ".join(lines)] if lines else items
