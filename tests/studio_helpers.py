"""Shared by the studio tests: the bundled clips placed and turned into capsules exactly as
synth does (cached per loader), and their ground-truth markers."""

from __future__ import annotations

from humantrack.datasets import cmu_clip_paths
from humantrack.io.acclaim import load_cmu_clip
from humantrack.io.placement import place_in_capture_area
from humantrack.io.retarget import cmu_targets, estimate_stature
from humantrack.render.studio import StudioConfig
from humantrack.render.studio.person import person_capsules


def clip_loader():
    """``get(name) -> (mocap, capsules, materials)``, placed and built exactly as synth does;
    each loader keeps its own cache (one per test module, through its ``clip_data`` fixture)."""
    cache: dict[str, tuple] = {}

    def get(name: str):
        if name not in cache:
            mocap = place_in_capture_area(load_cmu_clip(*cmu_clip_paths(name)))
            radius_scale = StudioConfig().person.radius_scale
            caps, mats = person_capsules(mocap, estimate_stature(mocap), radius_scale)
            cache[name] = (mocap, caps, mats)
        return cache[name]

    return get


def truth_markers(mocap):
    """The ground-truth markers: ``retarget(mocap).markers`` is ``cmu_targets(mocap)[0]``
    (retarget returns its targets); the fit itself is not needed here and costs seconds.
    test_joints_csv_holds_the_mocap_markers ties these to groundtruth/joints.csv."""
    return cmu_targets(mocap)[0]
