"""The errors the library raises on purpose, under one base class :class:`VpushError`.

Each subclass also subclasses the builtin it replaces, so that code written against the builtin
(``except ValueError``, ``pytest.raises(FileNotFoundError)``) keeps working.
"""

from __future__ import annotations

__all__ = ["VpushError", "ParameterError", "MissingInputError", "RobotDescriptionNotFound", "ResumeMismatchError",
           "DecodingError", "MJMPCInfeasible", "WBCInfeasible", "StepInfeasible", "RecordingError", "InputError",
           "OutputExistsError", "EmptyResultError"]


class VpushError(Exception):
    """Base class of the errors vpush raises on purpose."""


class ParameterError(VpushError, ValueError):
    """A parameter value is out of range or of the wrong kind (the configuration dataclasses'
    validation: ``TrainConfig``, ``EnvConfig``, ``RewardConfig``, ``CollectConfig``, ``DecoderParams``)."""


class MissingInputError(VpushError, FileNotFoundError):
    """An input file is missing (a chapter's result, a policy's model, a trial folder, a checkpoint to
    resume); the message names the file and, where one does, the command that makes it."""


class RobotDescriptionNotFound(VpushError, FileNotFoundError):
    """No NASA Valkyrie description was found (``$VPUSH_VALKYRIE_DIR``, the ``path`` argument,
    ``robot_descriptions``); the message names the ways to supply it."""


class ResumeMismatchError(VpushError, ValueError):
    """``vpush train --resume`` refused: the checkpoint was made with other settings that define the
    task (:data:`vpush_lib.learning.trpo.RESUME_FIXED`) or another number of environments."""


class DecodingError(VpushError, ValueError):
    """A trial set the decoder cannot decode: no surviving trial long enough, too few trials above the
    noise floor for the folds (the message says how many)."""


class MJMPCInfeasible(VpushError, ValueError):
    """No trajectory of eq. (5) satisfies the bounds; the message names the bound and the state."""


class WBCInfeasible(VpushError, RuntimeError):
    """The whole-body QP (eqs. (6)-(7)) had no solution; the message says which solver flag."""


class StepInfeasible(VpushError, RuntimeError):
    """The step optimiser's QP (:mod:`vpush_lib.decoding.step_optimizer`) had no solution; the message
    gives the solver flag and the DCM."""


class RecordingError(VpushError, ValueError):
    """A recording that cannot be read; the message names the file and what is wrong."""


class InputError(VpushError, ValueError):
    """A record or table the library reads is malformed (a ``run.json`` that is not a JSON object or
    lacks a key, a registry with a parent that names no run); the message names the file."""


class OutputExistsError(VpushError, FileExistsError):
    """A write that must not overwrite found its target already there; the message names it."""


class EmptyResultError(VpushError, RuntimeError):
    """A run produced nothing to write (no episode met the condition); nothing was written, and the
    message says which condition and which settings."""
