"""One reader for every settings file: types and limits checked, errors naming file and key."""

from __future__ import annotations

from dataclasses import replace

import pytest
from levelset_helpers import ellipse_scene

from humantrack import settings
from humantrack.config import TrackConfig, load_config, parse_override
from humantrack.errors import ConfigError, InputError
from humantrack.render.studio.config import StudioConfig
from humantrack.silhouette.config import LevelSetConfig, SilhouetteConfig
from humantrack.silhouette.levelset import refine


@pytest.mark.parametrize(
    ("text", "key", "words"),
    [
        ("[levelset]\nband = 0.5\n", "levelset.band", "expected a value >= 1.0, found 0.5"),
        ("[levelset]\niterations = 2.5\n", "levelset.iterations", "expected an integer"),
        ("[levelset]\nenergy = 'yezzi'\n", "levelset.energy", "expected one of"),
        ("[shadow]\nomega = 0.99\n", "shadow.omega", "epsilon = 0.95"),
        ("[shadow]\nomega = 1.5\n", "shadow.omega", r"in \[0.0, 1.0\], found 1.5"),
        ("[shadow]\ntau_h = 'wide'\n", "shadow.tau_h", "expected a number, found 'wide'"),
        ("[background]\nmin_variance = 0\n", "background.min_variance", "> 0.0"),
        (
            "[background]\nlog10_delta_baseline = [80, nan]\n",
            "background.log10_delta_baseline",
            "finite",
        ),
        ("[cleanup]\nmin_area = -1\n", "cleanup.min_area", ">= 0"),
        ("cleanup = 3\n", "cleanup", "expected a table"),
    ],
)
def test_a_bad_value_in_a_silhouette_file_names_the_file_and_the_key(tmp_path, text, key, words):
    path = tmp_path / "sil.toml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=words) as info:
        SilhouetteConfig.read(path)
    assert info.value.path == path and info.value.field == key
    assert f"file {path}, field '{key}'" in str(info.value)


@pytest.mark.parametrize(
    ("text", "key", "words"),
    [
        ("[sensor]\nquality = 101\n", "sensor.quality", r"in \[0, 100\], found 101"),
        ("[sensor]\ngamma = 0.0\n", "sensor.gamma", "> 0.0"),
        ("[sensor]\ncodec = 4\n", "sensor.codec", "expected a string"),
        ("[room]\nhalf_extent_mm = [4000.0]\n", "room.half_extent_mm", "a list of 2 numbers"),
        ("[light]\nkey = [1.0, 'x', 1.0]\n", "light.key", "a list of 3 numbers"),
        ("[light]\nsamples = 0\n", "light.samples", ">= 1"),
        ("[person]\nshirt = [0.5, 0.5, 1.5]\n", "person.shirt", "found 1.5"),
        ("plates = -1\n", "plates", ">= 0"),
    ],
)
def test_a_bad_value_in_a_studio_file_names_the_file_and_the_key(tmp_path, text, key, words):
    path = tmp_path / "studio.toml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=words) as info:
        StudioConfig.read(path)
    assert info.value.path == path and info.value.field == key


def test_studio_and_silhouette_files_convert_types(tmp_path):
    path = tmp_path / "studio.toml"
    path.write_text("[light]\nradius_mm = 0\nkey = [1, 1, 1]\n")
    light = StudioConfig.read(path).light
    assert light.radius_mm == 0.0 and isinstance(light.radius_mm, float)
    assert light.key == (1.0, 1.0, 1.0) and all(isinstance(v, float) for v in light.key)
    path.write_text("[background]\nlog10_delta_baseline = 40\n")
    assert SilhouetteConfig.read(path).background.log10_delta_baseline == 40.0


def test_missing_and_unparsable_files_are_config_errors(tmp_path):
    with pytest.raises(ConfigError, match="config file not found"):
        StudioConfig.read(tmp_path / "none.toml")
    (tmp_path / "bad.toml").write_text("[levelset\n")
    with pytest.raises(ConfigError, match="cannot parse as TOML"):
        SilhouetteConfig.read(tmp_path / "bad.toml")


def test_the_track_config_accepts_the_band_the_level_set_needs():
    """``silhouette.levelset.band`` and :func:`refine` refuse the same values: below 1."""
    image, truth = ellipse_scene()
    config = load_config(None, [parse_override("silhouette.levelset.band=1.0")])
    refine(image, truth, replace(config.silhouette.levelset, iterations=2))
    for band in (0.5, 0.99):
        with pytest.raises(ConfigError, match=r"'silhouette.levelset.band': expected a value >= 1"):
            load_config(None, [parse_override(f"silhouette.levelset.band={band}")])
        with pytest.raises(InputError) as info:
            refine(image, truth, LevelSetConfig(band=band))
        assert info.value.field == "levelset.band"


def test_the_defaults_keep_their_own_limits():
    for config in (TrackConfig(), SilhouetteConfig(), StudioConfig()):
        settings.check(config)


def test_a_limit_naming_another_field_is_checked_when_either_changes():
    base = SilhouetteConfig()
    with pytest.raises(ConfigError) as info:
        settings.build(SilhouetteConfig, {"shadow": {"epsilon": 0.4}}, base=base)
    assert info.value.field == "shadow.omega"  # omega = 0.5 is now above epsilon
    both = settings.build(SilhouetteConfig, {"shadow": {"epsilon": 0.4, "omega": 0.3}})
    assert (both.shadow.omega, both.shadow.epsilon) == (0.3, 0.4)


def test_validators_in_post_init_are_named_by_dotted_key(tmp_path):
    """APFConfig raises InputError(field="layers"): the reader names the file and the key."""
    path = tmp_path / "c.toml"
    path.write_text("[tracker.apf]\nlayers = 0\n")
    with pytest.raises(ConfigError, match="expected layers >= 1") as info:
        load_config(path)
    assert info.value.field == "tracker.apf.layers" and info.value.path == path


def test_check_accepts_numpy_scalars_and_names_the_prefix():
    import numpy as np

    settings.check(replace(LevelSetConfig(), iterations=np.int64(4), alpha=np.float32(0.5)))
    with pytest.raises(ConfigError) as info:
        settings.check(SilhouetteConfig(levelset=LevelSetConfig(radius=True)), prefix="sil")
    assert info.value.field == "sil.levelset.radius"
