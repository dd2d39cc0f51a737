"""The edge term of the likelihood: a smoothed gradient edge map sampled along the model's outline.

Beside the silhouette term, the annealed particle filter of Deutscher and Reid [1]_ (its edge
weighting function) and the HumanEva baseline [2]_ (section 5.2) score a pose by how
well the occluding contours of its parts fall on image edges. The paper we implement (Liu et
al. [3]_, section 2.3) names silhouettes and edges as the common features and uses silhouettes
only; here the edge term is optional and off by default (``TrackerConfig.edge_weight = 0``), as
in the paper's experiment.

Edge map (:func:`edge_map`)
---------------------------
1. Grey: ``0.299 R + 0.587 G + 0.114 B`` (ITU-R BT.601 luma) of an RGB image; uint8 images are
   divided by 255, floating images are taken as already in [0, 1].
2. Down-sampled to the tracker's resolution by averaging ``scale x scale`` blocks (the
   rasteriser's block convention, :func:`humantrack.render.rasterize.block_downsample`).
3. Gradient magnitude ``m`` with the Sobel operator divided by 8, so that ``m`` is in grey levels
   per pixel: a step of contrast ``c`` gives ``m = c / 2`` on the two pixels beside it. Borders
   are replicated.
4. Edge strength ``s = clip((m - low) / (high - low), 0, 1)``: below ``low`` is noise (the
   threshold of [1]_ that removes spurious edges), at and above ``high`` a full edge.
5. Spread with a Gaussian profile: ``e(p) = max_q s(q) exp(-|p - q|^2 / (2 sigma^2))`` (a grey
   dilation, separable, truncated at ``3 sigma``). [1]_ convolves with a Gaussian and rescales
   to [0, 1]; the dilation keeps a strong edge at exactly 1 however thin it is, and an isolated
   strong edge at distance ``d`` reads ``exp(-d^2 / (2 sigma^2))``, so the cost of a sample
   decays smoothly with its distance from the nearest edge, which is what the filter needs.

Outline of a part (the sample points)
-------------------------------------
The occluding contour of a truncated cone in an image is, away from its ends, the two lines
tangent to its projected end ellipses. Approximation used: project the two end centres ``c_0,
c_1`` and, at each end, the ends of the two semi-axes of the end ellipse (through the full lens
model), giving image vectors ``a_e, b_e`` from ``c_e``: the local affine image of the ellipse
is ``c_e + a_e cos(phi) + b_e sin(phi)``, and its extent along the unit normal ``n`` of the
projected axis ``c_1 - c_0`` is ``r_e = sqrt((n . a_e)^2 + (n . b_e)^2)``. The side lines run
from ``c_0 + r_0 n`` to ``c_1 + r_1 n`` and from ``c_0 - r_0 n`` to ``c_1 - r_1 n``. This is
exact for a cylinder seen side-on under an affine camera; perspective and the parts' small
taper move the true tangent points by a small fraction of the radius (the affine error is of
order ``(r / Z)^2``: well under a pixel at the tracker's 1/4 resolution). ``samples_per_side``
points are taken on each line at ``t = (j + 1/2) / S`` (not at the ends, which lie inside the
body at the joints). Three projections per end (not a ring of 16 points) keep the term about
as cheap as the silhouette counts. Occlusion by other parts is not modelled, as in
[1]_. Conventions:

* a part seen end-on (projected axis shorter than 1 pixel) gives no samples;
* a sample off the image reads ``e = 0`` (cost 1): the image is taken to have no edges outside,
  so a pose is never rewarded for leaving the view; a part with a point nearer than 10 mm to the
  camera plane gives ``2 S`` samples of cost 1;
* the edge map is read by bilinear interpolation (pixel centres at integer coordinates);
* the cost is the mean of ``(1 - e(p))^2`` over the samples of all parts ([1]_; [2]_, section
  5.2), in [0, 1]; a state with no samples at all costs 1.

Combining with the silhouette term
----------------------------------
The tracker adds ``edge_weight * edge`` to each view's silhouette cost before fusing the views.
Eqs. 7 and 9 of [3]_ average |L| likelihood functions per view; with |L| = 2 that is this sum
with ``edge_weight = 1`` divided by 2, a constant factor the annealing exponents (chosen from
the survival rate) absorb. Keeping the silhouette cost as it is makes ``edge_weight = 0`` the
silhouette-only tracker bit for bit.

References
----------
.. [1] J. Deutscher and I. Reid, "Articulated body motion capture by stochastic search",
   IJCV 61(2), pp. 185-205, 2005 (the edge weighting function and its edge map).
.. [2] L. Sigal, A. O. Balan and M. J. Black, "HumanEva: Synchronized video and motion capture
   dataset and baseline algorithm for evaluation of articulated human motion", IJCV 87(1-2),
   pp. 4-27, 2010, section 5.2.
.. [3] Z. Liu, K. T. Ng, S. C. Chan and X.-W. Song, "A new multi-view articulated human motion
   tracking algorithm with improved silhouette extraction and view adaptive fusion", ISCAS 2013,
   section 2.3.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numba as nb
import numpy as np

from humantrack.body.kinematics import forward_kinematics
from humantrack.body.shape import BodyShape
from humantrack.camera import Camera
from humantrack.cones import camera_parameters
from humantrack.cones import cone_arrays as _cone_arrays
from humantrack.errors import InputError
from humantrack.likelihood import _edge_kernels
from humantrack.likelihood.counting import per_camera
from humantrack.render.rasterize import scaled_size

__all__ = [
    "DEFAULT_EDGE_SIGMA",
    "DEFAULT_EDGE_LOW",
    "DEFAULT_EDGE_HIGH",
    "DEFAULT_SAMPLES_PER_SIDE",
    "edge_map",
    "edge_costs",
]

#: Spread of the edge map (pixels at the map's own resolution, i.e. at 1/scale).
DEFAULT_EDGE_SIGMA = 1.5
#: Gradient magnitude (grey levels in [0, 1] per pixel) below which there is no edge. With
#: ``DEFAULT_EDGE_HIGH``, chosen by looking at the studio's jog at 1/4 (median magnitude about
#: 0.006, 95th percentile 0.05-0.07): the person's and the room's outlines stay at 1, most of
#: the floor tiles' seams and the sensor noise drop out.
DEFAULT_EDGE_LOW = 0.02
#: Gradient magnitude at and above which the edge strength is 1.
DEFAULT_EDGE_HIGH = 0.08
#: Sample points on each of the two side lines of a part.
DEFAULT_SAMPLES_PER_SIDE = 8
#: Batches at least this large run on all threads (as the silhouette kernel: a threaded call
#: waits several ms for its second thread on the shared 2-core machine, more than a
#: 200-particle batch takes in one thread).
PARALLEL_MIN = 4096

_LUMA = np.array([0.299, 0.587, 0.114])


def _grey(image: np.ndarray) -> np.ndarray:
    img = np.asarray(image)
    if img.ndim == 3 and img.shape[2] == 3:
        grey = img.astype(np.float64) @ _LUMA
    elif img.ndim == 2:
        grey = img.astype(np.float64)
    else:
        raise InputError(
            f"expected (H, W, 3) RGB or (H, W) grey, got shape {img.shape}", field="image"
        )
    if img.dtype == np.uint8:
        grey /= 255.0
    elif not np.issubdtype(img.dtype, np.floating):
        raise InputError(f"expected uint8 or floating values, got dtype {img.dtype}", field="image")
    if not np.all(np.isfinite(grey)):
        raise InputError("expected finite values, found NaN or infinite ones", field="image")
    return grey


def _block_mean(grey: np.ndarray, scale: int) -> np.ndarray:
    if scale == 1:
        return grey
    h, w = grey.shape[0] // scale, grey.shape[1] // scale
    return grey[: h * scale, : w * scale].reshape(h, scale, w, scale).mean(axis=(1, 3))


def _sobel_magnitude(z: np.ndarray) -> np.ndarray:
    p = np.pad(z, 1, mode="edge")
    # Smoothing [1, 2, 1] across, central difference along; / 8 gives grey levels per pixel.
    rows = p[:-2] + 2.0 * p[1:-1] + p[2:]
    cols = p[:, :-2] + 2.0 * p[:, 1:-1] + p[:, 2:]
    gx = (rows[:, 2:] - rows[:, :-2]) / 8.0
    gy = (cols[2:] - cols[:-2]) / 8.0
    return np.hypot(gx, gy)


def _gaussian_dilation(s: np.ndarray, sigma: float) -> np.ndarray:
    if sigma == 0.0:
        return s
    radius = int(np.ceil(3.0 * sigma))
    g = np.exp(-(np.arange(-radius, radius + 1) ** 2) / (2.0 * sigma**2))
    out = s
    for axis in (0, 1):
        n = out.shape[axis]
        padded = np.pad(out, [(radius, radius) if a == axis else (0, 0) for a in (0, 1)])
        acc = np.zeros_like(out)
        for i, gi in enumerate(g):
            window = padded[i : i + n] if axis == 0 else padded[:, i : i + n]
            np.maximum(acc, gi * window, out=acc)
        out = acc
    return out


def edge_map(
    image: np.ndarray,
    scale: int = 1,
    sigma: float = DEFAULT_EDGE_SIGMA,
    low: float = DEFAULT_EDGE_LOW,
    high: float = DEFAULT_EDGE_HIGH,
) -> np.ndarray:
    """Smoothed gradient edge map of one image, in [0, 1] (module docstring, steps 1-5).

    Parameters
    ----------
    image : (H, W, 3) or (H, W) ndarray
        RGB or grey image; uint8 (divided by 255) or floating (in [0, 1]).
    scale : {1, 2, 4}
        Block size of the down-sampling: the map has shape ``(H // scale, W // scale)``, the
        resolution at which :func:`edge_costs` compares (the tracker's ``scale``).
    sigma : float
        Spread of the Gaussian profile, pixels of the map, >= 0 (0: no spreading).
    low, high : float
        Gradient magnitudes (grey levels per pixel) of edge strength 0 and 1, ``0 <= low <
        high``.

    Returns
    -------
    (H // scale, W // scale) float32 ndarray
        ``e`` in [0, 1]: 1 on strong edges, ``exp(-d^2 / (2 sigma^2))`` at distance ``d``
        from an isolated strong edge.

    Raises
    ------
    InputError
        On a wrong shape or dtype, non-finite values, or bad parameters; the message names the
        argument.
    """
    if scale not in (1, 2, 4):
        raise InputError(f"expected 1, 2 or 4, got {scale!r}", field="scale")
    if not (np.isfinite(sigma) and sigma >= 0):
        raise InputError(f"expected a finite number >= 0, got {sigma!r}", field="sigma")
    if not (np.isfinite(low) and np.isfinite(high) and 0 <= low < high):
        raise InputError(f"expected 0 <= low < high, got {low!r}, {high!r}", field="low, high")
    grey = _grey(image)
    if grey.shape[0] < 2 * scale or grey.shape[1] < 2 * scale:
        raise InputError(f"too small for scale {scale}, got shape {grey.shape}", field="image")
    magnitude = _sobel_magnitude(_block_mean(grey, scale))
    strength = np.clip((magnitude - low) / (high - low), 0.0, 1.0)
    return _gaussian_dilation(strength, float(sigma)).astype(np.float32)


def _checked_edge_map(camera: Camera, edge: np.ndarray, scale: int) -> np.ndarray:
    small = scaled_size(camera, scale)
    edge = np.asarray(edge)
    if edge.shape != small or not np.issubdtype(edge.dtype, np.floating):
        raise InputError(
            f"expected a {small} float map (1/{scale} of the camera's image, from edge_map), "
            f"got {edge.dtype} {edge.shape}",
            field="edge_maps",
            camera=camera.name,
        )
    if small[0] < 2 or small[1] < 2:
        raise InputError(
            f"expected at least 2 x 2 pixels, got {small}", field="edge_maps", camera=camera.name
        )
    edge = np.ascontiguousarray(edge, dtype=np.float32)
    lo, hi = float(edge.min()), float(edge.max())
    if not (0.0 <= lo and hi <= 1.0):
        raise InputError(
            f"expected values in [0, 1], found [{lo}, {hi}]", field="edge_maps", camera=camera.name
        )
    return edge


def edge_costs(
    states: np.ndarray,
    shape: BodyShape,
    cameras: Sequence[Camera],
    edge_maps: Mapping[str, np.ndarray] | Sequence[np.ndarray],
    scale: int = 4,
    samples_per_side: int = DEFAULT_SAMPLES_PER_SIDE,
) -> np.ndarray:
    """Edge cost of N states in every view: mean ``(1 - e(p))^2`` over the outline samples.

    The edge term of [1]_ and [2]_ (section 5.2) with the outline and conventions of the module
    docstring. Add ``edge_weight * edge_costs`` to the silhouette costs of
    :func:`~humantrack.likelihood.silhouette.view_costs` before fusing the views (eqs. 7 and
    9 of [3]_).

    Parameters
    ----------
    states : (N, D) or (D,) ndarray
        Body states (:mod:`humantrack.body.layout`).
    shape : BodyShape
    cameras : sequence of K Camera
    edge_maps : mapping camera name -> map, or sequence of K maps in camera order
        :func:`edge_map` of each view's image at the same ``scale``: (H // scale, W // scale)
        floating values in [0, 1].
    scale : {1, 2, 4}
        Resolution of the maps (the projection is scaled to match).
    samples_per_side : int
        Points on each of a part's two side lines, >= 1.

    Returns
    -------
    (N, K) float64 ndarray
        ``costs[i, k]`` in [0, 1]: 0 when every sample lies on a strong edge.

    Raises
    ------
    InputError
        When a camera has no map, or a map has the wrong shape, dtype or range (the message
        names the camera), or on a bad ``scale`` or ``samples_per_side``.
    """
    if isinstance(samples_per_side, bool) or not isinstance(samples_per_side, (int, np.integer)):
        raise InputError(
            f"expected an integer >= 1, got {samples_per_side!r}", field="samples_per_side"
        )
    if samples_per_side < 1:
        raise InputError(
            f"expected an integer >= 1, got {samples_per_side}", field="samples_per_side"
        )
    cameras = list(cameras)
    maps = per_camera(cameras, edge_maps, "edge_maps", "map", "maps")
    maps = [_checked_edge_map(c, m, scale) for c, m in zip(cameras, maps, strict=True)]
    states = np.atleast_2d(np.asarray(states, dtype=np.float64))
    poses = forward_kinematics(states, shape)
    rot = np.ascontiguousarray(poses.rotations, dtype=np.float64)
    org = np.ascontiguousarray(poses.origins, dtype=np.float64)
    ends, axes, radii = _cone_arrays(shape)
    n = states.shape[0]
    out = np.empty((n, len(cameras)), dtype=np.float64)
    column = np.empty(n, dtype=np.float64)
    for k, (camera, edge) in enumerate(zip(cameras, maps, strict=True)):
        args = (rot, org, ends, axes, radii, camera_parameters(camera), float(scale), edge)
        if n >= PARALLEL_MIN:
            chunks = min(n, 4 * nb.get_num_threads())
            _edge_kernels._edge_costs_parallel(*args, int(samples_per_side), chunks, column)
        else:
            _edge_kernels._edge_costs_serial(*args, int(samples_per_side), column)
        out[:, k] = column
    return out
