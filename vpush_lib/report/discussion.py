"""The discussion chapter's prose and tables, composed from the result files (chapter 09).

Every number is read from a file that the code wrote; the functions return a table or Markdown that
the chapter displays. Floor 7 (report).
"""

from __future__ import annotations

from pathlib import Path

from ..learning.registry import protocol_summary, run_folder
from ..paths import PREVIOUS_DIR, SECOND_DIR, resolve
from ..paths import load_result as load
from .rivals import discrimination_finding, rivals_finding

__all__ = ["reproduced_table", "departure", "decoder_findings", "differences", "runs_line", "table_iv", "EARLY_RUNS"]

EARLY_RUNS = ("a", "b", "e", "f", "g", "j_1050k", "j_shipped", "protocol_g_s101_1h75", "protocol_g_s101")  # chapter II's runs; the chapter Training experiments has all


def _dirs(policy_dir, results_dir):
    return Path(resolve(policy_dir)), Path(resolve(results_dir))


def runs_line(folder) -> str:
    """'name: fwd / left / back / right N s, shin and drop' for one evaluated run folder."""
    e = load(Path(folder) / "evaluation.json")
    m = e["max_impulse_ns"]
    shin, drop = e["policy"]["shin_push_108ns"], e["policy"]["drop_0p55m"]
    return (f"`{Path(folder).name}` {m['forward']['policy']:.0f} / {m['left']['policy']:.0f} / {m['backward']['policy']:.0f} / "
            f"{m['right']['policy']:.0f} N s, shin push {'survived' if shin['survived'] else 'fell'} "
            f"({shin['steps']} step{'' if shin['steps'] == 1 else 's'}), "
            f"drop {'survived' if drop['survived'] else 'fell'}")


def _lever_line() -> str:
    """Whether the charge raises Z reliably: runs u (k_rise 2, another seed), v (run t trained longer) and x
    (r's charge, another seed, drop starts), on the same 400 pushes."""
    runs = {n: load(f"data/runs/{n}/decode_400_table_ii.json") for n in ("r", "t", "u", "v", "x")}
    z = {n: d["table"]["z"]["total"] for n, d in runs.items()}
    return (f"The lever is not reliable: with `k_rise` 2 and another seed (run u) Z is {z['u']:.2f} on 400 pushes, "
            f"run t (Z {z['t']:.2f}) trained 1.15 h longer (run v) falls to {z['v']:.2f}, and r's own charge with "
            f"another seed and drop-landing starts (run x) gives {z['x']:.2f}, against r's {z['r']:.2f}.")




def side_push_sentence(rows: list[dict]) -> str:
    """What the policy does past the pendulum's side bound (``capturability.json``'s
    ``policy_side_push_gait``): per replayed impulse, the seeds it survives, its median lift-offs and
    flights, crossed legs and widest stance; then which of the bound's premises these rule out."""
    import numpy as np

    if not rows:
        return "its side pushes were not replayed (capturability.json holds no policy_side_push_gait)."
    parts = []
    for j in sorted({r["impulse_ns"] for r in rows}):
        g = [r for r in rows if r["impulse_ns"] == j]
        parts.append(f"at {j:.0f} N s it survives {sum(r['survived'] for r in g)} of {len(g)} seeds with a median of "
                     f"{np.median([r['lift_offs'] for r in g]):.0f} lift-offs and {np.median([r['flights'] for r in g]):.0f} "
                     f"flights (both feet off for two samples or more) in 4 s")
    flights = sum(r["flights"] for r in rows)
    crossed = sum(r["crossed_samples"] for r in rows)
    width = max(r["stance_width_max_m"] for r in rows)
    ruled = []
    ruled.append("it hops" if flights > len(rows) else "it barely hops")
    ruled.append(f"its legs cross in {crossed} samples" if crossed else "its legs never cross")
    return ("replayed, " + "; ".join(parts) + ". " + ", ".join(ruled).capitalize()
            + f", and its stance reaches {width:.2f} m across. Flights and crossed legs do not carry it past the bound "
            "where they are rare; the pendulum also leaves out angular momentum about the CoM (the hip strategy) and "
            "changes of the CoM's height, and which of these carries the policy further is not measured here "
            "(`capturability.json`, `policy_side_push_gait`).")


def reproduced_table(policy_dir="data/policy", results_dir="data/results"):
    """The study's headline numbers beside the paper's: a table (quantity -> paper, ours)."""
    import pandas as pd

    policy_dir, results_dir = _dirs(policy_dir, results_dir)
    ev = load(Path(policy_dir) / "evaluation.json")
    t2 = load(Path(results_dir) / "table_ii.json")  # Table II: the decoder
    t3 = load(Path(results_dir) / "table_iii.json")
    wbc = load(Path(results_dir) / "wbc_eval.json")
    prov = load(Path(policy_dir) / "provenance.json")
    rows = []
    if prov:
        proto = prov.get("protocol") or {}
        hours = proto.get("total_training_h", prov["wall_time_s"] / 3600)  # the whole chain of runs, not the last segment
        rows.append(("training time", "6-8 h (GPU desktop)", f"{hours:.2f} h over its chain of runs, one CPU core each"))
    if ev:
        mi = ev["max_impulse_ns"]
        rows.append(("max impulse, force forward / backward (N s)", "up to 210 (the range of the trials)",
                     f"{mi['forward']['policy']:.0f} / {mi['backward']['policy']:.0f} (PD: {mi['forward']['pd_baseline']:.0f} / {mi['backward']['pd_baseline']:.0f})"))
        rows.append(("max impulse, force left / right (N s)", "n/a", f"{mi['left']['policy']:.0f} / {mi['right']['policy']:.0f}"))
        shin, drop = ev["policy"]["shin_push_108ns"], ev["policy"]["drop_0p55m"]
        rows.append(("108 N s shin push", "survives, 3 steps",
                     f"{'survives' if shin['survived'] else 'falls'}, {shin['steps']} steps"))
        rows.append(("0.55 m drop", "survives", "survives" if drop["survived"] else "falls"))
    if t2:
        for ax in ("x", "z"):
            tot = t2["paper_model"][ax]["total"]
            rows.append((f"Table II total, {ax.upper()} (cross-validated; one constant t_f)", f"{t2['paper'][ax]['total']:.2f}",
                         f"{tot['cross_validated']['mean']:.2f}; {tot['null_constant_t_f']['mean']:.2f}"))
    if t3:
        for ax in ("X", "Z"):
            rows.append((f"Table III total, {ax} (surrogate humans)", f"{t3['paper']['total'][ax]:.2f}", f"{t3['ours']['total'][ax]:.2f}"))
    if wbc:
        rows.append(("engineered controller max impulse forward (N s)", "not run in the paper", f"{wbc['max_impulse_ns'].get('forward', float('nan')):.0f}"))
    return pd.DataFrame(rows, columns=["quantity", "paper", "ours"]).set_index("quantity")


def departure(t2: dict) -> str:
    """One sentence: where the policy departs from minimum jerk and by how much, per axis, from the
    decoder's Table II (``table_ii.json``): in-sample (t_f fitted to the trial: the model's ceiling),
    cross-validated (t_f from the law) and the one-t_f null, beside the paper's."""
    pm = t2["paper_model"]

    def cols(a):
        tot = pm[a]["total"]
        return {c: tot[c]["mean"] for c in ("in_sample", "cross_validated", "null_constant_t_f")}

    c = {a: cols(a) for a in ("x", "z")}
    per = "; ".join(f"{a.upper()} in-sample {c[a]['in_sample']:.2f}, cross-validated {c[a]['cross_validated']:.2f}, "
                    f"one constant t_f {c[a]['null_constant_t_f']:.2f} (the paper: {t2['paper'][a]['total']:.2f})"
                    for a in ("x", "z"))
    worst = min(("x", "z"), key=lambda a: c[a]["in_sample"])
    gap = {a: c[a]["cross_validated"] - t2["paper"][a]["total"] for a in ("x", "z")}
    law = {a: c[a]["cross_validated"] - c[a]["null_constant_t_f"] for a in ("x", "z")}
    return (f"Mean R^2 of the paper's closed-loop MJMPC on the policy's {t2['n_survived_decoded']} surviving pushes: {per}. "
            f"Even with t_f fitted to each trial the model misses most in {worst.upper()} (in-sample "
            f"{c[worst]['in_sample']:.2f}); cross-validated it differs from the paper's by "
            f"{gap['x']:+.2f} in X and {gap['z']:+.2f} in Z, and Fig. 9's law of t_f gains "
            f"{law['x']:+.2f} / {law['z']:+.2f} (X / Z) over one constant t_f.{_censored_clause(t2)}")


def _censored_clause(t2: dict) -> str:
    """Where fits sit at the end of the t_f search (``in_sample_at_t_f_max``): recoveries slower than
    any plan searched. Empty when none does (or the file predates the count)."""
    pm = t2["paper_model"]
    at = {a: pm[a].get("in_sample_at_t_f_max", 0) for a in ("x", "z")}
    if not any(at.values()):
        return ""
    t_max = t2["params"]["decoders"]["paper_model"]["t_f_grid"][1]
    kept = {a: pm[a]["total"]["n"] for a in ("x", "z")}
    parts = " and ".join(f"{at[a]} of the {kept[a]} fits in {a.upper()}" for a in ("x", "z") if at[a])
    return (f" Many recoveries are slower than any plan searched: the least squares of {parts} lie at the "
            f"search's end, t_f = {t_max:g} s, or beyond.")


def decoder_findings(results_dir="data/results") -> str:
    """What the decoder shows about the policy, as Markdown bullets read from its files
    (``table_ii.json``, ``controller_decoding.json``, ``feasibility.json``, ``table_ii_a0_fitted.json``)."""
    results_dir = Path(resolve(results_dir))
    old = load(results_dir / "table_ii_a0_fitted.json")
    val = load(results_dir / "controller_decoding.json")
    t2 = load(results_dir / "table_ii.json")
    feas = load(results_dir / "feasibility.json")["paper_model"]

    def r2s(table, col):  # "-" where no trial is above the noise floor
        means = [table[a]["total"][col]["mean"] for a in ("x", "z")]
        return " / ".join("-" if m is None else f"{m:.2f}" for m in means)

    lines = [
        f"* **The decoder recovers a controller whose answer it knows**: on closed-loop synthetic trials its "
        f"cross-validated R^2 is {r2s(val['rung_a']['table'], 'cross_validated')} (X / Z; one constant t_f: "
        f"{r2s(val['rung_a']['table'], 'null_constant_t_f')}).",
        f"* **On the engineered controller** (rung b, pelvis pushes): cross-validated "
        f"{r2s(val['rung_b']['table'], 'cross_validated')}, in-sample {r2s(val['rung_b']['table'], 'in_sample')}"
        + _loss_split_clause(val) + (
            ". The decoder recovers a known MJMPC behind a QP on these pushes (the issue's bar: 0.90 on both axes), so "
            "where the policy scores lower on the same kind of push, the shortfall is the policy's"
            if _holds(val["rung_b"]["table"]) else
            ". Where the decoder loses R^2 on a known MJMPC, a low R^2 of the policy cannot be laid on the policy alone")
        + "." + _off_com_clause(val, t2, r2s),
        f"* **Where the policy departs from minimum jerk.** {departure(t2)} Given each trial's own recorded "
        f"rest as x_f (oracle, not cross-validated) the held-out R^2 is {r2s(t2['oracle_x_f'], 'held_out_t_f_oracle_x_f')}: "
        "what the oracle gains is where the policy steps to, which the step optimiser does not predict. The old table "
        f"({old['ours']['total']['X']:.2f} / {old['ours']['total']['Z']:.2f}, `table_ii_a0_fitted.json`) needed the start "
        "acceleration fitted to each held-out trial.",
        f"* **Feasibility**: {feas['mjmpc']['total'].get('share_feasible', float('nan')):.0%} of the decoded plans and "
        f"{feas['policy']['total'].get('share_feasible', float('nan')):.0%} of the policy's recorded motions stay within "
        f"{feas['limits']['f_max_n']:.0f} N and {feas['limits']['tau_max_nm']:.0f} N m with a kick force that never pulls "
        f"(lowest kick force of the recordings {feas['policy']['total'].get('min_force_n', float('nan')):.0f} N): the paper's "
        "'well below the limits' holds for the plans only as far as this share says.",
    ]
    rivals = rivals_finding(t2)
    if rivals:  # the paper's footnote 1, tested: the MJMPC against PD, LQR and first order on the same trials
        disc = discrimination_finding(val.get("rung_discrimination"))
        lines.append("* **Minimum jerk against its rivals** (footnote 1, `table_ii.json` rivals). " + rivals
                     + ("" if disc is None else " " + disc))
    sens = load(results_dir / "sensitivity.json")
    if sens:
        lines.append(where_lost_bullet(sens, val))
    second = load(results_dir / SECOND_DIR / "table_ii.json")
    if second:
        lines.append(second_policy_bullet(t2, second, r2s, stance=_quiet_stance(t2), second_stance=_quiet_stance(second)))
    previous = load(results_dir / PREVIOUS_DIR / "table_ii.json")
    if previous:
        lines.append(previous_policy_bullet(t2, previous, r2s))
    return "\n".join(lines)


def previous_policy_bullet(t2: dict, previous: dict, r2s) -> str:
    """The shipped policy (``table_ii.json``) beside the one shipped before it (``previous_policy/table_ii.json``),
    decoded alike on pushes drawn alike (each direction's impulses matched to each one's own max impulse):
    their trials' spans, their cross-validated and null totals, and the change of the cross-validated
    mean per axis from the previous policy to the shipped one."""
    from .fit_tables import policy_name, push_span

    def one(t, role):
        pm = t["paper_model"]
        return (f"the {role} policy, `{policy_name(t)}` (pushes of {push_span(t)}, {t['n_survived_decoded']} of "
                f"{t['n_trials']} survived), cross-validated R^2 {r2s(pm, 'cross_validated')} (X / Z) against "
                f"{r2s(pm, 'null_constant_t_f')} with one constant t_f")

    def change(a, stat="mean"):
        new, old = (t["paper_model"][a]["total"]["cross_validated"].get(stat) for t in (t2, previous))
        return "-" if new is None or old is None else f"{new - old:+.2f}"
    return (f"* **The policy shipped before it.** Decoded alike: {one(t2, 'shipped')}; {one(previous, 'previous')}. "
            f"From the previous policy to the shipped one the cross-validated mean changes by {change('x')} on X and "
            f"{change('z')} on Z, the median by {change('x', 'median')} and {change('z', 'median')} (a mean of per-trial "
            "R^2 follows its worst trials, the median its typical one).")


def _quiet_stance(t2: dict) -> dict | None:
    """The quiet-stance block of the quality evaluation (``evaluation.json``'s ``quality.policy``: lift-offs
    and sole travel in 10 s unpushed) of the policy a ``table_ii.json`` decodes; ``None`` without one."""
    ev = load(resolve(t2.get("policy", "data/policy")) / "evaluation.json")
    return ((ev or {}).get("quality") or {}).get("policy", {}).get("quiet_stance")


def second_policy_bullet(t2: dict, second: dict, r2s, stance: dict | None = None,
                         second_stance: dict | None = None) -> str:
    """Is Table II's low R^2 the stamping's? The shipped policy (``table_ii.json``) and the second
    (``second_policy/table_ii.json``), decoded alike on pushes drawn alike, each with its quiet stance
    (lift-offs and sole travel in 10 s unpushed, ``evaluation.json``): which of them stamps less, their
    cross-validated and null totals, and what that says about the paper's claim."""
    from .fit_tables import policy_name

    named = [(t2, stance, "shipped"), (second, second_stance, "second")]

    def lifts(st):
        return float("inf") if not st else st["lift_offs"] + st["sole_travel_m"]  # lift-offs first, then travel

    calm, stamper = sorted(named, key=lambda n: lifts(n[1]))

    def one(t, st, role):
        pm = t["paper_model"]
        quiet = (f"{st['lift_offs']} lift-offs and {100 * st['sole_travel_m']:.1f} cm of sole travel in 10 s unpushed"
                 if st else "no quality evaluation")
        return (f"the {role} policy, `{policy_name(t)}` ({quiet}; {t['n_survived_decoded']} of {t['n_trials']} pushes "
                f"survived), cross-validated R^2 {r2s(pm, 'cross_validated')} (X / Z) against "
                f"{r2s(pm, 'null_constant_t_f')} with one constant t_f")
    cv = {a: calm[0]["paper_model"][a]["total"]["cross_validated"]["mean"] for a in ("x", "z")}
    null = {a: calm[0]["paper_model"][a]["total"]["null_constant_t_f"]["mean"] for a in ("x", "z")}
    beats = [a.upper() for a in ("x", "z") if cv[a] is not None and null[a] is not None and cv[a] > null[a]]
    return (f"* **Is it the stamping?** Decoded alike, on pushes drawn as Table II's: {one(*calm)}; {one(*stamper)}. For the "
            f"policy that stamps less, the fitted t_f law "
            + (f"beats the constant on {' and '.join(beats)}" if beats else "beats the constant on neither axis")
            + (f"; on both axes its R^2 stays below 0, below its own trial's mean (the paper: "
               f"{t2['paper']['x']['total']:.2f} / {t2['paper']['z']['total']:.2f}): a policy that balances without "
               "stamping does not make the paper's model fit, so Table II's shortfall is not the stamping's alone"
               if all(v is not None and v < 0 for v in cv.values()) else
               ": where its R^2 rises above the other's, the stamping was part of what the model could not follow")
            + ".")


def where_lost_bullet(sens: dict, val: dict | None = None) -> str:
    """Where X and Z are lost (``sensitivity.json``'s ``where_lost``, the headline's reading): the
    medians along in-sample with the recorded rest -> held-out t_f -> the step optimiser's x_f, the
    step optimiser's x_f error per strategy, and the two readings' cross-validated medians."""
    reading = sens["sensitivity"]["reading"]
    lost = sens["where_lost"][reading]
    parts = []
    target = {"x": ("the step optimiser's x_f", "x_f's part"), "z": ("Table II's z_f", "z_f's part")}
    z_f = (sens.get("params", {}).get("decoder") or {}).get("z_nominal_m")
    z_text = "Table II's z_f" + ("" if z_f is None else f" ({z_f:.3f} m)")
    for a in ("x", "z"):
        m = lost["chain"][a]["median"]
        m = {k: "-" if v is None else format(v, "+.2f" if k.startswith("loss") else ".2f") for k, v in m.items()}
        parts.append(f"{a.upper()}: {m['oracle_in_sample']} in-sample with the recorded rest, "
                     f"{m['oracle_held_out_t_f']} with t_f held out ({m['loss_to_t_f']}: t_f's part), "
                     f"{m['paper_cross_validated']} with {target[a][0]} as well ({m['loss_to_x_f']}: {target[a][1]})")
    err = lost["x_f_error"]
    by = ", ".join(f"{s} {100 * v['abs_error_median_m']:.1f} cm ({v['share_within_tol']:.0%} within "
                   f"{100 * err['tol_m']:.0f} cm, n {v['n']})" for s, v in err.items()
                   if isinstance(v, dict) and v.get("n") and s != "total")
    rows = {(r["variant"], r["axis"]): r for r in sens["sensitivity"]["rows"]}
    other = next((v for (v, a) in rows if v.startswith("reading ") and a == "x"), None)
    readings = ""
    if other:
        readings = (f" With the other reading ({other.removeprefix('reading ').replace('_', ' ')}) the cross-validated "
                    f"medians are {rows[(other, 'x')]['cross_validated_median']:.2f} / "
                    f"{rows[(other, 'z')]['cross_validated_median']:.2f}, against "
                    f"{rows[('as decoded', 'x')]['cross_validated_median']:.2f} / "
                    f"{rows[('as decoded', 'z')]['cross_validated_median']:.2f}.")
    from ..experiments.sensitivity import Z_F_PRE_PUSH

    own = rows.get((Z_F_PRE_PUSH, "z"))
    if own and own["cross_validated_median"] is not None:
        readings += (f" With z_f the trial's own standing height before the push (known then, nothing of the outcome "
                     f"read) in place of {z_text}, Z's cross-validated median is "
                     f"{own['cross_validated_median']:.2f} (mean {own['cross_validated_mean']:.2f}) against "
                     f"{rows[('as decoded', 'z')]['cross_validated_median']:.2f}: the height target accounts for "
                     f"{own['cross_validated_median'] - rows[('as decoded', 'z')]['cross_validated_median']:+.2f} of "
                     "the median; "
                     + ("with it the plan beats the trial's mean height." if own["cross_validated_median"] > 0 else
                        "even with it the plan does no better than the trial's mean height (R^2 <= 0)."))
    return (f"* **Where X and Z are lost** (medians, `sensitivity.json`, the {reading.replace('_', ' ')} reading): "
            + "; ".join(parts) + f". The step optimiser's final x_f lies from where each trial comes to rest by "
            f"{100 * err['total']['abs_error_median_m']:.1f} cm at the median ({by})." + readings)


RUNG_B_BAR = 0.90  # issue 19's acceptance: rung (b) cross-validated R^2 on both axes


def _holds(table: dict) -> bool:
    means = [table[a]["total"]["cross_validated"]["mean"] for a in ("x", "z")]
    return all(m is not None and m >= RUNG_B_BAR for m in means)


def _off_com_clause(val: dict, t2: dict, r2s) -> str:
    """' Off the CoM ...': the pushes on the torso, thighs and shins decoded with the pelvis trials' law,
    for the controller (``controller_decoding.json``) and the policy (``table_ii.json``), when the files have them."""
    parts = []
    if val.get("rung_b_off_com"):
        parts.append(f"the controller {r2s(val['rung_b_off_com']['table'], 'other_set_law')}")
    if t2.get("paper_model_off_com"):
        parts.append(f"the policy {r2s(t2['paper_model_off_com']['table'], 'other_set_law')}")
    if not parts:
        return ""
    return (" Pushed off the CoM (torso, thighs, shins), where the point mass struck at its CoM is not the model, the "
            f"pelvis trials' law scores {' and '.join(parts)} (X / Z, nothing fitted to those trials).")


def _loss_split_clause(val: dict) -> str:
    """'; at the controller's own t_f ...' from ``rung_b_diagnosis.loss_split`` when the file has it."""
    split = val.get("rung_b_diagnosis", {}).get("loss_split")
    if not split:
        return ""
    g = split["groups"]

    def med(name):
        v = g[name]["x"]["r2_at_controller_t_f"]["median"]
        return "-" if v is None else f"{v:.2f}"

    return (f"; at the controller's own t_f ({split['controller_t_f_s']:.2f} s) the median X R^2 is {med('cop_off_bound')} "
            f"over the {g['cop_off_bound']['x']['n']} trials whose CoP stayed inside the soles and {med('cop_at_bound')} "
            f"over the {g['cop_at_bound']['x']['n']} whose CoP reached their edge (`loss_split`)")


def differences(policy_dir="data/policy", results_dir="data/results") -> str:
    """Where and why the study differs from the paper, as Markdown bullets read from the result files."""
    policy_dir, results_dir = _dirs(policy_dir, results_dir)
    ev = load(policy_dir / "evaluation.json")
    t2 = load(results_dir / "table_ii.json")
    old = load(results_dir / "table_ii_a0_fitted.json")  # the old fit: run r's decodings are in its schema
    state = load(Path(policy_dir) / "train_state.json")
    parent = state.get("init_from") or {}
    parent_dir = run_folder(parent.get("folder"), policy_dir)  # as recorded, else the registry's copy
    parent_state = load(parent_dir / "train_state.json") if parent_dir is not None else None
    lineage_h = (state.get("wall_s", 0.0) + (parent_state or {}).get("wall_s", 0.0)) / 3600
    others = [runs_line(f) for f in (resolve("data/runs") / n for n in EARLY_RUNS) if (f / "evaluation.json").is_file()]
    tsne = load(Path(results_dir) / "tsne.json")
    zg = load(Path(results_dir) / "z_gait.json")
    capb = load(Path(results_dir) / "capturability.json")
    text = []
    if ev:
        mi = ev["max_impulse_ns"]
        ratio = {k: mi[k]["policy"] / mi[k]["pd_baseline"] for k in mi}
        prov = load(Path(policy_dir) / "provenance.json") or {}
        proto = prov.get("protocol")
        from ..learning.presets import get_preset

        preset = get_preset((prov.get("params") or {}).get("preset"))
        hz = preset.sense_hz(prov.get("env_config") or {})  # the lab samples its 47 channels at the PD's rate
        best = max(mi, key=lambda k: mi[k]["policy"])
        if proto:
            budget = (f"{proto['total_timesteps'] / 1e6:.2f} M steps in {proto['total_training_h']:.2f} h on one CPU core "
                      f"over {len(proto['chain'])} runs (its protocol: pushes on the {' and '.join(proto['push_links'])} "
                      f"only, {'some' if proto['controller_derived_starts'] else 'no'} episode started from the engineered "
                      f"controller's states, {'some' if proto['drop_starts'] else 'no'} drop start; observation noise of std "
                      f"{max(c['obs_noise_std'] for c in proto['chain']):g} per raw channel in the last run; `provenance.json`, key "
                      "`protocol`)")
        else:
            budget = (f"{state.get('timesteps', 0) / 1e6:.2f} M steps in {state.get('wall_s', 0) / 3600:.2f} h on one CPU core"
                      + (f", starting from `{parent['folder']}` ({parent.get('timesteps', 0) / 1e6:.2f} M steps, "
                         f"{lineage_h:.2f} h in all)" if parent_state else ""))
        text.append(
            "* **Training budget and stepping.** The paper trained 6-8 hours on a GPU desktop; the shipped policy trained "
            + budget
            + f", sensed at {hz:g} Hz{' as in the paper' if hz == 500.0 else ' (the paper samples at 500 Hz)'}. "
            f"It withstands {runs_line(policy_dir).split(' ', 1)[1]}; "
            f"against the PD baseline that is {' / '.join(f'{ratio[k]:.1f}x' for k in ('forward', 'left', 'backward', 'right'))} "
            f"(force forward, left, backward, right): most with the force {best} ({mi[best]['policy']:.0f} N s, the paper's "
            f"trials reach 210 N s). "
            + preset.recipe(prov)
            + "The other runs, evaluated the same way: " + "; ".join(others) + ".")
        if capb:
            b, meas = capb["bounds"], capb["measured"]
            n_last = str(capb["params"]["n_steps"][-1])
            reach, lim = b["hip-roll reach"], b["step optimiser's limits"]
            side = max(reach[d][n_last] for d in ("left", "right"))
            ankle = min(lim[d]["0"] for d in ("left", "right"))  # the ankle strategy alone, within the stance
            text.append(
                f"* **What the body allows.** A linear inverted pendulum of Valkyrie's mass, its CoP always on the sole edge "
                f"nearest the push and moved the instant a foot lands, steps of 0.25 s, legs that cannot cross, stops at most "
                f"{side:.0f} N s from the side with {n_last} steps and {max(reach[d]['1'] for d in ('left', 'right')):.0f} N s "
                "with one, even with the near leg swung to its hip-roll limit on every step, and "
                f"{lim['left'][n_last]:.0f} N s within the step optimiser's 0.45 m stance "
                f"(ankle strategy alone: {lim['left']['0']:.0f} N s). The controllers that keep a sole on the ground stop "
                "near the latter: "
                + ", ".join(f"{k} {v['left']:.0f} / {v['right']:.0f} N s" for k, v in meas.items() if k != "policy")
                + " (left / right). "
                + (f"The policy is measured past even the generous bound ({meas['policy']['left']:.0f} / "
                   f"{meas['policy']['right']:.0f} N s): " + side_push_sentence(capb.get("policy_side_push_gait") or [])
                   if max(meas["policy"]["left"], meas["policy"]["right"]) > side else
                   f"The policy stays within the generous bound ({meas['policy']['left']:.0f} / "
                   f"{meas['policy']['right']:.0f} N s), "
                   + ("past the ankle strategy's" if max(meas["policy"]["left"], meas["policy"]["right"]) > ankle
                      else f"and within the ankle strategy's {ankle:.0f} N s too")
                   + ": "
                   + side_push_sentence(capb.get("policy_side_push_gait") or []))
                + f" Fore and aft, two steps allow "
                f"{lim['forward']['2']:.0f} / {lim['backward']['2']:.0f} N s (force forward / backward): 210 N s is a matter of "
                "training there, not of the body (chapter II, `data/results/capturability.json`).")
    if t2 and old:
        pm = {a: t2["paper_model"][a]["total"] for a in ("x", "z")}
        text.append(
            f"* **Table II.** Decoded with the paper's closed-loop model ($x_f$ from the step optimiser, $t_f$ its only "
            f"parameter, predicted by Fig. 9's law fitted on the other folds), cross-validated X "
            f"{pm['x']['cross_validated']['mean']:.2f} and Z {pm['z']['cross_validated']['mean']:.2f} (the paper: "
            f"{t2['paper']['x']['total']:.2f} / {t2['paper']['z']['total']:.2f}; `table_ii.json`, chapter III-B). "
            f"The old fit reported X {old['ours']['total']['X']:.2f} and Z {old['ours']['total']['Z']:.2f} "
            "(`table_ii_a0_fitted.json`): its start acceleration was fitted to each held-out trial and its $x_f$ was "
            "that trial's own recorded rest, so its \"cross-validation\" read the trial it scored; it is kept as the "
            "documented negative. Trials within the policy's unpushed sway are left out of both.")
        if zg:
            nums = {k: {q: float("nan") if v is None else v for q, v in row.items()} for k, row in zg["summary"].items()}
            pz, px, cz = nums["policy_Z"], nums["policy_X"], nums.get("engineered controller_Z")
            r_share, r_td = pz["corr(share, R^2)"], pz["corr(touchdowns, R^2)"]
            verdict = ("so the steps are not what one plan misses, the fast motion is" if r_share < -0.2 and abs(r_td) < 0.2
                       else "so neither alone explains the gap")
            text.append(
                f"* **Why Z fits worse.** The policy's CoM height holds {100 * pz['median share > 2 Hz']:.0f} % of its power above "
                f"2 Hz (median trial; its x: {100 * px['median share > 2 Hz']:.0f} %"
                + (f", the engineered controller's height: {100 * cz['median share > 2 Hz']:.0f} %" if cz else "")
                + f"), faster than any plan of eq. (5); its joint targets hold {100 * pz['actions: median share > 2 Hz']:.0f} %. "
                f"A trial's Z R^2 correlates r = {r_share:+.2f} with that share and r = {r_td:+.2f} with its number of touchdowns, "
                f"{verdict}"
                + (f"; trials with a hop (both feet off, {100 * pz['trials with a hop']:.0f} % of them) reach Z "
                   f"{pz['CV R^2, trials with a hop']:.2f}, the others {pz['CV R^2, trials without']:.2f}"
                   if "CV R^2, trials with a hop" in pz and pz["trials with a hop"] > 0 else "")
                + " (chapter III-B, `data/results/z_gait.json`).")
    rise = load("data/runs/r/decode_2000_table_ii.json")
    rise_ev = load("data/runs/r/evaluation.json")
    if rise and rise_ev and old:
        rt = rise["table"]
        rise_h = float((load("data/runs/r/train_state.json") or {}).get("wall_s", float("nan"))) / 3600
        rise_k = float(((load("data/runs/r/provenance.json") or {}).get("params", {}).get("reward") or {}).get("k_rise", float("nan")))
        text.append(
            f"* **What raised Z.** Charging a rising CoM, `k_rise max(v_z, 0)^2` per policy step (not in the paper), "
            f"trained {rise_h:.1f} h from the study-environment policy then shipped with `k_rise` {rise_k:g} (run r), reaches "
            f"X {rt['x']['total']:.2f} and Z {rt['z']['total']:.2f} on its own 2000 pushes (the old fit). It withstands {runs_line(resolve('data/runs/r')).split(' ', 1)[1]}, so it is not shipped "
            "(`data/runs/r/`, chapter III-B)."
            + "".join(f" {txt}" for txt in [_lever_line()] if txt))
    if tsne:
        pur = tsne["neighbour_purity_k10"]
        text.append(
            f"* **t-SNE.** The silhouette of the labels in the embedding is {tsne['silhouette_embedding']:.2f} "
            f"({tsne['silhouette_activations']:.2f} in the 175-dimensional activations), yet the strategies keep to regions of "
            "their own: of the 10 nearest points (from other trials) of a time step labelled "
            + ", ".join(f"{k} {100 * v['purity']:.0f} % share its label against {100 * v['frequency']:.0f} % by chance"
                        for k, v in pur.items())
            + " (`data/results/tsne.json`). t-SNE draws long, curved regions, which the silhouette scores poorly.")
    return "\n".join(text)


def table_iv(policy_dir="data/policy", wbc_eval="data/results/wbc_eval.json") -> str:
    """The paper's Table IV (control paradigms) as Markdown, with this study's column; its robustness
    and emergence-time cells read from the evaluation files."""
    from ..paths import relative
    from .readme import compare_max_impulse

    ev4 = load(resolve(policy_dir) / "evaluation.json")
    wbc4 = load(resolve(wbc_eval))
    chain4 = protocol_summary(resolve(policy_dir))
    hours4, n_runs4 = chain4["total_training_h"], len(chain4["chain"])  # its whole chain of runs
    pd4 = {d: v["pd_baseline"] for d, v in ev4["max_impulse_ns"].items()}
    robustness = ("the engineered controller withstands " + compare_max_impulse(wbc4["max_impulse_ns"], pd4, "the PD baseline")
                  + f" (`{relative(resolve(wbc_eval))}`, `{relative(resolve(policy_dir) / 'evaluation.json')}`)")
    emergence = (f"the shipped policy trained {hours4:.2f} h on one CPU core"
                 + (f", counting the {n_runs4 - 1} runs it descends from" if n_runs4 > 1 else "")
                 + f" (`{relative(resolve(policy_dir) / 'provenance.json')}`, each run's `init_from`)")
    rows = [  # attribute: Control, DRL, Humans, Control + DRL, Control + Human, this study
        ("Optimality", "optimal", "sub-optimal", "near-optimal", "optimal", "optimal", "the MJMPC is optimal for its model"),
        ("Robustness", "high", "low", "high", "high", "high", robustness),
        ("Behaviour emergence time", "weeks", "weeks", "months", "weeks", "weeks", emergence),
        ("Generalisability", "high", "high", "low", "high", "low", "the same fitting code runs on robot and human data"),
        ("Data collection time", "n/a", "low", "high", "low", "high", "2000 robot trials take minutes; no human data are public"),
        ("Prior knowledge required", "high", "low", "high", "low", "high", "a reward and a curriculum; no gait model"),
        ("Safety / accountability", "high", "low", "high", "high", "high",
         "the deployed controller is a QP with explicit constraints"),
    ]
    head = ("attribute", "Control", "DRL", "Humans", "Control + DRL", "Control + Human", "this study")
    return "\n".join(["| " + " | ".join(head) + " |", "|" + "---|" * len(head)] + ["| " + " | ".join(r) + " |" for r in rows])
