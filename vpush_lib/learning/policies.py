"""Black-box policies behind one interface: ``policy(obs) -> action`` plus the actor's activations.

Accepted specifications (:func:`load`):

* a folder with ``model.zip`` + ``vecnormalize.pkl`` (what ``vpush train`` writes), or an SB3 ``.zip``;
* ``"pd"``: the baseline that holds the nominal pose with the PD loop (action 0);
* ``"lab-pd"``: the same on the lab preset (:class:`LabPDHold`);
* ``"module:callable"``: any Python callable mapping the 47-observation to an 11-action.
"""

from __future__ import annotations

import hashlib
import importlib
import json
import os
import pickle
from pathlib import Path
from typing import Any, Callable

import numpy as np

from ..errors import InputError, MissingInputError, ParameterError
from ..provenance import file_sha256

__all__ = ["Policy", "PDHold", "LabPDHold", "CallablePolicy", "SB3Policy", "load", "eval_env_kwargs", "lab_overrides"]


class Policy:
    """A deterministic policy. ``last_activations`` holds the actor's hidden activations of the last
    call (None for policies without a network)."""

    name: str = "policy"
    digest: str = ""
    #: the environment it was trained in (:data:`vpush_lib.learning.trpo.PRESETS`)
    preset: str = "study"
    env_kwargs: dict[str, Any] = {}
    last_activations: np.ndarray | None = None
    n_activations: int = 0

    def __call__(self, obs: np.ndarray) -> np.ndarray:  # pragma: no cover - interface
        raise NotImplementedError


class PDHold(Policy):
    """Hold the nominal pose: action 0, the PD loop alone."""

    name = "pd"
    digest = "pd-hold"

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        return np.zeros(11)


class LabPDHold(Policy):
    """The lab preset's PD hold: the action whose absolute targets are the nominal pose
    (:attr:`vpush_lib.envs.lab.LabPushEnv.hold_action`; the lab's action 0 is mid-range, not the pose)."""

    name = "lab-pd"
    digest = "lab-pd-hold"
    preset = "lab"

    def __init__(self):
        from ..envs.lab import LAB_JOINT_BOUNDS
        from ..sim.robot import nominal_joint_vector

        lo, hi = LAB_JOINT_BOUNDS
        self.action = np.clip(2.0 * (nominal_joint_vector() - lo) / (hi - lo) - 1.0, -1.0, 1.0)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        return self.action.copy()


class CallablePolicy(Policy):
    """Wrap ``module:callable``."""

    def __init__(self, spec: str):
        mod_name, _, attr = spec.partition(":")
        if not mod_name or not attr:
            raise ParameterError(f"policy={spec!r} is not of the form module:callable (allowed: a policy folder, a .zip, 'pd' or module:callable)")
        module = importlib.import_module(mod_name)
        fn = getattr(module, attr, None)
        if fn is None or not callable(fn):
            raise ParameterError(f"policy={spec!r}: module {mod_name} has no callable {attr!r} (allowed: module:callable naming a callable)")
        self.fn: Callable = fn
        self.name = spec
        self.digest = hashlib.sha256(spec.encode()).hexdigest()[:16]

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        a = np.asarray(self.fn(obs), dtype=float).reshape(-1)
        if a.shape != (11,):
            raise ParameterError(f"policy={self.name!r} returned an action of shape {a.shape}: allowed shape (11,)")
        return a


class SB3Policy(Policy):
    """A TRPO/PPO model with its observation normaliser; activations captured by forward hooks on
    every ReLU of the actor's MLP (100 + 50 + 25 = 175 for the study's network)."""

    def __init__(self, model_zip: Path, norm_pkl: Path | None, env_kwargs: dict[str, Any]):
        import torch

        try:
            from sb3_contrib import TRPO

            self.model = TRPO.load(model_zip, device="cpu")
        except Exception as exc:  # noqa: BLE001
            raise InputError(f"policy={str(model_zip)!r} is not a loadable SB3 TRPO model ({type(exc).__name__}: {exc})") from exc
        self.norm = None
        if norm_pkl is not None and norm_pkl.is_file():
            with open(norm_pkl, "rb") as fh:
                self.norm = pickle.load(fh)
        self.name = str(model_zip)
        h = file_sha256(model_zip) + (file_sha256(norm_pkl) if norm_pkl is not None and norm_pkl.is_file() else "")
        self.digest = hashlib.sha256(h.encode()).hexdigest()[:16]
        self.env_kwargs = env_kwargs
        self._acts: list[torch.Tensor] = []
        relus = [m for m in self.model.policy.mlp_extractor.policy_net if isinstance(m, torch.nn.ReLU)]
        for m in relus:
            m.register_forward_hook(lambda _m, _i, out: self._acts.append(out.detach()))
        self.n_activations = sum(layer.out_features for layer in self.model.policy.mlp_extractor.policy_net
                                 if isinstance(layer, torch.nn.Linear))
        torch.set_num_threads(1)

    def normalize(self, obs: np.ndarray) -> np.ndarray:
        if self.norm is None or not getattr(self.norm, "norm_obs", True):  # the lab preset normalises nothing
            return obs
        rms = self.norm.obs_rms
        return np.clip((obs - rms.mean) / np.sqrt(rms.var + self.norm.epsilon), -self.norm.clip_obs,
                       self.norm.clip_obs)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        self._acts.clear()
        action, _ = self.model.predict(self.normalize(np.asarray(obs, dtype=np.float32)), deterministic=True)
        self.last_activations = np.concatenate([a.numpy().reshape(-1) for a in self._acts]) if self._acts else None
        return np.asarray(action, dtype=float)


def load(spec: str | os.PathLike | None) -> Policy:
    """Resolve a policy specification (see the module docstring)."""
    if spec is None or str(spec) == "pd":
        return PDHold()
    if str(spec) == "lab-pd":
        return LabPDHold()
    path = Path(spec)
    if path.is_dir():
        model = path / "model.zip"
        if not model.is_file():
            raise MissingInputError(f"policy folder {path} has no model.zip")
        prov = path / "provenance.json"
        record = json.loads(prov.read_text()) if prov.is_file() else {}
        policy = SB3Policy(model, path / "vecnormalize.pkl", record.get("env_config", {}))
        policy.preset = record.get("params", {}).get("preset", "study")
        return policy
    if path.suffix == ".zip" or path.exists():
        if not path.is_file():
            raise MissingInputError(f"policy file {path} does not exist")
        return SB3Policy(path, path.with_name("vecnormalize.pkl"), {})
    if ":" in str(spec):
        return CallablePolicy(str(spec))
    raise MissingInputError(f"policy {spec!r} is neither a folder, a .zip model, 'pd', nor module:callable")


#: The lab environment's fields that each evaluation sets itself, whatever the policy trained with.
EVALUATION_SETS = ("pushes", "episode_s", "ground_truth")


def lab_overrides(policy: Policy) -> dict[str, Any]:
    """The :class:`~vpush_lib.envs.lab.LabConfig` fields a lab-preset ``policy`` was trained with
    where they differ from the preset's (its run's ``--lab-env``, e.g. ``action_mode="offset"``), less
    :data:`EVALUATION_SETS`: a policy acts in the environment it learned in."""
    return {k: v for k, v in policy.env_kwargs.items() if k not in EVALUATION_SETS}


def eval_env_kwargs(policy: Policy) -> dict[str, Any]:
    """Environment settings for evaluating ``policy``: those it was trained with, ground truth on."""
    kw = {k: v for k, v in policy.env_kwargs.items() if k in ("sense_hz", "filter_hz", "action_scale", "action_filter_hz")}
    kw.setdefault("sense_hz", 100.0)  # the PD baseline and callables ignore the observation rate
    kw["ground_truth"] = True
    return kw
