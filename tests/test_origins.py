"""vpush_lib.origins: every configuration field names where its value comes from, once."""

from dataclasses import dataclass, fields

import pytest

from vpush_lib.errors import ParameterError
from vpush_lib.origins import ORIGINS, by_origin, origin_of, origins


def _classes():
    from vpush_lib.control.controller import ControllerParams
    from vpush_lib.decode import DecodeConfig
    from vpush_lib.decoding.params import DecoderParams
    from vpush_lib.envs.config import EnvConfig
    from vpush_lib.envs.lab import LabConfig
    from vpush_lib.envs.rewards import RewardConfig
    from vpush_lib.learning.trpo import TrainConfig
    from vpush_lib.report.book_settings import Settings
    from vpush_lib.settings import RunScale
    from vpush_lib.sim.pushes import RandomPushSchedule
    from vpush_lib.trials.rollouts import CollectConfig

    return (EnvConfig, RewardConfig, RandomPushSchedule, TrainConfig, LabConfig, RunScale, DecoderParams,
            ControllerParams, CollectConfig, DecodeConfig, Settings)


@pytest.mark.parametrize("cls", _classes(), ids=lambda c: c.__name__)
def test_every_field_of_each_configuration_has_one_origin(cls):
    groups = by_origin(cls)
    assert set(groups) == set(ORIGINS)
    named = [n for names in groups.values() for n in names]
    assert sorted(named) == sorted(f.name for f in fields(cls))  # each field once
    assert all(f.metadata["origin"] in ORIGINS for f in fields(cls))


def test_the_origins_set_apart_the_papers_values_and_the_studys_additions():
    """A few rows read from the paper and the lab protocol: the PD and policy rates and the 10 Hz
    filter are the paper's, the still-feet term and the curriculum the study's additions, the seed
    the run's, the lab preset's gains the lab's."""
    env, reward, pushes, train, lab = _classes()[:5]
    assert [origin_of(env, n) for n in ("sim_hz", "policy_hz", "filter_hz")] == ["paper"] * 3
    assert origin_of(reward, "w_feet") == origin_of(train, "start_impulse_ns") == "addition"
    assert origin_of(train, "seed") == "run" and origin_of(lab, "kp") == "lab" and origin_of(train, "gae_lambda") == "lab"


def test_a_field_without_an_origin_or_an_unknown_one_fails_at_the_class():
    @dataclass
    class Two:
        a: float = 1.0
        b: float = 2.0

    with pytest.raises(ParameterError, match=r"without an origin: \['b'\]"):
        origins(paper=("a",))(Two)
    with pytest.raises(ParameterError, match=r"named twice: \['a'\]"):
        origins(paper=("a", "b"), study=("a",))(Two)
    with pytest.raises(ParameterError, match="unknown origin"):
        origins(folklore=("a", "b"))
    with pytest.raises(ParameterError, match="no field 'c'"):
        origin_of(origins(paper=("a", "b"))(Two), "c")


def test_the_protocol_chapter_tables_every_field_by_origin():
    from vpush_lib.report.protocol import configuration_origins

    table = configuration_origins()
    counted = table.groupby("configuration")["fields"].sum().to_dict()
    assert counted == {c.__name__: len(fields(c)) for c in _classes() if c.__name__ != "DecodeConfig"}  # the CLI's
    assert set(table["origin"]) <= set(ORIGINS)
