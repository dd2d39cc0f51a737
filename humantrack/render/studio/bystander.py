"""A second, untracked person for the studio: a bundled clip turned and moved to the back of
the room (:class:`~humantrack.render.studio.config.BystanderConfig`)."""

from __future__ import annotations

import numpy as np

from humantrack.datasets import cmu_clip_paths
from humantrack.io.acclaim import MocapPositions, load_cmu_clip
from humantrack.io.placement import place_in_capture_area
from humantrack.io.retarget import estimate_stature
from humantrack.render.studio.config import BystanderConfig
from humantrack.render.studio.person import CAPSULE_GROUPS, person_capsules

__all__ = ["bystander_mocap", "bystander_capsules", "with_bystander"]


def bystander_mocap(config: BystanderConfig) -> MocapPositions:
    """The bystander's joint positions (T, J, 3), mm: their clip placed in the capture area
    (travelling along +x, centred on the origin), turned by ``heading_deg`` about the
    vertical and moved to ``centre_mm``."""
    placed = place_in_capture_area(load_cmu_clip(*cmu_clip_paths(config.clip)))
    a = np.deg2rad(config.heading_deg)
    c, s = np.cos(a), np.sin(a)
    rotation = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    shift = np.array([config.centre_mm[0], config.centre_mm[1], 0.0])
    return MocapPositions(list(placed.names), placed.positions @ rotation.T + shift, placed.rate_hz)


def bystander_capsules(config: BystanderConfig, n_frames: int) -> tuple[np.ndarray, np.ndarray]:
    """The bystander's capsules for ``n_frames`` frames, (n_frames, C, 7) mm, and their
    materials (C,); a clip shorter than ``n_frames`` holds its last pose."""
    mocap = bystander_mocap(config)
    caps, mats = person_capsules(mocap, estimate_stature(mocap), config.radius_scale)
    index = np.minimum(np.arange(n_frames), len(caps) - 1)
    return caps[index], mats


def with_bystander(
    capsules: np.ndarray, materials: np.ndarray, other: np.ndarray, other_materials: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One frame of both people: capsules (C + C', 7), materials (C + C',) and capsule groups
    (2 G, 2), the tracked person's rows first."""
    groups = np.concatenate([CAPSULE_GROUPS, CAPSULE_GROUPS + len(capsules)])
    return (
        np.concatenate([capsules, other]),
        np.concatenate([materials, other_materials]),
        groups,
    )
