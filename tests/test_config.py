"""Typed config resolution: defaults, then file, then key=value, with clear errors."""
from dataclasses import dataclass, field
from typing import Literal

import pytest

from hops_graph import config as cfgmod
from hops_graph.errors import ConfigError


@dataclass(frozen=True)
class Inner:
    sigma_m: float = 0.05
    count: int = 3
    kernel: Literal["huber", "cauchy"] = "huber"
    keys: tuple[str, ...] = ()


@dataclass(frozen=True)
class Outer:
    inner: Inner = field(default_factory=Inner)
    enabled: bool = True
    gate: float | None = 0.5


def test_file_then_set_override_order(tmp_path):
    f = tmp_path / "c.toml"
    f.write_text('enabled = false\n[inner]\nsigma_m = 0.2\ncount = 7\n')
    cfg = cfgmod.resolve(Outer(), f, ["inner.count=9", "inner.kernel=cauchy", "gate=none"])
    assert cfg.inner.sigma_m == 0.2 and cfg.inner.count == 9 and cfg.inner.kernel == "cauchy"
    assert cfg.enabled is False and cfg.gate is None


def test_tuple_and_bool_coercion():
    cfg = cfgmod.merge(Outer(), cfgmod.parse_set_options(["inner.keys=a,b", "enabled=yes"]))
    assert cfg.inner.keys == ("a", "b") and cfg.enabled is True


@pytest.mark.parametrize("pair, words", [
    ("inner.nope=1", "unknown config key 'inner.nope'"),
    ("inner.count=1.5", "expected an integer"),
    ("inner.kernel=l2", "is not one of"),
    ("enabled=maybe", "expected true or false"),
    ("inner.sigma_m=abc", "expected a number"),
    ("novalue", "key=value"),
])
def test_bad_override_names_the_key(pair, words):
    with pytest.raises(ConfigError, match=words):
        cfgmod.resolve(Outer(), None, [pair])


def test_missing_and_broken_file(tmp_path):
    with pytest.raises(ConfigError, match="missing"):
        cfgmod.resolve(Outer(), tmp_path / "none.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[inner\n")
    with pytest.raises(ConfigError, match="cannot parse"):
        cfgmod.resolve(Outer(), bad)


def test_dump_round_trip(tmp_path):
    cfg = cfgmod.resolve(Outer(), None, ["inner.count=4", "gate=none"])
    text = cfgmod.dump_toml(cfg, tmp_path / "out.toml")
    again = cfgmod.resolve(Outer(), tmp_path / "out.toml")
    assert again == cfg and "count = 4" in text
