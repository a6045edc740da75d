"""vpush_lib.errors: every error the library raises on purpose is a VpushError and still the builtin
it replaced; one real call raises each."""

import pytest

from vpush_lib import errors
from vpush_lib.decoding.decoder import DecoderParams
from vpush_lib.envs.config import EnvConfig
from vpush_lib.learning import trpo
from vpush_lib.paths import MissingInputError as FromPaths
from vpush_lib.paths import load_result
from vpush_lib.sim import robot
from vpush_lib.trials.rollouts import CollectConfig

BUILTIN = {
    errors.ParameterError: ValueError,
    errors.MissingInputError: FileNotFoundError,
    errors.RobotDescriptionNotFound: FileNotFoundError,
    errors.ResumeMismatchError: ValueError,
    errors.DecodingError: ValueError,
    errors.MJMPCInfeasible: ValueError,
    errors.WBCInfeasible: RuntimeError,
    errors.RecordingError: ValueError,
    errors.InputError: ValueError,
    errors.StepInfeasible: RuntimeError,
    errors.OutputExistsError: FileExistsError,
    errors.EmptyResultError: RuntimeError,
}

#: Builtin exceptions the library may still raise: the abstract method's, and the lazy module
#: attribute lookup's (PEP 562 requires AttributeError).
BUILTIN_ALLOWED = {"NotImplementedError": {"learning/policies.py"}, "AttributeError": {"_lazy.py"}}


@pytest.mark.parametrize("cls", sorted(BUILTIN, key=lambda c: c.__name__))
def test_each_error_is_a_vpush_error_and_its_builtin(cls):
    assert issubclass(cls, errors.VpushError) and issubclass(cls, BUILTIN[cls])


def test_public_names():
    import vpush_lib

    assert set(errors.__all__) == {"VpushError", *(c.__name__ for c in BUILTIN)}
    assert all(getattr(vpush_lib, n) is getattr(errors, n) for n in errors.__all__)
    assert FromPaths is errors.MissingInputError and robot.ValkyrieNotFoundError is errors.RobotDescriptionNotFound
    from vpush_lib.control import wbc
    from vpush_lib.decoding import mjmpc
    from vpush_lib.human import loaders

    # the modules that raise them name the one class of errors.py
    assert (mjmpc.MJMPCInfeasible, wbc.WBCInfeasible, loaders.RecordingError) == (
        errors.MJMPCInfeasible, errors.WBCInfeasible, errors.RecordingError)


@pytest.mark.parametrize("make", [lambda: trpo.TrainConfig(timesteps=0).validate(),
                                  lambda: EnvConfig(sim_hz=-1).validate(),
                                  lambda: CollectConfig(n_trials=0).validate(),
                                  lambda: DecoderParams(x_start="nowhere")],
                         ids=["TrainConfig", "EnvConfig", "CollectConfig", "DecoderParams"])
def test_config_validation_raises_parameter_error(make):
    with pytest.raises(errors.ParameterError):
        make()
    with pytest.raises(ValueError):  # what callers caught before
        make()


def test_missing_result_file_raises_missing_input_error(tmp_path):
    with pytest.raises(errors.MissingInputError, match="nothing_here.json"):
        load_result(tmp_path / "nothing_here.json")


def test_missing_robot_description_raises_robot_description_not_found(tmp_path):
    with pytest.raises(errors.RobotDescriptionNotFound, match="path argument"):
        robot.find_valkyrie_dir(tmp_path)


def test_resume_with_other_settings_raises_resume_mismatch(tmp_path):
    import json

    cfg = trpo.TrainConfig()
    (tmp_path / trpo.PROV_FILE).write_text(json.dumps({"params": {"gamma": cfg.gamma + 0.001}}))
    with pytest.raises(errors.ResumeMismatchError, match="gamma"):
        trpo.check_resume_config(cfg, tmp_path)


def test_infeasible_mjmpc_raises_mjmpc_infeasible():
    from vpush_lib.decoding import mjmpc

    with pytest.raises(errors.MJMPCInfeasible):  # 1 m to go in 0.2 s at 0.1 m/s at most
        mjmpc.solve([0.0, 0.0, 0.0], 1.0, 0.2, 0.02, mjmpc.Bounds(v=(-0.1, 0.1)))


def test_nothing_to_decode_raises_decoding_error():
    import pandas as pd

    from vpush_lib.decoding import decoder
    from vpush_lib.trials.rollouts import SCHEMA

    with pytest.raises(errors.DecodingError, match="no surviving trial"):
        decoder.decode_frame(pd.DataFrame(columns=SCHEMA))


def test_unreadable_recording_raises_recording_error(tmp_path):
    from vpush_lib.human import loaders

    (tmp_path / "bad.csv").write_text("a,b\n1,2\n")
    with pytest.raises(errors.RecordingError, match="bad.csv"):
        loaders.read_table(tmp_path / "bad.csv")


def test_a_malformed_run_record_raises_input_error(tmp_path):
    from vpush_lib.learning import registry

    (tmp_path / "run.json").write_text("[1, 2]")
    with pytest.raises(errors.InputError, match="run.json"):
        registry.read_run(tmp_path / "run.json")


def test_the_library_raises_no_bare_builtin():
    """Every ``raise`` of an exception class in vpush_lib names a VpushError (or a re-raise), except
    :data:`BUILTIN_ALLOWED`: an AST scan, so that a new ``raise ValueError(...)`` fails here."""
    import ast
    import builtins
    from pathlib import Path

    import vpush_lib

    root = Path(vpush_lib.__file__).parent
    bare = []
    for path in sorted(root.rglob("*.py")):
        rel = path.relative_to(root).as_posix()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Raise) and node.exc is not None:
                exc = node.exc.func if isinstance(node.exc, ast.Call) else node.exc
                name = exc.id if isinstance(exc, ast.Name) else None
                if name and isinstance(getattr(builtins, name, None), type) and issubclass(getattr(builtins, name), BaseException):
                    if rel not in BUILTIN_ALLOWED.get(name, ()):
                        bare.append(f"{rel}:{node.lineno} raise {name}")
    assert not bare, f"raise a vpush_lib.errors class instead: {bare}"
