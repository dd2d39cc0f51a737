"""The public functions of likelihood/ and silhouette/ refuse bad arguments with an InputError
that names the argument (and the camera, where there is one)."""

from __future__ import annotations

import numpy as np
import pytest

from humantrack.body import BodyShape
from humantrack.body.kinematics import forward_kinematics
from humantrack.body.layout import N_DOF
from humantrack.camera import humaneva_like_rig
from humantrack.errors import InputError
from humantrack.likelihood import (
    ViewWeights,
    edge_costs,
    edge_map,
    equal_weights,
    fuse_equal,
    fuse_weighted,
    overlap_counts,
    silhouette_costs,
    view_costs,
    view_weights,
)
from humantrack.likelihood.counting import (
    multiview_counts,
    pose_overlap_counts,
    prepare_silhouettes,
    row_bits,
)
from humantrack.render.rasterize import scaled_size
from humantrack.silhouette.background import (
    BackgroundModel,
    fit_background,
    foreground,
    median_background,
)
from humantrack.silhouette.chain import ViewBackground, level_set_feature
from humantrack.silhouette.cleanup import cleanup, fill_small_holes, remove_small_components
from humantrack.silhouette.config import (
    BackgroundConfig,
    CleanupConfig,
    LevelSetConfig,
    ShadowConfig,
    SilhouetteConfig,
)
from humantrack.silhouette.levelset import refine
from humantrack.silhouette.shadow import hsv_of, shadow_mask, shadow_mask_hsv

CAMERAS = humaneva_like_rig()
SHAPE = BodyShape()
STATES = np.zeros((2, N_DOF))
POSES = forward_kinematics(STATES, SHAPE)
SMALL = [np.zeros(scaled_size(c, 4), bool) for c in CAMERAS]
VIEWS = prepare_silhouettes(CAMERAS, SMALL, 4)
EDGES = {c.name: np.zeros(scaled_size(c, 4), np.float32) for c in CAMERAS}
MASKS = np.zeros((3, 4, 5), bool)
IMAGE = np.zeros((4, 5, 3), np.uint8)
FG = np.ones((4, 5), bool)
MODEL = BackgroundModel(
    np.ones((1, 4, 5, 3), np.float32), np.ones((1, 4, 5, 3), np.float32), "plates"
)
BAD_HUE = IMAGE.copy()
BAD_HUE[0, 0, 0] = 200

LIKELIHOOD = {
    "row_bits": (lambda: row_bits(MASKS[0].astype(np.uint8)), "silhouette", None),
    "missing camera": (
        lambda: prepare_silhouettes(CAMERAS, dict(zip(["C1", "C2", "C4"], SMALL, strict=False))),
        "silhouettes",
        None,
    ),
    "wrong shape": (
        lambda: prepare_silhouettes(CAMERAS, [SMALL[0], MASKS[0], *SMALL[2:]], 4),
        "silhouettes",
        "C2",
    ),
    "too few": (lambda: prepare_silhouettes(CAMERAS, SMALL[:3], 4), "silhouettes", None),
    "not bool": (
        lambda: prepare_silhouettes(CAMERAS, [m.astype(np.uint8) for m in SMALL], 4),
        "silhouettes",
        "C1",
    ),
    "ring_points": (
        lambda: multiview_counts(POSES, SHAPE, CAMERAS, VIEWS, ring_points=2),
        "ring_points",
        None,
    ),
    "views": (lambda: multiview_counts(POSES, SHAPE, CAMERAS[:2], VIEWS), "views", None),
    "scale of one view": (
        lambda: pose_overlap_counts(POSES, SHAPE, CAMERAS[0], SMALL[0], 2),
        "silhouette",
        "C1",
    ),
    "overlap_counts": (
        lambda: overlap_counts(MASKS.astype(np.uint8), MASKS[0]),
        "model_masks",
        None,
    ),
    "weights": (lambda: silhouette_costs(MASKS, MASKS[0], (0.5, -1.0)), "weights", None),
    "method": (lambda: view_costs(STATES, SHAPE, CAMERAS, SMALL, 4, method="fast"), "method", None),
    "edge image": (lambda: edge_map(np.zeros((10, 10, 4), np.uint8)), "image", None),
    "edge scale": (lambda: edge_map(np.zeros((10, 10)), scale=3), "scale", None),
    "edge sigma": (lambda: edge_map(np.zeros((10, 10)), sigma=-1.0), "sigma", None),
    "edge thresholds": (lambda: edge_map(np.zeros((10, 10)), low=0.1, high=0.1), "low, high", None),
    "edge map range": (
        lambda: edge_costs(STATES, SHAPE, CAMERAS, dict(EDGES, C4=EDGES["C4"] + 2.0)),
        "edge_maps",
        "C4",
    ),
    "samples_per_side": (
        lambda: edge_costs(STATES, SHAPE, CAMERAS, EDGES, samples_per_side=0),
        "samples_per_side",
        None,
    ),
    "costs": (lambda: fuse_equal(np.zeros(4)), "costs", None),
    "theta": (lambda: fuse_weighted(np.zeros((3, 2)), np.array([0.7, 0.7])), "theta", None),
    "estimate_costs": (lambda: view_weights(np.array([0.1, -0.2])), "estimate_costs", None),
    "n_views": (lambda: equal_weights(0), "n_views", None),
    "update": (lambda: ViewWeights(2).update([0.1, 0.2, 0.3]), "estimate_costs", None),
}

SILHOUETTE = {
    "plate dtype": (lambda: fit_background([IMAGE.astype(float)], BackgroundConfig()), "plates[0]"),
    "plates array": (lambda: fit_background(IMAGE, BackgroundConfig()), "plates"),
    "count": (lambda: fit_background([IMAGE], BackgroundConfig(), count=1.5), "count"),
    "components": (
        lambda: fit_background([IMAGE], BackgroundConfig(components=0)),
        "background.components",
    ),
    "no frames": (lambda: median_background([], BackgroundConfig()), "frames"),
    "step": (lambda: median_background([IMAGE], BackgroundConfig(), step=0), "step"),
    "frame size": (lambda: median_background([IMAGE, IMAGE[:3]], BackgroundConfig()), "frames[1]"),
    "image size": (lambda: foreground(IMAGE[:3], MODEL, 0.0), "image"),
    "log10_delta": (lambda: foreground(IMAGE, MODEL, (80.0, 60.0)), "log10_delta"),
    "source": (lambda: BackgroundModel(MODEL.means, MODEL.variances, "video"), "source"),
    "hsv_of": (lambda: hsv_of(IMAGE[..., 0]), "image"),
    "background_rgb": (lambda: shadow_mask(IMAGE, IMAGE[:3], FG, ShadowConfig()), "background_rgb"),
    "foreground": (lambda: shadow_mask(IMAGE, IMAGE, FG[:, :4], ShadowConfig()), "foreground"),
    "hue": (lambda: shadow_mask_hsv(IMAGE, BAD_HUE, FG, ShadowConfig()), "hsv_background"),
    "omega": (
        lambda: shadow_mask(IMAGE, IMAGE, FG, ShadowConfig(omega=0.9, epsilon=0.5)),
        "shadow.omega",
    ),
    "min_area": (lambda: remove_small_components(FG, 2.5), "min_area"),
    "connectivity": (lambda: remove_small_components(FG, 3, connectivity=6), "connectivity"),
    "mask": (lambda: fill_small_holes(FG.astype(np.uint8), 3), "mask"),
    "cleanup settings": (lambda: cleanup(FG, CleanupConfig(min_area=-1)), "cleanup.min_area"),
    "level set settings": (
        lambda: refine(np.zeros((8, 8)), np.zeros((8, 8), bool), LevelSetConfig(radius=0)),
        "levelset.radius",
    ),
    "level-set feature": (
        lambda: level_set_feature(
            IMAGE, ViewBackground.from_plates([IMAGE], SilhouetteConfig()), "edges"
        ),
        "kind",
    ),
}


@pytest.mark.parametrize(("call", "field", "camera"), LIKELIHOOD.values(), ids=LIKELIHOOD)
def test_likelihood_functions_name_the_argument(call, field, camera):
    with pytest.raises(InputError) as info:
        call()
    assert info.value.field == field and info.value.camera == camera
    assert f"field {field!r}" in str(info.value)


@pytest.mark.parametrize(("call", "field"), SILHOUETTE.values(), ids=SILHOUETTE)
def test_silhouette_functions_name_the_argument(call, field):
    with pytest.raises(InputError) as info:
        call()
    assert info.value.field == field
    assert f"field {field!r}" in str(info.value)
