"""The track configuration: documented defaults generated from the dataclasses, round trips,
precedence, and one clear error per bad key or value."""

from __future__ import annotations

import tomllib

import pytest

from humantrack.cli import main
from humantrack.config import (
    ConfigError,
    TrackConfig,
    config_to_toml,
    default_toml,
    load_config,
    parse_override,
    resolve,
    undocumented_fields,
)


def test_every_setting_is_documented_in_the_defaults():
    assert undocumented_fields() == []
    text = default_toml()
    data = tomllib.loads(text)
    assert set(data) == {"run", "tracker", "silhouette", "output", "subject", "region"}
    assert data["tracker"]["apf"]["particles"] == 200
    assert "# Particles per layer N (paper: 200)." in text


def test_defaults_read_back_as_the_defaults(tmp_path):
    path = tmp_path / "defaults.toml"
    path.write_text(default_toml())
    assert load_config(path) == resolve(TrackConfig())


def test_resolved_config_round_trips(tmp_path):
    config = load_config(None, [parse_override("tracker.apf.layers=3"), {"run": {"seed": 5}}])
    path = tmp_path / "c.toml"
    path.write_text(config_to_toml(config))
    assert load_config(path) == config


def test_overrides_beat_the_file(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text("[tracker.apf]\nparticles = 50\nlayers = 3\n[run]\nseed = 1\n")
    config = load_config(path, [parse_override("tracker.apf.particles=70")])
    assert config.tracker.apf.particles == 70 and config.tracker.apf.layers == 3
    assert config.run.seed == 1


def test_errors_name_the_file_and_the_key(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text("[silhouette.levelset]\nenergy = 'magic'\n")
    with pytest.raises(ConfigError, match=r"c.toml, field 'silhouette.levelset.energy'"):
        load_config(path)
    path.write_text("[tracker]\nsigma = [1.0, 2.0]\n")
    with pytest.raises(ConfigError, match=r"'tracker.sigma': expected 32 values"):
        load_config(path)
    path.write_text("[trackr]\nscale = 2\n")
    with pytest.raises(ConfigError, match=r"field 'trackr': unknown setting"):
        load_config(path)
    path.write_text("not toml [")
    with pytest.raises(ConfigError, match="cannot parse as TOML"):
        load_config(path)
    with pytest.raises(ConfigError, match="expected KEY=VALUE"):
        parse_override("tracker.scale")


def test_config_command_prints_the_documented_defaults(capsys, tmp_path):
    assert main(["config"]) == 0
    assert tomllib.loads(capsys.readouterr().out)["run"]["silhouettes"] == "improved"
    assert main(["config", "--out", str(tmp_path / "d.toml")]) == 0
    assert load_config(tmp_path / "d.toml") == resolve(TrackConfig())
