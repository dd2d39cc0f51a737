"""The posed truncated cones seen by a camera: the code the rasteriser and the likelihoods share.

One implementation of the lens model, the cones' projection and their row extents serves the
rasteriser (:mod:`humantrack.render.rasterize`), the scan-line counts
(:mod:`humantrack.likelihood.counting`) and the edge term (:mod:`humantrack.likelihood.edge`),
so that a drawn mask, its counts and the edge samples come from the same pixels, to the bit.
Internal: the names below are for the package's own wrappers; users call those wrappers.

Kernel inputs (NumPy, :mod:`humantrack.cones.inputs`)
------------------------------------------------------
``camera_parameters(camera)``
    (22,) float64: ``fx, fy, cx, cy, skew, k1, k2, p1, p2, k3, R (9, row-major), t (3)``.
``ring_samples(k)``, ``ring_table(k)``, ``RING_POINTS``
    (k, 2) unit-circle samples, area-corrected; ``ring_table`` is cached and shared (read only).
``cone_arrays(shape)``
    ``(ends, axes, radii)``, (P, 2, 3), (P, 2, 3) and (P, 2, 2), of a body shape's cones (cached,
    read only).

Numba kernels (inputs trusted: call them from kernels or from wrappers that check)
----------------------------------------------------------------------------------
``NEAR_MM``
    A cone with a ring point nearer to the camera than this (mm) is not seen.
``local_rings(ends, axes, radii, ring)``
    Part-frame ring points of every cone, (P, 3, 2K).
``compose(rot, org, cam, out)``
    Camera-from-part transform of one part pose into ``out`` (12,).
``project_rings(mt, local, cam, f, pts)``
    One cone's ring points into pixels at 1/f and depths, pts (3, 2K); returns
    ``(nearest depth, v_min, v_max)``.
``project_local(rot, org, cam, lx, ly, lz, f)``
    One part-frame point to ``(u, v, depth)``.
``project_world(cam, x, y, z, f)``
    One world point to ``(u, v, depth)`` (depth below ``NEAR_MM``: not seen, u = v = 0).
``cone_extent(pts, k, vmin, vmax, h, lo, hi, first, last, turns)``
    Row by row, a projected cone's extent in u; returns its rows ``(r0, r1)``.
``index_span(lo, hi, n)``
    The pixels ``(i0, i1)`` whose centres lie in ``[lo, hi]``, clipped to ``0..n-1``.

The kernels sit in :mod:`~humantrack.cones._projection_kernels` (lens model, transforms, ring
projection) and :mod:`~humantrack.cones._extent_kernels` (row extents). Tests hold them to their
``py_func``, the projection to the NumPy camera model and the row spans to Qhull's hull of the
same points (``tests/test_likelihood_scanline.py``), and the masks drawn with them to the NumPy
reference rasteriser (``tests/test_rasterize.py``).

Layer: above :mod:`humantrack.body` and :mod:`humantrack.camera`, below :mod:`humantrack.render`
and :mod:`humantrack.likelihood`.
"""

from humantrack.cones._extent_kernels import cone_extent, index_span
from humantrack.cones._projection_kernels import (
    NEAR_MM,
    compose,
    local_rings,
    project_local,
    project_rings,
    project_world,
)
from humantrack.cones.inputs import (
    RING_POINTS,
    camera_parameters,
    cone_arrays,
    ring_samples,
    ring_table,
)

__all__ = [
    "NEAR_MM",
    "RING_POINTS",
    "camera_parameters",
    "compose",
    "cone_arrays",
    "cone_extent",
    "index_span",
    "local_rings",
    "project_local",
    "project_rings",
    "project_world",
    "ring_samples",
    "ring_table",
]
