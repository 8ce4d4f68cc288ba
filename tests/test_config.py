"""Config validation: every numeric field against its bounds table, types, nested configs, paths."""

from __future__ import annotations

import re
from dataclasses import fields
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from quadtrot_env.config import (
    FIELD_BOUNDS,
    RANDOMIZATION_BOUNDS,
    REWARD_SCALE_BOUND,
    DomainRandomization,
    QuadTrotConfig,
    RewardScales,
)

DEFAULTS = QuadTrotConfig()
VALID = {f.name: getattr(DEFAULTS, f.name) for f in fields(QuadTrotConfig)} | {
    "forward_speed": 0.25,
    "push_force_min": 0.0,
}


def _outside(bound) -> list[float]:
    return [bound.high + max(abs(bound.high), 1.0), bound.low - max(abs(bound.low), 1.0), float("nan"), float("inf")]


def _message(name: str, value, bound) -> str:
    return rf"{re.escape(name)} must be .*{re.escape(bound.interval)}; got {re.escape(repr(value))}"


def test_every_numeric_field_has_a_bound():
    numeric = {f.name for f in fields(QuadTrotConfig) if f.type in ("int", "float", "float | None")}
    assert numeric == set(FIELD_BOUNDS)


@pytest.mark.parametrize("name", sorted(FIELD_BOUNDS))
def test_each_field_rejects_out_of_range_bools_and_strings_naming_field_value_and_range(name):
    bound = FIELD_BOUNDS[name]
    nullable = name in QuadTrotConfig._NULLABLE  # None means "not given" there
    for value in [*_outside(bound), True, str(VALID[name]), "0.2" if nullable else None]:
        with pytest.raises(ValueError, match=_message(name, value, bound)):
            QuadTrotConfig(**{name: value})


@pytest.mark.parametrize("name", sorted(FIELD_BOUNDS))
def test_each_field_accepts_numpy_scalars_and_stores_plain_numbers(name):
    value = VALID[name]
    cfg = QuadTrotConfig(**{name: np.int64(value) if isinstance(value, int) else np.float64(value)})
    assert type(getattr(cfg, name)) is type(value) and getattr(cfg, name) == value
    if isinstance(value, float):
        assert getattr(QuadTrotConfig(**{name: np.float32(value)}), name) == pytest.approx(value, rel=1e-6)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"imu_latency": 100}, r"imu_latency must be a finite number in \[0, 0.1\] s; got 100"),
        ({"episode_duration": 1e7}, r"episode_duration must be a finite number in \(0, 3600\] s"),
        ({"push_interval": 1e-9, "push_duration": 1e-10}, r"push_interval must be at least one control step"),
        ({"frame_skip": True}, r"frame_skip must be an integer in \[1, 50\]; got True"),
        ({"frame_skip": 5.0}, r"frame_skip must be an integer"),
        ({"forward_speed": "0.2"}, r"forward_speed must be a finite number in \[-0.5, 1\] m/s; got '0.2'"),
        ({"max_tilt": "30"}, r"max_tilt must be a finite number in \(0, 90\) deg; got '30'"),
        ({"reward_scales": {"attitude": float("nan")}}, r"reward_scales.attitude must be .*; got nan"),
        ({"reward_scales": {"alive": float("inf")}}, r"reward_scales.alive"),
        ({"friction": (0.5, "0.6")}, r"friction\[1\] must be"),
        ({"friction": (0.6, 0.5)}, r"friction must have low <= high"),
        ({"friction": 0.5}, r"friction must be a \(low, high\) pair"),
        ({"randomization": {"imu_latency": (0.0, 1.0)}}, r"randomization.imu_latency\[1\] must be .*\[0, 0.1\] s"),
        ({"domain_randomization": "yes"}, r"domain_randomization must be True or False"),
        ({"scenario": 3}, r"unknown scenario 3"),
        ({"xml_file": 3}, r"xml_file must be a path"),
        ({"min_height": 0.9, "max_height": 0.5}, r"min_height < max_height"),
    ],
)
def test_bad_values_raise_clear_errors_at_make_time(kwargs, match):
    with pytest.raises(ValueError, match=match):
        gym.make("QuadTrot-v0", **kwargs)


def test_numpy_scalars_work_through_make():
    env = gym.make("QuadTrot-v0", frame_skip=np.int64(4), forward_speed=np.float32(0.3), domain_randomization=np.True_)
    cfg = env.unwrapped.config
    assert cfg.frame_skip == 4 and type(cfg.frame_skip) is int and cfg.domain_randomization is True
    assert env.unwrapped.dt == pytest.approx(0.008)


@pytest.mark.parametrize("name", [f.name for f in fields(RewardScales)])
def test_reward_scales_are_bounded(name):
    for value in _outside(REWARD_SCALE_BOUND):
        with pytest.raises(ValueError, match=_message(f"reward_scales.{name}", value, REWARD_SCALE_BOUND)):
            RewardScales(**{name: value})
    assert getattr(RewardScales(**{name: np.float32(2.0)}), name) == 2.0


@pytest.mark.parametrize("name", sorted(RANDOMIZATION_BOUNDS))
def test_randomization_ranges_are_bounded_and_may_be_off(name):
    bound = RANDOMIZATION_BOUNDS[name]
    for high in _outside(bound)[::2]:
        with pytest.raises(ValueError, match=rf"randomization.{name}\[1\] must be"):
            DomainRandomization(**{name: (bound.high / 2, high)})
    with pytest.raises(ValueError, match=rf"randomization.{name} must have low <= high"):
        DomainRandomization(**{name: (bound.high / 2, bound.high / 4)})
    assert getattr(DomainRandomization(**{name: None}), name) is None
    assert getattr(DomainRandomization(**{name: [np.float32(bound.high / 4), bound.high / 2]}), name) == pytest.approx(
        (bound.high / 4, bound.high / 2)
    )


def test_a_relative_xml_file_resolves_against_the_current_directory(tmp_path, monkeypatch):
    import shutil

    from quadtrot_env.model import assets_dir

    for name in ("scene.xml", "anymal_c.xml"):
        shutil.copy(assets_dir() / name, tmp_path / name)
    monkeypatch.chdir(tmp_path)
    env = gym.make("QuadTrot-v0", xml_file="scene.xml")  # not looked up inside gymnasium's package
    assert Path(env.unwrapped.config.xml_file) == (tmp_path / "scene.xml").resolve()
    assert np.isfinite(env.reset(seed=0)[0]).all()
