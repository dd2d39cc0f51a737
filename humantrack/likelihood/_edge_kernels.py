"""Numba kernels of the edge term (private: inputs are trusted, see
:func:`humantrack.likelihood.edge.edge_costs` for the checked public wrapper).

For every state and part, the two side lines of the part's projected outline are built from the
projected end centres and semi-axis end points (the approximation of
:mod:`humantrack.likelihood.edge`), ``S`` points are sampled along each, the edge map is read at
each point by bilinear interpolation, and the cost is the mean of ``(1 - e)^2`` over the points.

Projection is the rasteriser's (:func:`humantrack.cones.project_local`, the full lens model,
coordinates of the image scaled by 1/f with pixel centres at integers).
"""

from __future__ import annotations

import numba as nb
import numpy as np

from humantrack._jit import kernel
from humantrack.cones import NEAR_MM, project_local

#: Parts whose projected axis is shorter than this (pixels at the edge map's scale) give no
#: sample points: seen end-on, their outline is the end ring, not two side lines.
MIN_AXIS_PX = 1.0


@kernel(inline="always")
def _bilinear(edge: np.ndarray, u: float, v: float) -> float:
    """Edge map at (u, v) (column, row; pixel centres at integers), bilinear; 0 outside
    ``[0, w - 1] x [0, h - 1]`` (no edge off the image)."""
    h, w = edge.shape
    if not (0.0 <= u <= w - 1.0 and 0.0 <= v <= h - 1.0):
        return 0.0
    c0 = min(int(u), w - 2)
    r0 = min(int(v), h - 2)
    a = u - c0
    b = v - r0
    top = (1.0 - a) * edge[r0, c0] + a * edge[r0, c0 + 1]
    bottom = (1.0 - a) * edge[r0 + 1, c0] + a * edge[r0 + 1, c0 + 1]
    return (1.0 - b) * top + b * bottom


@kernel
def _part_sides(
    rot: np.ndarray,
    org: np.ndarray,
    ends: np.ndarray,
    axes: np.ndarray,
    radii: np.ndarray,
    cam: np.ndarray,
    f: float,
    sides: np.ndarray,
) -> int:
    """The two side lines of one posed part in the image.

    rot (3, 3), org (3,): the part's frame; ends (2, 3), axes (2, 3), radii (2, 2): its cone;
    sides (2, 2, 2) output: ``sides[s, e]`` is the (u, v) of side s (0: +n, 1: -n) at end e.
    Each end ellipse is projected by its centre and the ends of its two semi-axes (the local
    affine image of the ellipse, ``c + a cos(phi) + b sin(phi)``), whose extent along the unit
    normal ``n`` of the projected axis is ``sqrt((n . a)^2 + (n . b)^2)``. Returns 1 when the
    lines were built, 0 when the part is seen end-on (projected axis shorter than
    ``MIN_AXIS_PX``: no samples), -1 when a point is nearer than ``NEAR_MM`` to the camera
    plane (every sample counts as off the image).
    """
    cu0, cv0, depth0 = project_local(rot, org, cam, ends[0, 0], ends[0, 1], ends[0, 2], f)
    cu1, cv1, depth1 = project_local(rot, org, cam, ends[1, 0], ends[1, 1], ends[1, 2], f)
    if depth0 < NEAR_MM or depth1 < NEAR_MM:
        return -1
    du = cu1 - cu0
    dv = cv1 - cv0
    length = np.sqrt(du * du + dv * dv)
    if length < MIN_AXIS_PX:
        return 0
    nu = -dv / length
    nv = du / length
    for e in range(2):
        cu = cu0 if e == 0 else cu1
        cv = cv0 if e == 0 else cv1
        extent2 = 0.0
        for a in range(2):
            r = radii[e, a]
            u, v, depth = project_local(
                rot,
                org,
                cam,
                ends[e, 0] + r * axes[a, 0],
                ends[e, 1] + r * axes[a, 1],
                ends[e, 2] + r * axes[a, 2],
                f,
            )
            if depth < NEAR_MM:
                return -1
            s = (u - cu) * nu + (v - cv) * nv
            extent2 += s * s
        extent = np.sqrt(extent2)
        sides[0, e, 0] = cu + extent * nu
        sides[0, e, 1] = cv + extent * nv
        sides[1, e, 0] = cu - extent * nu
        sides[1, e, 1] = cv - extent * nv
    return 1


@kernel(nogil=True)
def _edge_range(
    rot: np.ndarray,
    org: np.ndarray,
    ends: np.ndarray,
    axes: np.ndarray,
    radii: np.ndarray,
    cam: np.ndarray,
    f: float,
    edge: np.ndarray,
    n_samples: int,
    start: int,
    stop: int,
    out: np.ndarray,
) -> None:
    """Edge costs of states ``start..stop - 1`` into ``out`` (see :func:`_edge_costs_serial`)."""
    n_parts = ends.shape[0]
    sides = np.empty((2, 2, 2))
    for i in range(start, stop):
        total = 0.0
        count = 0
        for p in range(n_parts):
            status = _part_sides(rot[i, p], org[i, p], ends[p], axes[p], radii[p], cam, f, sides)
            if status == 0:
                continue
            if status < 0:
                total += 2.0 * n_samples
                count += 2 * n_samples
                continue
            for s in range(2):
                au, av = sides[s, 0, 0], sides[s, 0, 1]
                bu, bv = sides[s, 1, 0], sides[s, 1, 1]
                for j in range(n_samples):
                    t = (j + 0.5) / n_samples
                    e = _bilinear(edge, au + t * (bu - au), av + t * (bv - av))
                    total += (1.0 - e) * (1.0 - e)
                count += n_samples
        out[i] = total / count if count > 0 else 1.0


@kernel(nogil=True)
def _edge_costs_serial(
    rot: np.ndarray,
    org: np.ndarray,
    ends: np.ndarray,
    axes: np.ndarray,
    radii: np.ndarray,
    cam: np.ndarray,
    f: float,
    edge: np.ndarray,
    n_samples: int,
    out: np.ndarray,
) -> None:
    """Mean ``(1 - e)^2`` over the outline samples of every state, in the calling thread.

    rot (N, P, 3, 3), org (N, P, 3): part frames; ends (P, 2, 3), axes (P, 2, 3), radii
    (P, 2, 2): the cones; cam (22,) packed camera; f the scale; edge (h, w) float32 edge map
    at 1/f; n_samples >= 1 points per side line; out (N,) float64.
    A state with no sample point at all costs 1.
    """
    _edge_range(rot, org, ends, axes, radii, cam, f, edge, n_samples, 0, rot.shape[0], out)


@kernel(parallel=True, nogil=True)
def _edge_costs_parallel(
    rot: np.ndarray,
    org: np.ndarray,
    ends: np.ndarray,
    axes: np.ndarray,
    radii: np.ndarray,
    cam: np.ndarray,
    f: float,
    edge: np.ndarray,
    n_samples: int,
    n_chunks: int,
    out: np.ndarray,
) -> None:
    """:func:`_edge_costs_serial` with the states split into ``n_chunks`` chunks run on all
    threads (a separate function: Numba's cache does not tell parallel from serial compiles)."""
    n_states = rot.shape[0]
    for chunk in nb.prange(n_chunks):
        first = chunk * n_states // n_chunks
        last = (chunk + 1) * n_states // n_chunks
        _edge_range(rot, org, ends, axes, radii, cam, f, edge, n_samples, first, last, out)
