"""Named studio variations: each builds, differs from the default, and its rig sees the area."""

from __future__ import annotations

import numpy as np
import pytest

from humantrack.camera.rig import DESIGN_VOLUME_MM
from humantrack.errors import InputError
from humantrack.render.studio.config import StudioConfig
from humantrack.render.studio.variations import RIGS, rig_cameras, variation, variation_names


def test_every_variation_builds_and_only_default_is_the_default():
    names = variation_names()
    assert names[0] == "default" and len(set(names)) == len(names)
    for name in names:
        v = variation(name)
        assert v.name == name and v.rig in RIGS and v.description
        same = v.studio == StudioConfig() and v.rig == "humaneva-4"
        assert same == (name == "default"), name
        # Every variation round-trips through the studio's TOML dictionary.
        assert StudioConfig.from_dict(v.studio.to_dict()) == v.studio


@pytest.mark.parametrize(("rig", "n"), [("humaneva-4", 4), ("ring-3", 3), ("humaneva-6", 6)])
def test_rigs_see_the_capture_volume(rig, n):
    cams = rig_cameras(rig)
    assert len(cams) == n and len({c.name for c in cams}) == n
    (x0, x1), (y0, y1), (z0, z1) = DESIGN_VOLUME_MM
    corners = np.array([[x, y, z] for x in (x0, x1) for y in (y0, y1) for z in (z0, z1)])
    for cam in cams:
        assert cam.size[0] % 2 == 0 and cam.size[1] % 2 == 0  # video needs even sizes
        uv, depth = cam.project(corners, return_depth=True)
        assert (depth > 0).all()
        assert cam.in_image(uv).all(), cam.name


def test_unknown_names_are_input_errors():
    with pytest.raises(InputError, match="studio variation"):
        variation("moonlight")
    with pytest.raises(InputError, match="rig"):
        rig_cameras("ring-5")
