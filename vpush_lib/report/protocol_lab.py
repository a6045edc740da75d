"""The protocol table's lab-preset column (:func:`lab_preset_values`): the lab preset's value of each
row (:meth:`vpush_lib.learning.presets.LabPreset.protocol_values`), with the rows a training run
changes naming the registry's lab-preset runs that change them (wider pushes, the mixture sampler
and its aim, the stepping terms), each read from the run's ``provenance.json``.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..paths import ROOT

__all__ = ["lab_preset_values"]


def _wider_push_runs(lab_std_n: float, duration_s: float, runs: Path = ROOT / "data" / "runs") -> str:
    """The lab-preset runs of the registry that train on other pushes than the lab's
    (``provenance.json``: ``params.env.push_force_std_n``), as the protocol allows where stepping
    does not emerge (``lab_protocol.md``): ``"; wider, ...: run <id> |N(0, F N)|"``, or ``""``. The lab's
    mean impulse is E|N(0, s)| T = s sqrt(2/pi) T."""
    from ..learning.presets import get_preset

    found = []
    for prov in sorted(runs.glob("*/provenance.json")):
        params = json.loads(prov.read_text()).get("params", {})
        std = (params.get("env") or {}).get("push_force_std_n")
        if std is not None and float(std) != lab_std_n and not get_preset(params.get("preset")).study_environment:
            found.append(f"{prov.parent.name} |N(0, {float(std):g} N)|")
    if not found:
        return ""
    return ("; wider, as lab_protocol.md allows where stepping does not emerge (the lab's pushes, about "
            f"{lab_std_n * np.sqrt(2 / np.pi) * duration_s:.0f} N s on average, taught no step): run " + ", ".join(found))


def lab_preset_values() -> dict[str, str]:
    """The lab preset's value of each protocol row (:meth:`~vpush_lib.learning.presets.LabPreset.protocol_values`),
    its training-push row naming the registry's runs on wider pushes (:func:`_wider_push_runs`)."""
    from ..learning.presets import get_preset

    values = get_preset("lab").protocol_values()
    from ..envs.lab import LabConfig

    c = LabConfig()
    values["training push curriculum"] += _wider_push_runs(c.push_force_std_n, c.push_duration_s) + _mixture_runs()
    values["reward: stepping (lift_penalty, touchdown_bonus)"] += _stepping_runs()
    values["reward: contact (c_foot, c_body)"] += _contact_runs(c.reward.no_contact)
    return values


def _lab_runs(runs: Path = ROOT / "data" / "runs"):
    """``(run id, params.env)`` of each lab-preset run of the registry (``provenance.json``)."""
    from ..learning.presets import get_preset

    for prov in sorted(runs.glob("*/provenance.json")):
        params = json.loads(prov.read_text()).get("params", {})
        if not get_preset(params.get("preset")).study_environment:
            yield prov.parent.name, params.get("env") or {}


def _mixture_runs(runs: Path = ROOT / "data" / "runs") -> str:
    """``"; mixture pushes ...: run <id> small a-b / large c-d N s"`` for the lab-preset runs that train
    on the mixture sampler (half small, half large pushes), or ``""``."""
    found = [f"{rid} {'-'.join(f'{v:g}' for v in env.get('push_small_ns', ()))} / "
             f"{'-'.join(f'{v:g}' for v in env.get('push_large_ns', ()))} N s" + _aim(env)
             for rid, env in _lab_runs(runs) if env.get("push_sampler") == "mixture"]
    return ("; mixture pushes (half small, half large, 3 per episode at the lab's times, uniform directions "
            "unless aimed): run " + ", ".join(found)) if found else ""


def _aim(env: dict) -> str:
    """``", 50 % of the large aimed at -45 to 45 deg"`` for a run whose large pushes are aimed
    (``push_large_aim_share``; the force's heading, 0 deg = forward, a push from behind), or ``""``."""
    share = float(env.get("push_large_aim_share") or 0.0)
    if not share:
        return ""
    lo, hi = env.get("push_large_aim_deg", (-45.0, 45.0))
    return f", {share * 100:g} % of the large aimed at {float(lo):g} to {float(hi):g} deg (0 = force forward)"


def _stepping_runs(runs: Path = ROOT / "data" / "runs") -> str:
    """``"; on in run <id> (lift a per tick, touch-down b)"`` for the lab-preset runs with the stepping terms."""
    found = []
    for rid, env in _lab_runs(runs):
        st = env.get("stepping") or {}
        if st.get("lift_penalty") or st.get("touchdown_bonus"):
            found.append(f"{rid} (lift {float(st.get('lift_penalty', 0.0)):g} per tick, touch-down "
                         f"{float(st.get('touchdown_bonus', 0.0)):g})")
    return ("; on in run " + ", ".join(found)) if found else ""


def _contact_runs(lab_no_contact: float, runs: Path = ROOT / "data" / "runs") -> str:
    """``"; with no foot down c in run <id>"`` for the lab-preset runs whose no-contact cost per PD
    tick (``reward.no_contact``) differs from the lab's ``lab_no_contact``, or ``""``."""
    found = [f"{float(v):g} in run {rid}" for rid, env in _lab_runs(runs)
             if (v := (env.get("reward") or {}).get("no_contact")) is not None and float(v) != lab_no_contact]
    return ("; with no foot down " + ", ".join(found)) if found else ""
