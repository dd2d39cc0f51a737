"""Cross-view agreement: kernels against py_func and NumPy, the body kept, what only some views
show removed, unknown pixels as support, and the stage's choices."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from humantrack.body.kinematics import markers
from humantrack.body.layout import N_DOF, dof_index
from humantrack.body.shape import BodyShape
from humantrack.camera import humaneva_like_rig
from humantrack.cones import camera_parameters
from humantrack.errors import InputError
from humantrack.render.rasterize import render_masks
from humantrack.silhouette import _agreement_kernels as K
from humantrack.silhouette import view_agreement as VA
from humantrack.silhouette.view_agreement import (
    ViewAgreementConfig,
    agreeing_silhouettes,
    agreement_grid,
)


def _on(**settings) -> ViewAgreementConfig:
    """The test's settings, switched on (it is off by default)."""
    return ViewAgreementConfig(enabled=True, **settings)


def _standing(dx: float = 0.0) -> np.ndarray:
    x = np.zeros(N_DOF)
    x[dof_index("root_tz")] = 950.0
    x[dof_index("root_tx")] = dx
    for side in ("l", "r"):
        x[dof_index(f"shoulder_{side}_abduction")] = np.deg2rad(30)
    return x


@pytest.fixture(scope="module")
def scene():
    shape, cams = BodyShape(), humaneva_like_rig()
    x = _standing()
    body = [render_masks(x, shape, cam)[0] for cam in cams]
    centre = markers(x[None], shape)[0].mean(axis=0)
    return shape, cams, x, body, centre


def _numpy_vote(pts, cams, masks, radius, missing, cover=0.0):
    """Independent reference: every voxel centre through Camera.project, box sums by slicing."""
    seen = np.zeros(len(pts), int)
    votes = np.zeros(len(pts), int)
    for cam, mask in zip(cams, masks, strict=True):
        uv, depth = cam.project(pts, return_depth=True)
        h, w = mask.shape
        ok = (depth >= 10.0) & (uv[:, 0] >= -0.5) & (uv[:, 1] >= -0.5)
        ok &= (uv[:, 0] < w - 0.5) & (uv[:, 1] < h - 0.5)
        for p in np.flatnonzero(ok):
            r = int(np.ceil(cam.fx * radius / depth[p]))
            c, row = int(np.floor(uv[p, 0] + 0.5)), int(np.floor(uv[p, 1] + 0.5))
            box = mask[max(row - r, 0) : row + r + 1, max(c - r, 0) : c + r + 1]
            seen[p] += 1
            votes[p] += bool(box.any()) and box.sum() >= cover * box.size
    misses = seen - votes
    ok = (seen >= 2) & (votes >= 2) & (misses <= missing)
    return np.where(ok, misses, missing + 1).astype(np.int8)


def _tables(masks, sizes):
    tables = np.zeros((len(masks), sizes[:, 0].max() + 1, sizes[:, 1].max() + 1), np.int32)
    for k, m in enumerate(masks):
        tables[k, : m.shape[0] + 1, : m.shape[1] + 1] = cv2.integral(m.astype(np.uint8))
    return tables


def _grid_points(centre, config):
    origin, dims = agreement_grid(centre, config)
    idx = np.stack(np.meshgrid(*[np.arange(d) for d in dims], indexing="ij"), -1).reshape(-1, 3)
    return np.ascontiguousarray(origin + config.voxel_mm * idx)


def test_vote_and_footprint_kernels_match_py_func_and_numpy(scene):
    shape, cams, x, body, centre = scene
    config = _on(voxel_mm=120.0, half_width_mm=600.0, half_height_mm=900.0)
    pts = _grid_points(centre, config)
    params = np.stack([camera_parameters(c) for c in cams])
    sizes = np.array([[c.height, c.width] for c in cams], dtype=np.int64)
    shown = [body[0], body[1] & (np.arange(body[1].shape[1]) < 330), body[2], body[3]]
    tables = _tables(shown, sizes)
    radius = 0.5 * np.sqrt(3) * 120.0
    fast = np.zeros(len(pts), np.int8)
    slow = np.zeros_like(fast)
    K.vote_points(pts, params, tables, sizes, radius, 1, 0.0, fast)
    K.vote_points.py_func(pts, params, tables, sizes, radius, 1, 0.0, slow)
    np.testing.assert_array_equal(fast, slow)
    np.testing.assert_array_equal(fast, _numpy_vote(pts, cams, shown, radius, 1))
    assert set(np.unique(fast)) == {0, 1, 2}  # all agree, one view missing, not supported
    covered = np.zeros_like(fast)
    K.vote_points(pts, params, tables, sizes, radius, 1, 0.3, covered)
    K.vote_points.py_func(pts, params, tables, sizes, radius, 1, 0.3, slow)
    np.testing.assert_array_equal(covered, slow)
    np.testing.assert_array_equal(covered, _numpy_vote(pts, cams, shown, radius, 1, cover=0.3))
    assert np.count_nonzero(covered <= 1) < np.count_nonzero(fast <= 1)

    kept = pts[fast <= 1]
    planes = (len(cams), tables.shape[1] - 1, tables.shape[2] - 1)
    radii_fast = np.zeros(planes, np.int32)
    radii_slow = np.zeros(planes, np.int32)
    start = np.tile(np.array([1 << 30, -1, 1 << 30, -1, 0], np.int64), (len(cams), 1))
    bounds_fast, bounds_slow = start.copy(), start.copy()
    K.footprint_radii(kept, params, sizes, radius, radii_fast, bounds_fast)
    K.footprint_radii.py_func(kept, params, sizes, radius, radii_slow, bounds_slow)
    np.testing.assert_array_equal(radii_fast, radii_slow)
    np.testing.assert_array_equal(bounds_fast, bounds_slow)
    for k in range(len(cams)):
        rows, cols = np.nonzero(radii_fast[k])
        want = [rows.min(), rows.max(), cols.min(), cols.max(), radii_fast[k].max()]
        np.testing.assert_array_equal(bounds_fast[k], want)
    # The wrapper's dilation of those radii paints exactly the footprint boxes.
    painted = VA._support(kept, params, sizes, radius, planes)
    ref = np.zeros(planes, bool)
    for k, cam in enumerate(cams):
        uv, depth = cam.project(kept, return_depth=True)
        for (u, v), d in zip(uv, depth, strict=True):
            if d < 10.0 or not (-0.5 <= u < cam.width - 0.5 and -0.5 <= v < cam.height - 0.5):
                continue
            r = int(np.ceil(cam.fx * radius / d))
            c, row = int(np.floor(u + 0.5)), int(np.floor(v + 0.5))
            ref[k, max(row - r, 0) : row + r + 1, max(c - r, 0) : c + r + 1] = True
    np.testing.assert_array_equal(painted, ref)


def test_coarse_to_fine_finds_the_voxels_of_the_whole_fine_grid(scene):
    shape, cams, x, body, centre = scene
    config = _on()
    params = np.stack([camera_parameters(c) for c in cams])
    sizes = np.array([[c.height, c.width] for c in cams], dtype=np.int64)
    shown = [body[0], body[1] & (np.arange(body[1].shape[1]) < 330), body[2], body[3]]
    tables = _tables(shown, sizes)
    pts, misses = VA._voted_voxels(centre, config, params, tables, sizes)
    every = _grid_points(centre, config)
    full = np.zeros(len(every), np.int8)
    K.vote_points(every, params, tables, sizes, 0.5 * np.sqrt(3) * config.voxel_mm, 1, 0.0, full)
    found = {tuple(np.round(p, 6)) for p in pts}
    wanted = {tuple(np.round(p, 6)) for p in every[full <= 1]}
    assert len(wanted) > 1000
    assert len(wanted - found) <= 0.002 * len(wanted)  # footprints round to whole pixels
    assert found <= wanted


def test_the_body_is_kept_and_what_two_views_show_is_removed(scene):
    shape, cams, x, body, centre = scene
    assert len(cams) == 4
    other = [render_masks(_standing(dx=1400.0), shape, cam)[0] for cam in cams]
    speck = np.zeros_like(body[0])
    speck[20:60, 30:70] = True  # a blob in one view only
    shown = [
        body[0] | speck,
        body[1],
        body[2] | (other[2] & ~body[2]),
        body[3] | (other[3] & ~body[3]),
    ]
    result = agreeing_silhouettes(shown, cams, centre, _on(blob_share=0.7))
    for k in range(4):
        kept_body = np.count_nonzero(result.masks[k] & body[k]) / np.count_nonzero(body[k])
        assert kept_body > 0.995, k
        assert not np.any(result.masks[k] & ~shown[k])  # nothing is added
    assert not np.any(result.masks[0] & speck & ~body[0])
    for k in range(4):
        assert result.removed[k] == np.count_nonzero(shown[k] & ~result.masks[k])
    assert result.removed[2] > 500 and result.removed[3] > 500
    for k in (2, 3):
        second = other[k] & ~body[k]
        assert second.sum() > 500
        assert np.count_nonzero(result.masks[k] & second) < 0.05 * second.sum()
    # One view with a hole across the torso: the other views keep the whole body.
    holed = [b.copy() for b in body]
    rows = np.flatnonzero(holed[0].any(axis=1))
    holed[0][rows[len(rows) // 3] : rows[len(rows) // 2]] = False
    result = agreeing_silhouettes(holed, cams, centre, _on())
    for k in range(1, 4):
        assert np.array_equal(result.masks[k], body[k]), k
    assert result.supported > 0


def test_unknown_pixels_support_but_are_not_foreground(scene):
    shape, cams, x, body, centre = scene
    lost = [body[0], np.zeros_like(body[1]), np.zeros_like(body[2]), body[3]]
    config = _on()
    # Two of four views lost the person: with one view allowed missing, nothing is supported.
    alone = agreeing_silhouettes(lost, cams, centre, config)
    assert alone.masks[0].sum() < 0.05 * body[0].sum()
    unknown = [None, body[1], body[2], None]
    helped = agreeing_silhouettes(lost, cams, centre, config, unknown=unknown)
    assert np.count_nonzero(helped.masks[0] & body[0]) > 0.995 * body[0].sum()
    assert not helped.masks[1].any() and not helped.masks[2].any()


def test_two_views_or_disabled_pass_unchanged_and_bad_sizes_name_the_camera(scene):
    shape, cams, x, body, centre = scene
    speck = body[0].copy()
    speck[:10, :10] = True
    two = agreeing_silhouettes([speck, body[1]], cams[:2], centre, _on())
    np.testing.assert_array_equal(two.masks[0], speck)
    off = agreeing_silhouettes([speck, *body[1:]], cams, centre, ViewAgreementConfig(enabled=False))
    np.testing.assert_array_equal(off.masks[0], speck)
    with pytest.raises(InputError, match=cams[1].name):
        agreeing_silhouettes([body[0], body[1][:-1], *body[2:]], cams, centre, _on())
    with pytest.raises(InputError, match="not finite"):
        agreeing_silhouettes(body, cams, [np.nan, 0, 0], _on())


def test_a_minimum_cover_removes_speckle_that_every_view_has(scene):
    shape, cams, x, body, centre = scene
    rng = np.random.default_rng(3)
    speckled = [b | (rng.random(b.shape) < 0.08) for b in body]
    loose = agreeing_silhouettes(speckled, cams, centre, _on())
    strict = agreeing_silhouettes(speckled, cams, centre, _on(min_cover=0.3))
    for k in range(len(cams)):
        speck = speckled[k] & ~body[k]
        assert np.count_nonzero(loose.masks[k] & speck) > 0.3 * speck.sum()  # any pixel votes
        assert np.count_nonzero(strict.masks[k] & speck) < 0.25 * speck.sum()
        assert np.count_nonzero(strict.masks[k] & body[k]) > 0.99 * body[k].sum()


class _Tracker:
    """What the stage reads of a tracker."""

    def __init__(self, state, shape, trusted):
        self.last_estimate = state
        self.shape = shape
        self.estimate_tracked = trusted
        self.doubtful_run = 0
        self.velocity = None


def _packet(masks, cams, unknown=None):
    from humantrack.pipeline.runner import FramePacket

    sils = {c.name: {"improved": m.copy()} for c, m in zip(cams, masks, strict=True)}
    if unknown is not None:
        for c, u in zip(cams, unknown, strict=True):
            sils[c.name]["unknown"] = u
    return FramePacket(index=0, data={"silhouettes": sils})


def test_the_stage_runs_the_agreement_only_when_asked_and_centres_it(scene):
    from humantrack.pipeline.region_stage import PersonRegionStage, agree_on_frame
    from humantrack.silhouette.person_region import PersonRegionConfig

    shape, cams, x, body, centre = scene
    speck = np.zeros_like(body[0])
    speck[20:60, 30:70] = True
    shown = [body[0] | speck, *body[1:]]
    # Off (the default): the silhouettes reach the tracker as before, region off or on.
    for region in (False, True):
        stage = PersonRegionStage(
            _Tracker(x, shape, False), cams, "improved", PersonRegionConfig(enabled=region)
        )
        packet = _packet(shown, cams)
        stage.process(packet)
        assert np.array_equal(packet.data["silhouettes"][cams[0].name]["improved"], shown[0])
        assert "agreement_removed" not in packet.data
    # On, with the region off: the speck goes, trusted estimate or not.
    config = PersonRegionConfig(enabled=False, agreement=_on())
    for trusted in (False, True):
        stage = PersonRegionStage(_Tracker(x, shape, trusted), cams, "improved", config)
        packet = _packet(shown, cams)
        stage.process(packet)
        kept = packet.data["silhouettes"][cams[0].name]["improved"]
        assert not np.any(kept & speck) and np.array_equal(kept & body[0], body[0])
        assert packet.data["agreement_removed"][cams[0].name] == speck.sum()
        scalar = packet.data["scalars"][f"agreement_removed/{cams[0].name}"]
        assert scalar == float(speck.sum())  # for the recording's time series
        assert np.array_equal(packet.data["silhouettes"][cams[0].name]["unlimited"], shown[0])
    # A wrong estimate 3 m away would centre the grid off the person: it is used only when
    # trusted, else the rays' meeting point places the grid.
    far = x.copy()
    far[dof_index("root_tx")] += 3000.0
    stage = PersonRegionStage(_Tracker(far, shape, False), cams, "improved", config)
    packet = _packet(shown, cams)
    stage.process(packet)
    assert np.array_equal(packet.data["silhouettes"][cams[1].name]["improved"], body[1])
    # The unknown masks reach the test: two views lost the person, but there it is unknown.
    lost = [body[0], np.zeros_like(body[1]), np.zeros_like(body[2]), body[3]]
    unknown = [np.zeros_like(body[0]), body[1], body[2], np.zeros_like(body[3])]
    stage = PersonRegionStage(_Tracker(x, shape, True), cams, "improved", config)
    packet = _packet(lost, cams, unknown)
    stage.process(packet)
    assert np.count_nonzero(packet.data["silhouettes"][cams[0].name]["improved"]) > 0.99 * (
        body[0].sum()
    )
    # Fewer than two views showing anything: nothing to place the grid by, nothing changes.
    alone = [body[0]] + [np.zeros_like(b) for b in body[1:]]
    masks, removed = agree_on_frame(alone, cams, _on())
    assert removed == {} and np.array_equal(masks[0], body[0])
