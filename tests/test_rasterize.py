"""Model rasteriser: kernel against py_func and the NumPy reference; analytic area; labels."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import ConvexHull

from humantrack.body import N_DOF, PART_NAMES, BodyShape, forward_kinematics
from humantrack.body.layout import dof_index
from humantrack.camera import Camera, humaneva_like_rig
from humantrack.render import _rasterize_kernels
from humantrack.render._reference import render_masks_reference
from humantrack.render.rasterize import (
    camera_parameters,
    rasterize_cones,
    rasterize_poses,
    render_labels,
    render_masks,
    ring_samples,
)


def simple_camera(distortion_free: bool = True, size=(640, 480), f=800.0) -> Camera:
    """Camera at the world origin looking along +y (world z up = image up)."""
    rot = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
    dist = np.zeros(5) if distortion_free else np.array([-0.1, 0.02, 0.001, -0.001, 0.0])
    K = np.array([[f, 0.0, size[0] / 2 - 0.5], [0.0, f, size[1] / 2 - 0.5], [0.0, 0.0, 1.0]])
    return Camera(name="test", size=size, K=K, dist=dist, R=rot, t=np.zeros(3))


@pytest.fixture(scope="module")
def walk_poses(retargeted):
    """A few retargeted walking states, centred in the default rig's capture area."""
    clip = retargeted["walk"]
    states = clip.states[::25].copy()
    states[:, :2] -= clip.states[:, :2].mean(axis=0)
    return states, clip.shape


def test_kernel_matches_py_func(walk_poses):
    states, shape = walk_poses
    cam = humaneva_like_rig()[0]
    poses = forward_kinematics(states[:3], shape)
    table = shape.cone_table()
    ends = np.ascontiguousarray(np.stack([table.proximal, table.distal], axis=1))
    axes = np.ascontiguousarray(np.stack([table.u, table.v], axis=1))
    for labels in (False, True):
        expected = rasterize_poses(poses, shape, cam, 2, labels=labels)
        out = np.zeros((3, *expected.shape[1:]), dtype=np.uint8)
        _rasterize_kernels._rasterize.py_func(
            poses.rotations,
            poses.origins,
            ends,
            axes,
            np.ascontiguousarray(table.radii),
            camera_parameters(cam),
            2.0,
            ring_samples(),
            labels,
            out,
        )
        np.testing.assert_array_equal(expected.view(np.uint8), out)


@pytest.mark.parametrize("scale", [1, 2, 4])
def test_masks_match_numpy_reference_in_every_view(walk_poses, scale):
    states, shape = walk_poses
    poses = forward_kinematics(states, shape)
    for cam in humaneva_like_rig():
        fast = render_masks(states, shape, cam, scale)
        ref = render_masks_reference(poses, shape, cam, scale)
        assert fast.shape == ref.shape == (len(states), 490 // scale, 656 // scale)
        assert fast.sum() > 0
        # Pixel centres exactly on an edge may go either way: allow a handful per view.
        assert np.count_nonzero(fast != ref) <= 2 * len(states), cam.name


def exact_cylinder_area(cam: Camera, centre, length, radius, samples=20000) -> float:
    """Area of the exact perspective image of a cylinder along world x, from dense samples."""
    phi = np.linspace(0.0, 2.0 * np.pi, samples, endpoint=False)
    pts = []
    for end in (-0.5 * length, 0.5 * length):
        pts.append(
            np.stack([np.full_like(phi, end), radius * np.cos(phi), radius * np.sin(phi)], axis=1)
            + centre
        )
    uv = cam.project(np.concatenate(pts))
    return float(ConvexHull(uv).volume)  # in 2-D, "volume" is the area


@pytest.mark.parametrize("distance", [3000.0, 5000.0])
def test_single_cylinder_area_matches_analytic(distance):
    cam = simple_camera()
    length, radius = 1000.0, 100.0
    centre = np.array([0.0, distance, 0.0])
    ends = np.array([[[-0.5 * length, 0, 0], [0.5 * length, 0, 0]]])
    axes = np.array([[[0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]])
    radii = np.full((1, 2, 2), radius)
    mask = rasterize_cones(
        np.eye(3)[None, None], centre[None, None], ends, axes, radii, cam, scale=1
    )[0]
    exact = exact_cylinder_area(cam, centre, length, radius)
    f = cam.fx
    # Sanity of the reference: close to the orthographic rectangle 2 r L f^2 / Z^2.
    assert exact == pytest.approx(2 * radius * length * f**2 / distance**2, rel=0.05)
    assert mask.sum() == pytest.approx(exact, rel=0.02)


def test_scales_agree_with_block_downsampling(walk_poses):
    states, shape = walk_poses
    cam = humaneva_like_rig()[1]
    full = render_masks(states, shape, cam, 1).astype(float)
    for scale in (2, 4):
        small = render_masks(states, shape, cam, scale)
        h, w = small.shape[1:]
        blocks = full[:, : h * scale, : w * scale].reshape(len(states), h, scale, w, scale)
        coverage = blocks.mean(axis=(2, 4))
        agree = (coverage >= 0.5) == small
        assert agree.mean() > 0.995
        np.testing.assert_allclose(
            small.sum(axis=(1, 2)) * scale**2, full.sum(axis=(1, 2)), rtol=0.06
        )


def test_labels_cover_the_mask_and_name_every_part():
    shape = BodyShape()
    cam = simple_camera()  # at the origin, looking along +y, image up = world z
    x = np.zeros(N_DOF)
    x[1] = 4000.0  # pelvis 4 m in front of the camera, at the camera's height
    x[dof_index("root_yaw")] = -np.pi / 2  # the subject faces -y, towards the camera
    for side in ("l", "r"):  # arms out, so the hands do not hide behind the thighs
        x[dof_index(f"shoulder_{side}_abduction")] = np.deg2rad(40)
    labels = render_labels(x, shape, cam)[0]
    mask = render_masks(x, shape, cam)[0]
    np.testing.assert_array_equal(labels > 0, mask)
    present = set(np.unique(labels)) - {0}
    assert present == set(range(1, len(PART_NAMES) + 1))
    # The subject faces the camera: its left is on the image's right.
    cols = np.nonzero(labels == PART_NAMES.index("hand_l") + 1)[1]
    assert cols.mean() > cam.cx


def test_parts_behind_the_camera_are_not_drawn():
    shape = BodyShape()
    x = np.zeros(N_DOF)
    x[1] = -3000.0  # behind the camera looking along +y
    assert not render_masks(x, shape, simple_camera()).any()


def test_bad_scale_and_shapes_are_refused(walk_poses):
    states, shape = walk_poses
    cam = humaneva_like_rig()[0]
    with pytest.raises(ValueError, match="scale"):
        render_masks(states, shape, cam, 3)
    poses = forward_kinematics(states, shape)
    with pytest.raises(ValueError, match="rotations"):
        rasterize_poses(poses._replace(rotations=poses.rotations[:, :3]), shape, cam)
