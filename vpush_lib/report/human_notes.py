"""Chapter IV's section on marker noise and the low-pass: its tables and sentences, every number read
from a result file (``noise_robustness.json``, ``table_iii.json``) or computed from the filter's
own definition (:mod:`vpush_lib.human.filtering`), none typed.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

__all__ = ["noise_amplification", "amplification_note", "filter_note", "sweep_frame", "sweep_findings",
           "table_iii_comparison"]


def _mm(noise_m: float) -> str:
    return f"{noise_m * 1e3:g} mm"


def noise_amplification(rates_hz, noise_m: float, cutoff_hz: float, seconds: float = 60.0, seed: int = 0) -> pd.DataFrame:
    """Per sample rate, the standard deviation of the velocity and acceleration that white position
    noise of ``noise_m`` (m) becomes through :func:`vpush_lib.human.filtering.derivatives`: raw
    (cut-off 0; beside it the closed forms of ``np.gradient`` once, ``sigma / (sqrt(2) h)``, and twice,
    ``sqrt(6) sigma / (4 h^2)``) and low-passed at ``cutoff_hz``, measured on ``seconds`` of noise."""
    from ..human.filtering import derivatives

    rows = {}
    for rate in rates_hz:
        h = 1.0 / rate
        t = np.arange(int(seconds * rate)) * h
        x = noise_m * np.random.default_rng([seed, int(rate)]).standard_normal(len(t))
        v, a = derivatives(t, x, 0.0)
        vf, af = derivatives(t, x, cutoff_hz) if cutoff_hz < rate / 2 else (v, a)
        rows[f"{rate:g} Hz"] = {"velocity, raw (m/s)": float(np.std(v)),
                                "closed form (m/s)": noise_m / (math.sqrt(2) * h),
                                f"velocity, {cutoff_hz:g} Hz (m/s)": float(np.std(vf)),
                                "acceleration, raw (m/s^2)": float(np.std(a)),
                                "closed form (m/s^2)": math.sqrt(6) * noise_m / (4 * h ** 2),
                                f"acceleration, {cutoff_hz:g} Hz (m/s^2)": float(np.std(af))}
    return pd.DataFrame(rows).T


def amplification_note(table: pd.DataFrame, noise_m: float, rate_hz: float) -> str:
    """One sentence from :func:`noise_amplification`'s row of ``rate_hz``."""
    r = table.loc[f"{rate_hz:g} Hz"]
    h = 1.0 / rate_hz
    cut = [c for c in table.columns if c.startswith("velocity, ") and "raw" not in c][0].split(", ")[1].split(" (")[0]
    return (f"At {rate_hz:g} Hz, {_mm(noise_m)} of white marker noise becomes {r['velocity, raw (m/s)']:.2f} m/s of "
            f"velocity noise and {r['acceleration, raw (m/s^2)']:.1f} m/s² of acceleration noise after two central "
            f"differences (`np.gradient` twice; a plain second difference, $(x_{{k+1}} - 2x_k + x_{{k-1}})/h^2$, "
            f"gives {math.sqrt(6) * noise_m / h ** 2:.0f} m/s²). Low-passed at {cut} first, "
            f"{r[f'velocity, {cut} (m/s)']:.3f} m/s and {r[f'acceleration, {cut} (m/s^2)']:.2f} m/s².")


def filter_note(cutoff_hz: float, order: int, fs: float, probe_hz=(1.0, 16.0)) -> str:
    """The filter in one sentence: its order, cut-off and gains (``scipy.signal.sosfreqz``) at ``probe_hz``."""
    from ..human.filtering import gain

    g = gain(list(probe_hz) + [cutoff_hz], fs, cutoff_hz)
    probes = ", ".join(f"{v:.3f} at {f:g} Hz" for f, v in zip(probe_hz, g[:-1]))
    return (f"Order {order} each way (so {2 * order} in all), cut-off {cutoff_hz:g} Hz, where the gain is "
            f"{g[-1]:.2f}; at a sample rate of {fs:g} Hz its gains are {probes}.")


def _cells(sweep: dict, source: str) -> list[dict]:
    if source == "policy":
        pol = sweep.get("policy")
        return pol["cells"] if isinstance(pol, dict) else []
    return sweep.get(source, [])


def _cell(cells: list[dict], **key) -> dict | None:
    return next((c for c in cells if all(math.isclose(c[k], v) for k, v in key.items())), None)


def sweep_frame(sweep: dict) -> pd.DataFrame:
    """The sweep as one table: a row per source, sample rate and noise level; per axis the
    cross-validated mean and median R^2, low-passed and raw (``noise_robustness.json``)."""
    rows = {}
    for source in ("synthetic", "surrogate", "policy"):
        cells = _cells(sweep, source)
        for rate, noise in sorted({(c["rate_hz"], c["noise_m"]) for c in cells}):
            row = {}
            for c in sorted((c for c in cells if c["rate_hz"] == rate and c["noise_m"] == noise),
                            key=lambda c: -c["cutoff_hz"]):
                label = f"{c['cutoff_hz']:g} Hz" if c["cutoff_hz"] else "raw"
                for ax in ("x", "z"):
                    for stat in ("median", "mean"):
                        row[(f"{ax.upper()} {stat}", label)] = c[ax][stat]
            rows[(source, f"{rate:g} Hz", _mm(noise))] = row
    df = pd.DataFrame(rows).T
    df.index.names = ["source", "sample rate", "noise"]
    return df[sorted(df.columns, key=lambda c: (c[0][0], c[0][2:] != "median", c[1] == "raw"))]


def _reference_noise(levels) -> float:
    return 0.001 if any(math.isclose(n, 0.001) for n in levels) else max(levels)


def sweep_findings(sweep: dict) -> str:
    """What the sweep finds, in sentences read from ``noise_robustness.json``: at the higher rates,
    what the reference noise (1 mm where swept) does to the raw and the filtered reading; at the
    lowest rate, where the filter lowers X's median (stated plainly, a negative result); the
    surrogate; the policy's trials against their decoding from the simulator's own derivatives."""
    cutoffs = [c for c in sweep["params"]["cutoffs_hz"] if c > 0]
    cut = cutoffs[0]
    levels = sorted(sweep["params"]["noise_levels_m"])
    ref = _reference_noise(levels)
    syn = _cells(sweep, "synthetic")
    rates = sorted({c["rate_hz"] for c in syn})
    out = []

    def get(cells, rate, noise, cutoff, ax="x", stat="median"):
        c = _cell(cells, rate_hz=rate, noise_m=noise, cutoff_hz=cutoff)
        return c[ax][stat] if c else float("nan")

    for rate in rates[1:]:
        f0, r0 = get(syn, rate, 0.0, cut), get(syn, rate, 0.0, 0.0)
        f1, r1 = get(syn, rate, ref, cut), get(syn, rate, ref, 0.0)
        kept = f", {f1 / f0:.0%} of its noise-free value," if f0 > 0 else ""
        out.append(f"At {rate:g} Hz, {_mm(ref)} of noise takes the raw reading's X median from {r0:.2f} (noise-free) "
                   f"to {r1:.2f}, its mean to {get(syn, rate, ref, 0.0, stat='mean'):.2f}; low-passed at {cut:g} Hz the "
                   f"median is {f1:.2f} (noise-free {f0:.2f}){kept} and the mean "
                   f"{get(syn, rate, ref, cut, stat='mean'):.2f}.")
    if rates:
        low, high = rates[0], rates[1] if len(rates) > 1 else rates[0]
        noisy = [n for n in levels if n > 0]
        lowered = [n for n in noisy if get(syn, low, n, cut) < get(syn, low, n, 0.0)]
        z_up = [n for n in levels if get(syn, low, n, cut, "z") > get(syn, low, n, 0.0, "z")]
        if lowered:
            which = "; ".join(f"{_mm(n)}: {get(syn, low, n, cut):.2f} against {get(syn, low, n, 0.0):.2f}" for n in lowered)
            ratio = high / low
            out.append(f"**At {low:g} Hz the filter lowers X.** Its median falls below the raw reading's at "
                       f"{len(lowered)} of the {len(noisy)} noisy levels ({which}): a negative result. At {low:g} Hz a "
                       f"central difference spans {2000 / low:g} ms, {ratio:g} times longer than at {high:g} Hz, so raw "
                       f"differences amplify the noise {ratio:g} times less in velocity and {ratio ** 2:g} times less "
                       "in acceleration and leave the low-pass less to take out, while the low-pass also smooths the "
                       "velocity's rise over the push, just before the sample the plan starts from; the sweep does not "
                       f"tell these apart. Z's median it raises at {len(z_up)} of the {len(levels)} levels there.")
        else:
            out.append(f"At {low:g} Hz the filter lowers X's median at none of the noisy levels.")
    sur = _cells(sweep, "surrogate")
    if sur:
        rate = sur[0]["rate_hz"]
        out.append(f"The surrogate humans ({rate:g} Hz): with their own {_mm(ref)} of marker noise, X mean "
                   f"{get(sur, rate, ref, cut, stat='mean'):.2f} low-passed against {get(sur, rate, ref, 0.0, stat='mean'):.2f} "
                   f"raw (median {get(sur, rate, ref, cut):.2f} against {get(sur, rate, ref, 0.0):.2f}), Z mean "
                   f"{get(sur, rate, ref, cut, 'z', 'mean'):.2f} against {get(sur, rate, ref, 0.0, 'z', 'mean'):.2f}; "
                   f"without any marker noise X mean {get(sur, rate, 0.0, cut, stat='mean'):.2f} against "
                   f"{get(sur, rate, 0.0, 0.0, stat='mean'):.2f}, Z mean {get(sur, rate, 0.0, cut, 'z', 'mean'):.2f} "
                   f"against {get(sur, rate, 0.0, 0.0, 'z', 'mean'):.2f}.")
    pol = sweep.get("policy")
    if isinstance(pol, dict) and pol.get("cells"):
        cells, gt = pol["cells"], pol["recorded_derivatives"]
        rate = cells[0]["rate_hz"]
        out.append(f"The shipped policy's {pol['n_trials']} trials ({rate:g} Hz, of `{pol['source']}`): decoded from "
                   f"the simulator's own velocity and acceleration, as Table II reads them, X median "
                   f"{gt['x']['median']:.2f}, Z {gt['z']['median']:.2f}; through the loaders from positions alone, "
                   f"without noise X {get(cells, rate, 0.0, 0.0):.2f} raw and {get(cells, rate, 0.0, cut):.2f} "
                   f"low-passed, with {_mm(ref)} X {get(cells, rate, ref, 0.0):.2f} raw and "
                   f"{get(cells, rate, ref, cut):.2f} low-passed (Z {get(cells, rate, ref, 0.0, 'z'):.2f} and "
                   f"{get(cells, rate, ref, cut, 'z'):.2f}).")
        lost = gt["x"]["median"] - max(get(cells, rate, 0.0, 0.0), get(cells, rate, 0.0, cut))
        if lost > 0.1:
            out.append(f"Without any noise, positions alone lose {lost:.2f} of X's median against the simulator's own "
                       f"derivatives: at {rate:g} Hz the cost is the sample rate's, not the noise's. The central "
                       f"differences that give the start sample its acceleration reach {2000 / rate:g} ms back, into "
                       "the push, and the low-pass does not undo that.")
    else:
        out.append(f"The shipped policy's cells are not in this file (`policy`: {pol}).")
    return "\n\n".join(out)


def table_iii_comparison(filtered: dict, raw: dict, cutoff_hz: float, sweep: dict | None = None):
    """``(frame, sentences)``: Table III's totals low-passed at ``cutoff_hz`` and from raw differences
    (``filtered``, ``raw``: the decoder's Table II dicts) beside the paper's, and how much of the
    shortfall against the paper the filter closes and what is left; with ``sweep`` (the surrogate's
    ``noise_robustness.json``) also how much removing the noise altogether would close."""
    from .human_steps import PAPER_TABLE_III, shortfall, table_iii_frame

    f, r = table_iii_frame(filtered).to_dict(), table_iii_frame(raw).to_dict()
    sf = shortfall(f, r)
    frame = pd.DataFrame({f"low-passed at {cutoff_hz:g} Hz": {a: sf[a]["filtered"] for a in sf},
                          "raw differences": {a: sf[a]["unfiltered"] for a in sf},
                          "paper": {a: PAPER_TABLE_III[a]["total"] for a in sf}})

    def share(v):
        return "none" if v is None else f"{v:.0%}" if v >= 0 else f"none (it widens it by {-v:.0%})"

    text = (f"Low-passed at {cutoff_hz:g} Hz, Table III's total reads X {sf['X']['filtered']:.2f} / Z "
            f"{sf['Z']['filtered']:.2f}; from raw differences X {sf['X']['unfiltered']:.2f} / Z {sf['Z']['unfiltered']:.2f}; "
            f"the paper's {sf['X']['paper']:.2f} / {sf['Z']['paper']:.2f}. The filter closes {share(sf['X']['closed'])} "
            f"of X's shortfall against the paper and {share(sf['Z']['closed'])} of Z's; left: "
            f"{sf['X']['shortfall_filtered']:.2f} in X and {sf['Z']['shortfall_filtered']:.2f} in Z.")
    sur = (sweep or {}).get("surrogate") or []
    ref = _reference_noise([c["noise_m"] for c in sur]) if sur else None
    clean = {c: _cell(sur, noise_m=0.0, cutoff_hz=c) for c in (cutoff_hz, 0.0)}
    noisy_raw = _cell(sur, noise_m=ref, cutoff_hz=0.0) if sur else None
    if noisy_raw and all(clean.values()):
        parts, left = [], []
        for ax in ("X", "Z"):
            a = ax.lower()
            p, u = PAPER_TABLE_III[ax]["total"], noisy_raw[a]["mean"]
            best = max(c[a]["mean"] for c in clean.values())
            parts.append(f"{ax} {clean[cutoff_hz][a]['mean']:.2f} low-passed and {clean[0.0][a]['mean']:.2f} raw, the "
                         f"better of which closes {share((best - u) / (p - u) if p > u else None)} of the shortfall of "
                         f"the raw {_mm(ref)} reading ({u:.2f})")
            left.append(f"{p - best:.2f} in {ax}")
        text += ("\n\nHow much of the shortfall is marker noise at all: the sweep's surrogate without any marker noise "
                 f"scores {'; '.join(parts)}. What noise-free recordings leave, {' and '.join(left)}, is not marker "
                 "noise: it is what differencing positions at the surrogate's rate costs without noise, and the distance "
                 "between the surrogate's recoveries (Peterka's delayed ankle feedback and Hof's stepping rule, published "
                 "models rather than minimum-jerk plans) and the decoder's plan.")
    return frame, text
