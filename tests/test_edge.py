"""The edge term: edge map properties, the sampling kernel against py_func and a NumPy
reference, the cost's minimum at the true pose, and the tracker's wiring (off by default)."""

from __future__ import annotations

import numpy as np
import pytest

from humantrack.body import N_DOF, BodyShape, forward_kinematics
from humantrack.body.layout import dof_index
from humantrack.camera import humaneva_like_rig
from humantrack.cones import camera_parameters, cone_arrays
from humantrack.errors import InputError
from humantrack.likelihood import _edge_kernels, edge_costs, edge_map, view_costs
from humantrack.pipeline.runner import FramePacket
from humantrack.pipeline.stages import TrackerStage
from humantrack.render.rasterize import render_labels
from humantrack.tracking.apf import APFConfig
from humantrack.tracking.body_model import BodyTrackingModel
from humantrack.tracking.tracker import BodyTracker, TrackerConfig

SCALE = 4

# --- NumPy references (no Numba, no SciPy) -----------------------------------------------------


def _reference_edge_costs(states, shape, camera, edge, scale, n_samples):
    """The documented outline and cost, in NumPy with Camera.project (no near-plane parts)."""
    poses = forward_kinematics(np.atleast_2d(states), shape)
    ends, axes, radii = cone_arrays(shape)
    h, w = edge.shape
    half = 0.5 * (scale - 1.0)
    out = []
    for rot, org in zip(poses.rotations, poses.origins, strict=True):
        costs = []
        for p in range(len(ends)):
            world_c = org[p] + ends[p] @ rot[p].T
            c = (camera.project(world_c) - half) / scale
            d = c[1] - c[0]
            if np.hypot(*d) < 1.0:
                continue
            n = np.array([-d[1], d[0]]) / np.hypot(*d)
            lines = [[], []]
            for e in range(2):
                tips = ends[p, e] + radii[p, e][:, None] * axes[p]  # ends of the two semi-axes
                q = (camera.project(org[p] + tips @ rot[p].T) - half) / scale
                extent = np.sqrt(np.sum(((q - c[e]) @ n) ** 2))
                lines[0].append(c[e] + extent * n)
                lines[1].append(c[e] - extent * n)
            t = (np.arange(n_samples) + 0.5) / n_samples
            for a, b in lines:
                for uv in a + t[:, None] * (b - a):
                    u, v = uv
                    if 0 <= u <= w - 1 and 0 <= v <= h - 1:
                        c0, r0 = min(int(u), w - 2), min(int(v), h - 2)
                        fu, fv = u - c0, v - r0
                        patch = edge[r0 : r0 + 2, c0 : c0 + 2].astype(np.float64)
                        e_val = (
                            (1 - fv) * ((1 - fu) * patch[0, 0] + fu * patch[0, 1])
                            + fv * ((1 - fu) * patch[1, 0] + fu * patch[1, 1])
                        )  # fmt: skip
                    else:
                        e_val = 0.0
                    costs.append((1.0 - e_val) ** 2)
        out.append(np.mean(costs) if costs else 1.0)
    return np.array(out)


def _reference_edge_map(image, sigma, low, high):
    """Edge map of a grey float image at scale 1: Sobel by explicit sums, brute-force dilation."""
    z = np.pad(image.astype(np.float64), 1, mode="edge")
    h, w = image.shape
    gx = np.zeros((h, w))
    gy = np.zeros((h, w))
    for dr, wr in ((-1, 1), (0, 2), (1, 1)):
        gx += wr * (z[1 + dr : 1 + dr + h, 2 : 2 + w] - z[1 + dr : 1 + dr + h, 0:w])
        gy += wr * (z[2 : 2 + h, 1 + dr : 1 + dr + w] - z[0:h, 1 + dr : 1 + dr + w])
    s = np.clip((np.sqrt(gx**2 + gy**2) / 8.0 - low) / (high - low), 0, 1)
    if sigma == 0:
        return s
    radius = int(np.ceil(3 * sigma))
    out = np.zeros((h, w))
    for r in range(h):
        for c in range(w):
            for rr in range(max(r - radius, 0), min(r + radius + 1, h)):
                for cc in range(max(c - radius, 0), min(c + radius + 1, w)):
                    g = np.exp(-((rr - r) ** 2) / (2 * sigma**2) - (cc - c) ** 2 / (2 * sigma**2))
                    out[r, c] = max(out[r, c], s[rr, cc] * g)
    return out


# --- scene ------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def scene():
    """A standing body, and images painted from its part labels (strong edges between parts
    and against the background) in the four HumanEva-like views."""
    shape = BodyShape()
    cameras = humaneva_like_rig()
    truth = np.zeros(N_DOF)
    truth[dof_index("root_tz")] = 950.0
    palette = np.array([60] + [140 + 100 * (p % 2) - 60 * (p % 3 == 0) for p in range(15)])
    images = {}
    for c in cameras:
        labels = render_labels(truth, shape, c, 1)[0]
        images[c.name] = np.repeat(palette[labels].astype(np.uint8)[..., None], 3, axis=2)
    maps = {name: edge_map(img, scale=SCALE) for name, img in images.items()}
    return shape, cameras, truth, images, maps


def _perturbed(truth: np.ndarray) -> np.ndarray:
    """The truth and poses off it. No vertical shift: it slides the samples along the
    (mostly vertical) side lines, which the edge term barely sees (the silhouette term does)."""
    states = [truth.copy()]
    for name, delta in [
        ("root_tx", 100.0),
        ("root_ty", -100.0),
        ("root_yaw", np.deg2rad(30.0)),
        ("root_pitch", np.deg2rad(15.0)),
        ("hip_l_flexion", np.deg2rad(40.0)),
        ("shoulder_r_abduction", np.deg2rad(50.0)),
        ("knee_r_flexion", np.deg2rad(45.0)),
    ]:
        x = truth.copy()
        x[dof_index(name)] += delta
        states.append(x)
    return np.array(states)


# --- edge map ---------------------------------------------------------------------------------


def test_edge_map_is_one_on_a_step_and_decays_as_documented() -> None:
    img = np.zeros((40, 60), np.uint8)
    img[:, 30:] = 255  # the step lies between columns 29 and 30
    sigma = 2.0
    e = edge_map(img, scale=1, sigma=sigma)
    assert e.dtype == np.float32 and e.shape == (40, 60)
    np.testing.assert_array_equal(e[:, 29:31], 1.0)
    for d in range(1, 7):
        expected = np.exp(-(d**2) / (2 * sigma**2))
        np.testing.assert_allclose(e[:, 29 - d], expected, rtol=1e-6)
        np.testing.assert_allclose(e[:, 30 + d], expected, rtol=1e-6)
    np.testing.assert_array_equal(e[:, :22], 0.0)  # beyond 3 sigma
    assert np.all(np.diff(e[0, 20:30]) >= 0)
    # A flat image and faint noise (below ``low``) have no edges.
    assert not edge_map(np.full((40, 60, 3), 90, np.uint8)).any()
    noise = 0.5 + 0.002 * np.random.default_rng(0).standard_normal((40, 60))
    assert not edge_map(noise).any()


def test_edge_map_matches_numpy_reference() -> None:
    rng = np.random.default_rng(3)
    img = rng.random((18, 23))
    img[5:12, 4:15] += 0.8
    for sigma, low, high in [(1.5, 0.02, 0.08), (0.0, 0.05, 0.3), (0.7, 0.0, 0.5)]:
        got = edge_map(img, scale=1, sigma=sigma, low=low, high=high)
        ref = _reference_edge_map(img, sigma, low, high)
        np.testing.assert_allclose(got, ref, atol=1e-6)


def test_edge_map_scale_grey_and_rgb() -> None:
    rng = np.random.default_rng(4)
    rgb = rng.integers(0, 256, (49, 66, 3), dtype=np.uint8)
    e = edge_map(rgb, scale=4)
    assert e.shape == (12, 16) and 0.0 <= e.min() and e.max() <= 1.0
    # RGB is its BT.601 grey; scale 4 is the map of the 4 x 4 block means at scale 1.
    grey = rgb.astype(np.float64) @ [0.299, 0.587, 0.114] / 255.0
    np.testing.assert_allclose(edge_map(grey, scale=4), e, atol=1e-6)
    blocks = grey[:48, :64].reshape(12, 4, 16, 4).mean(axis=(1, 3))
    np.testing.assert_allclose(edge_map(blocks, scale=1), e, atol=1e-6)


def test_edge_map_errors_name_the_argument() -> None:
    with pytest.raises(ValueError, match="image"):
        edge_map(np.zeros((10, 10, 4), np.uint8))
    with pytest.raises(ValueError, match="image"):
        edge_map(np.zeros((10, 10), np.int32))
    with pytest.raises(ValueError, match="image"):
        edge_map(np.full((10, 10), np.nan))
    with pytest.raises(ValueError, match="sigma"):
        edge_map(np.zeros((10, 10)), sigma=-1.0)
    with pytest.raises(ValueError, match="low"):
        edge_map(np.zeros((10, 10)), low=0.1, high=0.1)
    with pytest.raises(ValueError, match="scale"):
        edge_map(np.zeros((10, 10)), scale=3)


# --- kernel -----------------------------------------------------------------------------------


def _kernel_args(states, shape, camera, edge):
    poses = forward_kinematics(states, shape)
    ends, axes, radii = cone_arrays(shape)
    return (
        np.ascontiguousarray(poses.rotations),
        np.ascontiguousarray(poses.origins),
        ends,
        axes,
        radii,
        camera_parameters(camera),
        float(SCALE),
        np.ascontiguousarray(edge, dtype=np.float32),
    )


def _random_states(truth: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    states = np.repeat(truth[None], n, axis=0)
    states[:, :3] += rng.normal(0, 80, (n, 3))
    states[:, 3:] += rng.normal(0, 0.3, (n, N_DOF - 3))
    return states


def test_kernel_matches_py_func_parallel_and_numpy(scene) -> None:
    shape, cameras, truth, _, maps = scene
    rng = np.random.default_rng(7)
    states = _random_states(truth, 9, rng)
    states[1, dof_index("root_tx")] += 1500.0  # partly off the image
    for camera in cameras[:2]:
        edge = maps[camera.name]
        args = _kernel_args(states, shape, camera, edge)
        serial = np.empty(len(states))
        _edge_kernels._edge_costs_serial(*args, 5, serial)
        for kernel, extra in (
            (_edge_kernels._edge_costs_serial.py_func, ()),
            (_edge_kernels._edge_costs_parallel.py_func, (3,)),
            (_edge_kernels._edge_costs_parallel, (4,)),
        ):
            out = np.empty(len(states))
            kernel(*args, 5, *extra, out)
            np.testing.assert_array_equal(out, serial)
        # The pieces through their Python bodies.
        py = np.empty(len(states))
        _edge_kernels._edge_range.py_func(*args, 5, 0, len(states), py)
        np.testing.assert_array_equal(py, serial)
        sides_a, sides_b = np.empty((2, 2, 2)), np.empty((2, 2, 2))
        for p in range(15):
            part = (args[0][0, p], args[1][0, p], args[2][p], args[3][p], args[4][p])
            rest = (args[5], args[6])
            a = _edge_kernels._part_sides(*part, *rest, sides_a)
            b = _edge_kernels._part_sides.py_func(*part, *rest, sides_b)
            assert a == b == 1
            np.testing.assert_array_equal(sides_a, sides_b)
        ref = _reference_edge_costs(states, shape, camera, edge, SCALE, 5)
        np.testing.assert_allclose(serial, ref, rtol=1e-9, atol=1e-12)
        np.testing.assert_array_equal(
            edge_costs(states, shape, [camera], [edge], SCALE, 5)[:, 0], serial
        )


def test_off_image_and_near_plane_cost_one(scene) -> None:
    shape, cameras, truth, _, maps = scene
    ones = {k: np.ones_like(v) for k, v in maps.items()}
    far = truth.copy()
    far[dof_index("root_tx")] = 1e6  # every sample off every image
    np.testing.assert_array_equal(edge_costs(far, shape, cameras, ones, SCALE), 1.0)
    centre = edge_costs(truth, shape, cameras, ones, SCALE)
    np.testing.assert_array_equal(centre, 0.0)  # every sample inside, on e = 1
    # A body placed on camera C1's centre: its parts cross the near plane, cost 1 there.
    cam = cameras[0]
    near = truth.copy()
    centre_world = -cam.R.T @ cam.t
    near[:3] = centre_world + np.array([0.0, 0.0, -900.0])
    assert edge_costs(near, shape, [cam], [ones[cam.name]], SCALE)[0, 0] > 0.0


def test_true_pose_has_the_lowest_edge_cost(scene) -> None:
    shape, cameras, truth, _, maps = scene
    states = _perturbed(truth)
    costs = edge_costs(states, shape, cameras, maps, SCALE)
    assert costs.shape == (len(states), 4)
    assert np.all((costs >= 0) & (costs <= 1))
    assert costs[0].max() < 0.05, costs[0]
    total = costs.mean(axis=1)
    assert np.all(total[1:] > total[0] + 0.01), total
    # Along sweeps of a translation and a rotation, the minimum is at the truth.
    for name, deltas in [
        ("root_tx", np.linspace(-100, 100, 9)),
        ("root_yaw", np.linspace(-0.5, 0.5, 9)),
    ]:
        sweep = np.repeat(truth[None], len(deltas), axis=0)
        sweep[:, dof_index(name)] += deltas
        assert np.argmin(edge_costs(sweep, shape, cameras, maps, SCALE).mean(axis=1)) == 4, name


def test_edge_costs_errors_name_the_camera(scene) -> None:
    shape, cameras, truth, _, maps = scene
    with pytest.raises(ValueError, match="C3"):
        edge_costs(truth, shape, cameras, {k: v for k, v in maps.items() if k != "C3"})
    with pytest.raises(ValueError, match="C2"):
        edge_costs(truth, shape, cameras, dict(maps, C2=np.zeros((10, 10), np.float32)))
    with pytest.raises(ValueError, match="C4"):
        edge_costs(truth, shape, cameras, dict(maps, C4=maps["C4"] * 2.0))
    with pytest.raises(ValueError, match="C1"):
        edge_costs(truth, shape, cameras, dict(maps, C1=maps["C1"] > 0.5))
    with pytest.raises(ValueError, match="edge_maps"):
        edge_costs(truth, shape, cameras, list(maps.values())[:3])
    with pytest.raises(ValueError, match="samples_per_side"):
        edge_costs(truth, shape, cameras, maps, samples_per_side=0)
    with pytest.raises(ValueError, match="scale"):
        edge_costs(truth, shape, cameras, maps, scale=3)


# --- wiring -----------------------------------------------------------------------------------


def _silhouettes(scene):
    shape, cameras, truth, images, _ = scene
    return [render_labels(truth, shape, c, SCALE)[0] > 0 for c in cameras]


def test_model_adds_weighted_edge_cost_and_zero_weight_changes_nothing(scene) -> None:
    shape, cameras, truth, _, maps = scene
    sils = _silhouettes(scene)
    states = _perturbed(truth)
    edge_list = [maps[c.name] for c in cameras]
    sil = view_costs(states, shape, cameras, sils, SCALE)
    off = BodyTrackingModel(shape, cameras, SCALE)
    off.set_frame(sils, None, edge_list)  # maps given but unused
    np.testing.assert_array_equal(off.view_costs(states), sil)
    on = BodyTrackingModel(shape, cameras, SCALE, edge_weight=0.5)
    on.set_frame(sils, None, edge_list)
    edges = edge_costs(states, shape, cameras, edge_list, SCALE)
    np.testing.assert_array_equal(on.view_costs(states), sil + 0.5 * edges)
    with pytest.raises(ValueError, match="edge_maps"):
        on.set_frame(sils)
    with pytest.raises(ValueError, match="edge_weight"):
        BodyTrackingModel(shape, cameras, SCALE, edge_weight=-1.0)


def test_tracker_config_and_step_with_images(scene) -> None:
    shape, cameras, truth, images, _ = scene
    assert TrackerConfig().edge_weight == 0.0
    for bad in (-0.1, float("nan"), 11.0, True):
        with pytest.raises(InputError, match="edge_weight") as info:
            TrackerConfig(edge_weight=bad)
        assert info.value.field == "edge_weight"
    sils = _silhouettes(scene)
    config = TrackerConfig(apf=APFConfig(layers=2, particles=12), edge_weight=1.0, fit_shape=False)
    tracker = BodyTracker(shape, cameras, config, np.random.default_rng(0))
    tracker.initialise(truth)
    with pytest.raises(InputError, match="images"):
        tracker.step(sils)
    with pytest.raises(InputError, match="C2"):
        tracker.step(sils, images=[images["C1"], images["C2"][:100], images["C3"], images["C4"]])
    est = tracker.step(sils, images=[images[c.name] for c in cameras])
    assert np.all(np.isfinite(est.state)) and est.view_costs.shape == (4,)
    # The stage hands the packet's images over, and names the camera it lacks.
    stage = TrackerStage(tracker, [c.name for c in cameras])
    packet = FramePacket(index=1, images=dict(images))
    full = [render_labels(truth, shape, c, 1)[0] > 0 for c in cameras]
    packet.data["silhouettes"] = {
        c.name: {"improved": m} for c, m in zip(cameras, full, strict=True)
    }
    stage.process(packet)
    assert np.all(np.isfinite(packet.data["est_state"]))
    packet = FramePacket(index=2, images={k: v for k, v in images.items() if k != "C4"})
    packet.data["silhouettes"] = {
        c.name: {"improved": m} for c, m in zip(cameras, full, strict=True)
    }
    with pytest.raises(ValueError, match="C4"):
        stage.process(packet)


def test_zero_edge_weight_tracks_bit_identically_with_or_without_images(scene) -> None:
    shape, cameras, truth, images, _ = scene
    sils = _silhouettes(scene)
    config = TrackerConfig(apf=APFConfig(layers=2, particles=12), fit_shape=False)
    runs = []
    for imgs in (None, [images[c.name] for c in cameras]):
        tracker = BodyTracker(shape, cameras, config, np.random.default_rng(5))
        tracker.initialise(truth)
        runs.append([tracker.step(sils, images=imgs).state for _ in range(2)])
    np.testing.assert_array_equal(runs[0], runs[1])
