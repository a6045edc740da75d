"""Chapter III-B's tables and sentences, from its result files: the chapter narrates, this computes.

Each ``*_section`` function takes the loaded result files and returns a list of items: a
``(DataFrame, caption)`` pair is a table, a string a Markdown paragraph (:func:`show` displays them).
Every number in a sentence is read from the file named beside it.
"""

from __future__ import annotations

import pandas as pd

from ..paths import PREVIOUS_DIR, SECOND_DIR

__all__ = ["STRATS", "cell", "totals", "medians", "show", "table_ii_section", "off_com_section", "BESIDE", "beside_section", "push_span", "policy_name", "laws_section",
           "ladder_section", "loss_sources_section", "readings_section", "reference_rung_section",
           "rung_c_section", "sensitivity_section", "where_lost_section", "old_fit_section"]

STRATS = ("ankle", "hip", "toe", "step", "total")
_R2 = ("in_sample", "cross_validated", "null_constant_t_f")


def cell(entry) -> str:
    """``mean ± std`` of a Table II entry, ``-`` where it is empty."""
    return "-" if entry is None or entry["mean"] is None else f"{entry['mean']:.2f} ± {entry['std']:.2f}"


def totals(table: dict, col: str, stat: str = "mean") -> str:
    """``X / Z``: the totals' ``stat`` of column ``col`` (``-`` where no trial is above the noise floor)."""
    vals = [table[a]["total"][col].get(stat) for a in ("x", "z")]
    return " / ".join("-" if m is None else f"{m:.2f}" for m in vals)


def medians(table: dict, col: str) -> str:
    return totals(table, col, "median")


def show(items) -> None:
    """Display a section's items in a notebook: tables as HTML, strings as Markdown."""
    from IPython.display import HTML, Markdown, display

    from .plots import table_html

    for item in items:
        display(Markdown(item) if isinstance(item, str) else HTML(table_html(*item)))


def _count(v) -> str:
    return "-" if v is None or pd.isna(v) else str(int(v))


def table_ii_section(t2: dict, k: int) -> list:
    """Table II (``table_ii.json``): per strategy in-sample, cross-validated, null and the paper's."""
    pm, orc = t2["paper_model"], t2["oracle_x_f"]
    rows = []
    for axis in ("x", "z"):
        for s in STRATS:
            rows.append({"axis": axis.upper(), "strategy": s, "n": pm[axis][s]["n"],
                         "in-sample": cell(pm[axis][s]["in_sample"]),
                         "cross-validated": cell(pm[axis][s]["cross_validated"]),
                         "CV median": _stat(pm[axis][s]["cross_validated"], "median"),
                         "CV pooled": _stat(pm[axis][s]["cross_validated"], "pooled"),
                         "null (one t_f)": cell(pm[axis][s]["null_constant_t_f"]), "paper": f"{t2['paper'][axis][s]:.2f}",
                         "oracle x_f, held-out t_f": cell(orc[axis][s]["held_out_t_f_oracle_x_f"]) if orc else "-"})
    floor = ", ".join(f"{a} {100 * v:.1f} cm" for a, v in t2["noise_floor_m"].items())
    caption = (f"Table II, decoded ({k}-fold CV): mean ± std of R^2 over {t2['n_survived_decoded']} surviving trials of "
               f"{t2['n_trials']}; below the noise floor ({floor}), left out: x {pm['x']['below_noise_floor']}, z "
               f"{pm['z']['below_noise_floor']}; undecidable (step threshold), left out: x "
               f"{pm['x'].get('below_decision_resolution', 0)}")
    text = (f"Over {t2['n_survived_decoded']} surviving pushes the paper's model reaches cross-validated R^2 "
            f"{totals(pm, 'cross_validated')} (X / Z), in-sample {totals(pm, 'in_sample')}, and one constant t_f "
            f"{totals(pm, 'null_constant_t_f')}; the paper reports {t2['paper']['x']['total']:.2f} / "
            f"{t2['paper']['z']['total']:.2f}. The noise floor left out {pm['x']['below_noise_floor']} trials in x and "
            f"{pm['z']['below_noise_floor']} in z, and {pm['x'].get('below_decision_resolution', 0)} more in x were "
            f"undecidable: their DCM passed within the decision resolution of the step threshold; scored with them, "
            f"X is {cell(pm['x'].get('total_with_undecidable', pm['x']['total'])['cross_validated'])}. R^2 has no floor, "
            f"and a few trials far below zero move a mean: the medians are {medians(pm, 'cross_validated')} "
            f"cross-validated, {medians(pm, 'in_sample')} in-sample and {medians(pm, 'null_constant_t_f')} with one "
            f"constant t_f. The least squares of {pm['x'].get('in_sample_at_t_f_max', 0)} kept fits in x and "
            f"{pm['z'].get('in_sample_at_t_f_max', 0)} in z lie at the end of the search, t_f = "
            f"{t2['params']['decoders']['paper_model']['t_f_grid'][1]:g} s (`DecoderParams.t_f_grid`), or beyond: "
            f"those recoveries are slower than the slowest plan searched, and their in-sample t_f is censored there.")
    return [(pd.DataFrame(rows).set_index(["axis", "strategy"]), caption), text, readings_text(t2), basis_text(t2)]


def _stat(entry, stat: str) -> str:
    v = None if entry is None else entry.get(stat)
    return "-" if v is None else f"{v:.2f}"


def readings_text(t2: dict) -> str:
    """Which of the three readings of R^2 (mean of per-trial R^2, median, pooled) the paper's Table II
    likely is, and the three of ours side by side (``table_ii.json``'s cross-validated totals)."""
    tot = {a: t2["paper_model"][a]["total"]["cross_validated"] for a in ("x", "z")}

    def both(stat: str) -> str:
        return " / ".join(_stat(tot[a], stat) for a in ("x", "z"))

    return (f"**Three readings of R^2.** The paper's Table II is headed \"Mean R^2\" and its text shows \"the mean "
            "and standard deviation\" over the cross-validated trials: its "
            f"{t2['paper']['x']['total']:.2f} / {t2['paper']['z']['total']:.2f} is most likely the mean of per-trial "
            "R^2, the first reading, in which every trial weighs the same, so that a small push whose CoM barely "
            "moves counts as much as a step. The median is that reading without its tail (R^2 has no floor: one "
            "trial at -40 outweighs twenty at 0.9), and the pooled R^2, 1 - sum SSE / sum SST over the cell's "
            "trials, weighs each trial by how far its CoM moved, so that the large pushes rule it. Ours, "
            f"cross-validated X / Z: mean {both('mean')}, median {both('median')}, pooled {both('pooled')}"
            + (" (the pooled reading needs the recordings: this file was decoded before it was recorded)."
               if tot["x"].get("pooled") is None else "."))


def basis_text(t2: dict) -> str:
    """Which trials Table II decodes and what it takes from the policy (``table_ii.json``'s
    ``trial_range``, ``survived_share`` and ``basis``, :mod:`vpush_lib.report.policy_basis`); a file
    written before they were recorded says so."""
    if "basis" not in t2:
        return ("*This Table II was decoded before the trials were matched to the policy: pushes over "
                f"{push_span(t2)}, z_f Valkyrie's nominal pose's CoM height, the noise floor from the pushes of at most "
                "5 N s (`table_ii.json` has no `basis`).*")
    rng, b = t2.get("trial_range") or {}, t2["basis"]
    by_dir = rng.get("impulse_max_by_direction_ns")
    trials = f"pushes from {push_span(t2)}" + (f" ({rng['rule']})" if by_dir else "")
    return (f"**The trials and what is taken from the policy.** {t2['n_trials']} {trials}; "
            f"{100 * t2['survived_share']:.0f} % survived. z_f = {b['z_f_m']:.3f} m, {b['z_f_source']}. "
            f"The noise floor ({', '.join(f'{a} {100 * v:.1f} cm' for a, v in t2['noise_floor_m'].items())}) is "
            f"{b['noise_floor_source']}.")


def off_com_section(t2: dict) -> list:
    """The policy pushed off the CoM, decoded with Table II's law (``table_ii.json``, ``paper_model_off_com``)."""
    off, pm = t2.get("paper_model_off_com"), t2["paper_model"]
    if not off:
        return []
    law = "other_set_law"
    orows = {(axis.upper(), s): {"n": off["table"][axis][s]["n"], "in-sample": cell(off["table"][axis][s]["in_sample"]),
                                 "Table II's law": cell(off["table"][axis][s][law]),
                                 "null (Table II's t_f)": cell(off["table"][axis][s]["null_constant_t_f"])}
             for axis in ("x", "z") for s in STRATS}
    lk = off["link_split"]
    lrows = {name: {(a.upper(), col): lk[a].get(name, {}).get(key) for a in ("x", "z")
                    for col, key in (("n", "n"), ("Table II's law", f"{law}_mean"), ("null", "null_constant_t_f_mean"))}
             for name in sorted(set(lk["x"]) | set(lk["z"]))}
    links = pd.DataFrame(lrows).T
    for a in ("X", "Z"):
        links[(a, "n")] = [_count(v) for v in links[(a, "n")]]
    return [(pd.DataFrame(orows).T, f"The policy pushed off the CoM ({off['n_survived_decoded']} surviving of "
                                    f"{off['n_trials']} pushes on the torso, thighs and shins), decoded with Table II's t_f "
                                    f"law: mean ± std of R^2 (table_ii.json, paper_model_off_com)"),
            (links, "The same by the pushed link: mean R^2"),
            f"Pushed off the CoM, the policy's recoveries score {totals(off['table'], law)} (X / Z) with the law fitted "
            f"on the pelvis pushes of Table II, and {totals(off['table'], 'null_constant_t_f')} with its one constant "
            f"t_f, against {totals(pm, 'cross_validated')} cross-validated on the pelvis pushes."]


def push_span(t2: dict) -> str:
    """The impulses a ``table_ii.json`` pushed, N s: from its lowest to each direction's own top (force
    forward / left / backward / right) where they were matched to the policy, else its fixed range."""
    by_dir = (t2.get("trial_range") or {}).get("impulse_max_by_direction_ns")
    lo, hi = t2.get("impulse_range_ns") or (0.0, 210.0)  # files written before the range was recorded: the study's
    if by_dir:  # matched to the policy: each direction's own top
        return f"{lo:g} N s up to {' / '.join(f'{v:.0f}' for v in by_dir.values())} N s (force {' / '.join(by_dir)})"
    return f"{lo:g} to {hi:g} N s"


def policy_name(t2: dict) -> str:
    """A decoded policy as a table names it: its folder and the environment it was trained and
    pushed in (``table_ii.json``'s ``policy`` and ``environment``: ``lab`` preset or the ``study``'s)."""
    from ..learning.presets import get_preset

    return f"{t2.get('policy', 'data/policy')} ({get_preset(t2.get('environment')).label})"


#: What each policy decoded beside Table II is (``beside_section``'s names): its folder under the results.
BESIDE = {"second": SECOND_DIR, "previous": PREVIOUS_DIR}


def beside_section(t2: dict, beside: dict[str, dict | None], k: int) -> list:
    """The policies decoded beside the shipped one (``table_ii.json``), alike on pushes drawn alike:
    ``beside`` maps a name of :data:`BESIDE` (``"second"``: the study environment's policy,
    ``second_policy/table_ii.json``; ``"previous"``: the policy shipped before, ``previous_policy/``) to
    its table (``None``: not built, left out). Per policy and axis: the surviving trials, their strategy
    labels, and the totals in-sample, cross-validated, with one constant t_f and with the recorded rest
    as x_f; a sentence per policy; then each one's own Table II."""
    beside = {name: tb for name, tb in beside.items() if tb}
    if not beside:
        return []
    rows = {}
    for name, t in (("shipped", t2), *beside.items()):
        labels = t["strategy_labels"]["trials"]
        for axis in ("x", "z"):
            tot, orc = t["paper_model"][axis]["total"], (t.get("oracle_x_f") or {}).get(axis, {}).get("total")
            rows[(f"{name}: {policy_name(t)}", axis.upper())] = {
                "survived of pushed": f"{t['n_survived_decoded']} of {t['n_trials']}",
                "labels (ankle / hip / toe / step)": " / ".join(str(labels.get(s, 0)) for s in STRATS[:-1]),
                "n": tot["n"], "in-sample": cell(tot["in_sample"]), "cross-validated": cell(tot["cross_validated"]),
                "null (one t_f)": cell(tot["null_constant_t_f"]),
                "recorded-rest x_f": cell(orc["held_out_t_f_oracle_x_f"]) if orc else "-"}
    pm = t2["paper_model"]
    text = [f"The shipped policy, {policy_name(t2)}, scores {totals(pm, 'cross_validated')} (X / Z) cross-validated "
            f"against {totals(pm, 'null_constant_t_f')} with one constant t_f (median {medians(pm, 'cross_validated')}), "
            f"on the {t2['n_survived_decoded']} of its {t2['n_trials']} pushes it survives ({push_span(t2)})."]
    for name, t in beside.items():
        pt = t["paper_model"]
        same = (" (the very same pushes)" if t["n_trials"] == t2["n_trials"]
                and t.get("trial_range") == t2.get("trial_range") else "")
        text.append(f"Decoded the same way, on {t['n_trials']} pushes drawn by the rule of Table II's {t2['n_trials']} "
                    f"(its seed, {push_span(t)}){same}, the {name} policy, {policy_name(t)}, scores "
                    f"{totals(pt, 'cross_validated')} cross-validated against {totals(pt, 'null_constant_t_f')} with one "
                    f"constant t_f, in-sample {totals(pt, 'in_sample')}, median {medians(pt, 'cross_validated')}, on the "
                    f"{t['n_survived_decoded']} pushes it survives.")
    files = ", ".join(["table_ii.json", *(f"{BESIDE[n]}/table_ii.json" for n in beside)])
    out = [(pd.DataFrame(rows).T, f"The shipped policy beside the {' and the '.join(beside)}, decoded alike on pushes "
                                  f"drawn alike: Table II's totals ({files})"), " ".join(text)]
    for name, t in beside.items():
        table, caption = table_ii_section(t, k)[0]
        out.append((table, f"The {name} policy: " + caption))
    return out


def laws_section(laws: dict) -> list:
    """Fig. 9's laws with their cross-validated RMSE (``tf_models.json``)."""
    rows = {(v, a, absc, kind): law for v in ("paper_model", "paper_model_arrival_time", "oracle_x_f") if laws.get(v)
            for a, by in laws[v].items() if a != "points" for absc, kinds in by.items() for kind, law in kinds.items()
            if law}
    return [(pd.DataFrame(rows).T[["n", "cv_rmse_s", "null_rmse_s", "knot", "coef"]],
             "Fig. 9's laws of t_f: k-fold cross-validated RMSE of t_f (s) against its spread (tf_models.json)")]


def ladder_section(val: dict) -> list:
    """The validation ladder (``controller_decoding.json``): rungs (a) and (b), with their diagnoses."""
    rungs = {"a: synthetic, measured start": "rung_a", "a: synthetic, from the known push": "rung_a_x_start_push",
             "b: engineered controller, measured start": "rung_b", "b: from the known push": "rung_b_x_start_push",
             "b: from the end of the push": "rung_b_x_start_end", "b: arrival-time reading": "rung_b_arrival_time"}
    vrows = {(name, a.upper()): {"n": val[key]["table"][a]["total"]["n"],
                                 **{c: cell(val[key]["table"][a]["total"][c]) for c in _R2},
                                 "undecidable": val[key]["table"][a].get("below_decision_resolution", 0),
                                 "cross_validated with undecidable": cell(val[key]["table"][a].get(
                                     "total_with_undecidable", val[key]["table"][a]["total"])["cross_validated"])}
             for name, key in rungs.items() if key in val for a in ("x", "z")}
    items = [(pd.DataFrame(vrows).T, "The decoder's validation ladder: mean ± std of R^2 (controller_decoding.json)")]
    missed = pd.DataFrame(val["rung_a"].get("missed_at_true_t_f", []))
    if len(missed):
        items.append((missed.set_index("trial_id"), "Rung (a): trials below R^2 0.99 at their true t_f, and the DCM's "
                                                    "margin to the step threshold (m)"))
    diag = val["rung_b_diagnosis"]
    split = diag.get("loss_split")
    if split:
        srows = {(g, a.upper()): {"n": v[a]["n"], "median R^2 at the controller's t_f": v[a]["r2_at_controller_t_f"]["median"],
                                  "mean R^2 at the controller's t_f": v[a]["r2_at_controller_t_f"]["mean"],
                                  "median in-sample R^2": v[a]["r2_in_sample_median"],
                                  "median in-sample t_f (s)": v[a]["t_f_in_sample_median_s"]}
                 for g, v in split["groups"].items() for a in ("x", "z")}
        items.append((pd.DataFrame(srows).T, f"Rung (b): where the loss sits, the controller's t_f = "
                                             f"{split['controller_t_f_s']:.2f} s, CoP at the sole edge within "
                                             f"{1000 * split['tol_m']:.0f} mm"))
        items.append((pd.DataFrame({"share of trials with the CoP at the edge": split["share_at_bound_by_strategy"]}),
                      "By strategy (x)"))
        by = split.get("x_by_strategy_and_push_sign")
        if by:
            brows = {(s, sign): {"n": v["n"], "median R^2 at the controller's t_f": v["r2_at_controller_t_f_median"],
                                 "model peak - recorded peak (m), median": v["peak_model_minus_recorded_m_median"]}
                     for s, signs in by.items() for sign, v in signs.items()}
            items.append((pd.DataFrame(brows).T, "Rung (b), x at the controller's t_f, by strategy and push sign "
                                                 "(forward: a force along +x)"))
    items.append(_ladder_text(val))
    items += _off_com_ladder(val)
    return items


def _num(v, fmt="{:.2f}") -> str:
    return "-" if v is None else fmt.format(v)


def _ladder_text(val: dict) -> str:
    a, b = val["rung_a"]["table"], val["rung_b"]["table"]
    diag = val["rung_b_diagnosis"]
    text = (f"Rung (a): cross-validated {totals(a, 'cross_validated')} (X / Z) against one constant t_f "
            f"{totals(a, 'null_constant_t_f')}; {len(val['rung_a'].get('missed_at_true_t_f', []))} synthetic trials score "
            f"below 0.99 at their true t_f; {a['x'].get('below_decision_resolution', 0)} are undecidable (DCM within "
            f"{1000 * val['rung_a'].get('decision_resolution_m', 0):.0f} mm of the step threshold; the DCM rebuilt between "
            f"samples is off by {1000 * val['rung_a'].get('dcm_reconstruction_error_m', {}).get('max', float('nan')):.1f} mm "
            f"at most), and with them X is {cell(a['x'].get('total_with_undecidable', a['x']['total'])['cross_validated'])}. "
            f"Rung (b), the engineered controller: cross-validated {totals(b, 'cross_validated')}, in-sample "
            f"{totals(b, 'in_sample')}, one constant t_f {totals(b, 'null_constant_t_f')}.")
    split = diag.get("loss_split")
    if split:
        g = split["groups"]

        def r2_at(name, ax="x"):
            return _num(g[name][ax]["r2_at_controller_t_f"]["median"])

        t_all = diag.get("in_sample_t_f_x_median_s")
        t_off, t_at = g["cop_off_bound"]["x"]["t_f_in_sample_median_s"], g["cop_at_bound"]["x"]["t_f_in_sample_median_s"]
        if t_all is not None and t_off is not None and t_at is not None:
            text += (f" Rung (b)'s in-sample t_f in x is {t_all:.2f} s at the median against the controller's "
                     f"{split['controller_t_f_s']:.2f} s: {t_off:.2f} s over the trials whose CoP stayed inside the soles, "
                     f"{t_at:.2f} s over those whose CoP reached their edge: where the ground cannot push as the plan asks, "
                     "the robot comes to rest later than its plan and a longer t_f fits it. The decoded point mass bounds "
                     "its CoP in double support only (free during a swing, `DecoderParams.cop_half_m`). The longer "
                     "median is the saturated trials', not a bias of the fit on the trials the QP could follow.")
        text += (f" At the controller's own t_f ({split['controller_t_f_s']:.2f} s) the median R^2 in x is "
                 f"{r2_at('cop_off_bound')} over the {g['cop_off_bound']['x']['n']} trials whose CoP stayed inside the "
                 f"soles and {r2_at('cop_at_bound')} over the {g['cop_at_bound']['x']['n']} whose CoP reached their edge "
                 f"(z: {r2_at('cop_off_bound', 'z')} and {r2_at('cop_at_bound', 'z')}).")
    td = diag.get("touchdown_split", {}).get("z")
    if td and td["n"]:
        share, jump = td["error_share_from_first_touchdown_median"], td["velocity_jump_at_touchdown_mps_median"]
        text += (f" Where the loss in z sits: over the {td['n']} kept trials with a touchdown, the decoded height at the "
                 f"controller's t_f scores {_num(td['r2_before_first_touchdown_median'])} (median) before the first "
                 f"touchdown and {_num(td['r2_whole_window_median'])} over the whole window; "
                 f"{_num(None if share is None else 100 * share, '{:.1f}')} % of its squared error comes from the "
                 f"touchdown on, where the recorded CoM's vertical velocity jumps by "
                 f"{_num(None if jump is None else 1000 * jump, '{:.0f}')} mm/s (median), a jolt the point mass does not have.")
    slip = diag.get("slip_split")
    if slip and slip["x"]["slid"]["n"]:
        def mean(grp):
            return _num(grp["cross_validated_mean"])

        sx, sz = slip["x"], slip["z"]
        text += (f" Where a standing sole slid on the ground (more than {1000 * slip['slip_m']:.0f} mm: the push outran "
                 f"its friction), neither the QP nor the point mass models the robot: such trials (x: {sx['slid']['n']}, "
                 f"z: {sz['slid']['n']}) score {mean(sx['slid'])} in x cross-validated and {mean(sz['slid'])} in z, "
                 f"against {mean(sx['held'])} and {mean(sz['held'])} over the {sx['held']['n']} and {sz['held']['n']} "
                 f"trials whose soles held (a diagnosis: the rung's score above keeps them).")
    return text


def _off_com_ladder(val: dict) -> list:
    off = val.get("rung_b_off_com")
    if not off:
        return []
    b = val["rung_b"]["table"]
    law, links, track = "other_set_law", off["link_split"], (off.get("tracking") or {}).get("by_link", {})

    def innov(name, key, stat):  # mm/s, RMS per re-plan in double support
        v = track.get(name, {}).get(f"rms_double_support_{key}_mps_{stat}")
        return None if v is None else 1000 * v

    lrows = {name: {**{(a.upper(), col): links[a].get(name, {}).get(k) for a in ("x", "z")
                       for col, k in (("n", "n"), ("rung (b)'s law", f"{law}_mean"), ("null", "null_constant_t_f_mean"))},
                    **{(f"innovation {ax}, mm/s", stat): innov(name, key, stat)
                       for ax, key in (("along", "along_push"), ("vertical", "vertical")) for stat in ("median", "max")}}
             for name in sorted(set(links["x"]) | set(links["z"]) | set(track))}
    ltable = pd.DataFrame(lrows).T
    for a in ("X", "Z"):  # a count, not a mean: "-" where the link has no row on that axis
        ltable[(a, "n")] = [_count(v) for v in ltable[(a, "n")]]
    ot = off["table"]
    text = (f"Off the CoM ({off['n_survived_decoded']} surviving trials on the torso, thighs and shins), rung (b)'s "
            f"law scores {totals(ot, law)} (X / Z) and one constant t_f {totals(ot, 'null_constant_t_f')}, against "
            f"{totals(b, 'cross_validated')} cross-validated on the pelvis; fitted to each trial, the MJMPC "
            f"scores {totals(ot, 'in_sample')}")
    fits = [ot[a]["total"]["in_sample"]["mean"] for a in ("x", "z")]
    text += (": the plan's form holds there, the pelvis trials' law of t_f does not carry over."
             if all(m is not None and m >= 0.85 for m in fits) else ".")
    others = [n for n in track if n != "pelvis"]
    if "pelvis" in track and others:
        def span(key, stat):
            vals = [innov(n, key, stat) for n in others if innov(n, key, stat) is not None]
            return f"{min(vals):.1f}-{max(vals):.1f}" if vals else "-"

        text += (f" Between re-plans the controller's CoM velocity leaves its plan by "
                 f"{innov('pelvis', 'along_push', 'median'):.1f} mm/s along the push and "
                 f"{innov('pelvis', 'vertical', 'median'):.2f} mm/s vertically after a pelvis push (RMS per re-plan in "
                 f"double support, median over the trials run again), and by {span('along_push', 'median')} and "
                 f"{span('vertical', 'median')} mm/s after the other links' pushes (medians per link; the largest single "
                 f"trials {span('along_push', 'max')} and {span('vertical', 'max')} mm/s): a push on a leg or the torso "
                 f"moves the robot in ways its planned point mass does not, in some trials far more than in others.")
    return [(ltable, "Pushes off the CoM, decoded with rung (b)'s t_f law (nothing fitted to them): mean R^2 by the "
                     "pushed link; and the controller's innovation, the RMS per re-plan in double support over 1 s "
                     "after the push, median and largest over the trials run again (controller_decoding.json, "
                     "rung_b_off_com)"), text]


def loss_sources_section(val: dict) -> list:
    """Rung (b)'s trials run again beside the controller's plan (``rung_b_diagnosis.loss_sources``)."""
    diag = val["rung_b_diagnosis"]
    if "loss_sources" not in diag:
        return []
    ls = diag["loss_sources"]
    names = {"reference": "the controller's reference (QP tracking)", "decoded": "decoded, at the controller's t_f",
             "decoded_from_reference_start": "decoded from the controller's start state",
             "decoded_zero_start_acceleration": "decoded with zero start acceleration (z)",
             "start_acceleration_error_mps2": "start acceleration, record - reference (m/s^2)"}
    lrows = {(a.upper(), s): {names[k]: v for k, v in cols.items()}
             for a, by in ls["median_r2"].items() for s, cols in by.items() if s != "n"}
    mx, mz = ls["median_r2"]["x"], ls["median_r2"]["z"]
    tracks = min(mx["all"]["reference"], mz["all"]["reference"]) >= 0.99
    nan = float("nan")
    text = (f"The controller's reference {'follows' if tracks else 'does not follow'} the recorded CoM: median R^2 "
            f"{mx['all']['reference']:.3f} in x and {mz['all']['reference']:.3f} in z. It is re-planned from the measured "
            f"state every plan period, so this does not show that the robot realises the accelerations the QP solves for "
            f"(below). In x the decoded model scores {mx['all']['decoded']:.2f} at the median "
            f"({mx.get('step', {}).get('decoded', nan):.2f} over the steps, {mx.get('hip', {}).get('decoded', nan):.2f} "
            f"over the hip trials). In z it scores {mz['all']['decoded']:.2f}; over the steps "
            f"{mz.get('step', {}).get('decoded', nan):.2f}, and {mz.get('step', {}).get('decoded_from_reference_start', nan):.2f} "
            f"from the controller's own start state: the 25 Hz record's start acceleration is off by "
            f"{mz.get('step', {}).get('start_acceleration_error_mps2', nan):.2f} m/s^2 there (median). Even from the "
            f"controller's start, a point mass that plans its height back to the target cannot foresee the millimetres "
            f"the swing and the touchdown move the CoM afterwards: in z the robot under the QP is not the point mass its "
            f"plan assumes.")
    return [(pd.DataFrame(lrows).T, f"Rung (b): median R^2 against the recorded CoM over {ls['median_r2']['x']['n']} "
                                    f"trials run again (controller_decoding.json, rung_b_diagnosis.loss_sources)"), text]


def readings_section(t2: dict, val: dict | None) -> list:
    """Both readings of eq. (5) on the policy (``table_ii.json``) and the engineered controller
    (``controller_decoding.json``): totals, mean and median."""
    rows = {}
    for name, table in (("policy, fixed horizon", t2["paper_model"]),
                        ("policy, arrival time", t2.get("paper_model_arrival_time")),
                        ("controller, fixed horizon", val and val["rung_b"]["table"]),
                        ("controller, arrival time", val and val.get("rung_b_arrival_time", {}).get("table"))):
        if not table:
            continue
        for a in ("x", "z"):
            tot = table[a]["total"]
            rows[(name, a.upper())] = {"n": tot["n"], **{f"{c} {st}": tot[c][st] for c in _R2 for st in ("mean", "median")}}
    items = [(pd.DataFrame(rows).T, "The two readings of eq. (5): Table II's totals, mean and median R^2 "
                                    "(table_ii.json, controller_decoding.json)")]
    pa, pf = t2.get("paper_model_arrival_time"), t2["paper_model"]
    if pa:
        better = {a: "arrival time" if pa[a]["total"]["cross_validated"]["median"] > pf[a]["total"]["cross_validated"]["median"]
                  else "fixed horizon" for a in ("x", "z")}
        text = (f"On the policy the cross-validated medians are {medians(pf, 'cross_validated')} (X / Z) with a fixed "
                f"horizon and {medians(pa, 'cross_validated')} with the arrival time, in-sample {medians(pf, 'in_sample')} "
                f"and {medians(pa, 'in_sample')}: the {better['x']} reading fits x better, the {better['z']} z.")
        if val and val.get("rung_b_arrival_time"):
            cb, ca = val["rung_b"]["table"], val["rung_b_arrival_time"]["table"]
            text += (f" The engineered controller, which plans with a fixed horizon, decodes to "
                     f"{totals(cb, 'cross_validated')} cross-validated with its own reading and "
                     f"{totals(ca, 'cross_validated')} with the arrival time.")
        items.append(text)
    return items


def reference_rung_section(val: dict) -> list:
    """Rung (a) from the independent generator (``controller_decoding.json``, ``rung_a_reference``)."""
    ref = val.get("rung_a_reference")
    if not ref:
        return []
    rows = {}
    for gen, by in ref.items():
        for rd in ("fixed_horizon", "arrival_time"):
            for a in ("x", "z"):
                tot, rec = by[rd]["table"][a]["total"], by[rd]["t_f_recovery"][a]
                rows[(gen, rd, a.upper())] = {"n": tot["n"], "cross-validated": tot["cross_validated"]["mean"],
                                              "null": tot["null_constant_t_f"]["mean"],
                                              "t_f error median (s)": rec["error_median_s"],
                                              "|t_f error| max (s)": rec["abs_error_max_s"],
                                              "within half a sample": rec["share_within_half_sample"]}
    return [(pd.DataFrame(rows).T, "Rung (a) from the independent generator (closed-form quintics and scipy's receding "
                                   "loop, no decoder code): generated reading, decoded reading, axis; t_f in-sample "
                                   "against the truth (controller_decoding.json, rung_a_reference)")]


def rung_c_section(law: dict | None) -> list:
    """Rung (c): the engineered controller with a known t_f law (``controller_law.json``)."""
    if not law:
        return []
    rows = {}
    for rd in ("fixed_horizon", "arrival_time"):
        for a in ("x", "z"):
            tot = law[rd]["table"][a]["total"]
            rows[(rd, a.upper())] = {"n": tot["n"], **{c: tot[c]["mean"] for c in _R2},
                                     **({"t_f in-sample, median relative error": law[rd]["in_sample_t_f_relative_error_median"],
                                         "t_f cross-validated, median relative error":
                                             law[rd]["cross_validated_t_f_relative_error_median"]} if a == "x" else {})}
    fh = law["fixed_horizon"]
    a, b = law["params"]["controller"]["t_f_law"]
    text = (f"Rung (c): the engineered controller with t_f = {a:g} + {b:g} d (d the capture offset a sample after the "
            f"push; true t_f {fh['true_t_f_s']['min']:.2f}-{fh['true_t_f_s']['max']:.2f} s over "
            f"{fh['true_t_f_s']['n']} kept trials) decodes, with its own reading, to in-sample t_f within "
            f"{100 * fh['in_sample_t_f_relative_error_median']:.0f} % of the truth at the median and cross-validated "
            f"within {100 * fh['cross_validated_t_f_relative_error_median']:.0f} %; cross-validated R^2 "
            f"{totals(fh['table'], 'cross_validated')} against the one-t_f null {totals(fh['table'], 'null_constant_t_f')}.")
    return [(pd.DataFrame(rows).T, "Rung (c), a known t_f law (controller_law.json)"), text]


def sensitivity_section(sens: dict) -> list:
    """How Table II's totals move with the decoder's open choices (``sensitivity.json``)."""
    s = sens["sensitivity"]
    df = pd.DataFrame(s["rows"]).set_index(["variant", "axis"])
    floor = ", ".join(f"{a} {100 * v:.1f} cm" for a, v in s["noise_floor_m"].items())
    ends = s.get("t_f_end_axes", ["x", "z"])
    refit = (f"; a later end of the t_f search refits {' and '.join(a.upper() for a in ends)}, the axes with kept fits at "
             "its end" if ends else "; no kept fit lies at the t_f search's end, so no later end is refitted")
    return [(df, f"Sensitivity of Table II's totals (sensitivity.json): as decoded (noise floor {floor}, t_f searched "
                 f"to {s['t_f_end_s']:g} s, the {s['reading'].replace('_', ' ')} reading), then one choice changed at a "
                 f"time{refit}")]


def where_lost_section(sens: dict) -> list:
    """The step optimiser's x_f against each trial's rest, and the chain where X is lost (``sensitivity.json``)."""
    items = []
    for reading, lost in sens["where_lost"].items():
        err = lost["x_f_error"]
        rows = {s: v for s, v in err.items() if isinstance(v, dict)}
        items.append((pd.DataFrame(rows).T, f"x_f of the step optimiser against each trial's rest ({reading.replace('_', ' ')} "
                                            f"reading; within {100 * err['tol_m']:.0f} cm)"))
        chain = pd.DataFrame({(a, st): {k: v for k, v in c[st].items()} for a, c in lost["chain"].items()
                              for st in ("mean", "median")})
        items.append((chain, f"Where the score is lost ({reading.replace('_', ' ')} reading): in-sample, held-out t_f with "
                             f"the recorded rest, and cross-validated with the step optimiser's x_f (x) or Table II's "
                             f"z_f (z) as the target; loss_to_x_f is the target's part"))
    return items


def old_fit_section(t2_old: dict, t2: dict) -> list:
    """The a0-fitted negative (``table_ii_a0_fitted.json``) beside Table II."""
    def frame(key):
        return pd.DataFrame(t2_old[key])

    accel = pd.DataFrame({tuple(key.rsplit("_", 1)): v for key, v in t2_old["accel_modes"].items()}).T
    return [(frame("ours"), f"The old fit (a0 fitted to each held-out trial), mean R^2 over "
                            f"{int(frame('n').loc['X', 'total'])} trials: not cross-validated"),
            (frame("in_sample"), "The old fit, in-sample"),
            (accel, "The old fit by the estimate of the start acceleration and by the horizon"),
            f"The old fit's table reads X {t2_old['ours']['total']['X']:.2f} / Z {t2_old['ours']['total']['Z']:.2f}; "
            f"decoded with nothing fitted to the held-out trial, Table II above reads "
            f"{totals(t2['paper_model'], 'cross_validated')}."]
