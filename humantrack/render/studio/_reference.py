"""Plain NumPy references of the studio's ray caster and sensor, for tests of the kernels only.

Independent of :mod:`humantrack.render.studio._render_kernels` and ``_sensor_kernels``: every
function here works on whole arrays of rays at once and uses other formulations than the kernels.

* Convex solids are intersections of intervals along the ray: a box is three slabs, a vertical
  cylinder is an infinite cylinder cut by a z slab; the room's exit is the nearest slab exit.
* The person is tested by distance, not by solving for the surface: a segment meets a capsule
  iff its distance to the capsule's axis segment is at most the radius (closest points of two
  segments, Ericson's method). The first hit along a ray is found by bisection on the convex
  function ``distance to the axis segment - r``.
* A static object blocks a segment to the light iff the segment enters a box (slabs on the
  segment's parameter) or, clipped to a cylinder's height range, passes within its radius of
  the cylinder's axis in the floor plane.
* The sensor's response is :func:`numpy.interp` on the same lookup table.

References
----------
.. [1] C. Ericson, "Real-Time Collision Detection", Morgan Kaufmann 2005, section 5.1.9
   (closest points of two segments).
.. [2] T. L. Kay and J. T. Kajiya, "Ray tracing complex scenes", SIGGRAPH 1986 (slabs).
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "room_exit",
    "box_entry",
    "cylinder_entry",
    "static_blocked",
    "background_reference",
    "closest_segment_points",
    "point_segment_distance",
    "person_mask_reference",
    "first_hit_reference",
    "shadow_reference",
    "mosaic_reference",
]

_FLOOR, _WALL, _CEILING = 0, 1, 2


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Dot products over the last axis, broadcast (written out for 3-vectors: faster)."""
    if np.shape(a)[-1] == 3 and np.shape(b)[-1] == 3:
        return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]
    return np.sum(a * b, axis=-1)


def _slab(o: np.ndarray, d: np.ndarray, lo: np.ndarray, hi: np.ndarray):
    """Parameter interval (near, far) of ``o + t d`` inside ``lo <= x <= hi``, per axis.

    Axes with ``d == 0`` give (-inf, inf) when the origin is inside the slab, else (inf, -inf).
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        ta = (lo - o) / d
        tb = (hi - o) / d
    inside = (o >= lo) & (o <= hi)
    flat = d == 0
    near = np.where(flat, np.where(inside, -np.inf, np.inf), np.minimum(ta, tb))
    far = np.where(flat, np.where(inside, np.inf, -np.inf), np.maximum(ta, tb))
    return near, far


def room_exit(o: np.ndarray, d: np.ndarray, room: np.ndarray):
    """Where rays from inside the room box leave it.

    Parameters
    ----------
    o, d : (..., 3) ndarray
        Ray origins and directions.
    room : (6,) ndarray
        ``xmin xmax ymin ymax zmin zmax``.

    Returns
    -------
    t : (...,) ndarray
    axis : (...,) int ndarray
        Axis of the face left through.
    high : (...,) bool ndarray
        True for the face at the high end of that axis.
    """
    lo, hi = room[0::2], room[1::2]
    with np.errstate(divide="ignore", invalid="ignore"):
        t_axes = np.where(d > 0, (hi - o) / d, np.where(d < 0, (lo - o) / d, np.inf))
    axis = np.argmin(t_axes, axis=-1)
    t = np.take_along_axis(t_axes, axis[..., None], axis=-1)[..., 0]
    high = np.take_along_axis(d, axis[..., None], axis=-1)[..., 0] > 0
    return t, axis, high


def box_entry(o: np.ndarray, d: np.ndarray, box: np.ndarray):
    """Entry of rays into an axis-aligned box from outside (slabs).

    Returns
    -------
    t : (...,) ndarray
        Entry parameter, inf where the ray misses or starts inside.
    axis : (...,) int ndarray
        Axis of the face entered through.
    """
    near, far = _slab(o, d, box[0::2], box[1::2])
    entry = near.max(axis=-1)
    leave = far.min(axis=-1)
    axis = np.argmax(near, axis=-1)
    hit = (entry <= leave) & (entry > 0)
    return np.where(hit, entry, np.inf), axis


def _infinite_cylinder(o: np.ndarray, d: np.ndarray, cyl: np.ndarray):
    """Interval of ``o + t d`` inside the infinite vertical cylinder of ``cyl``."""
    rx = o[..., 0] - cyl[0]
    ry = o[..., 1] - cyl[1]
    a = d[..., 0] ** 2 + d[..., 1] ** 2
    b = rx * d[..., 0] + ry * d[..., 1]
    c = rx * rx + ry * ry - cyl[2] ** 2
    disc = b * b - a * c
    with np.errstate(divide="ignore", invalid="ignore"):
        root = np.sqrt(np.maximum(disc, 0.0))
        t0 = (-b - root) / a
        t1 = (-b + root) / a
    vertical = a == 0
    t0 = np.where(vertical, np.where(c <= 0, -np.inf, np.inf), np.where(disc >= 0, t0, np.inf))
    t1 = np.where(vertical, np.where(c <= 0, np.inf, -np.inf), np.where(disc >= 0, t1, -np.inf))
    return t0, t1


def cylinder_entry(o: np.ndarray, d: np.ndarray, cyl: np.ndarray):
    """Entry of rays into a vertical cylinder ``cx cy r z0 z1`` from outside.

    The solid is the infinite cylinder cut by the slab ``z0 <= z <= z1``: the ray enters at the
    later of the two entries and leaves at the earlier of the two exits.

    Returns
    -------
    t : (...,) ndarray
        inf where the ray misses or starts inside.
    cap : (...,) bool ndarray
        True where the ray enters through a flat end.
    """
    c0, c1 = _infinite_cylinder(o, d, cyl)
    z0, z1 = _slab(o[..., 2], d[..., 2], cyl[3], cyl[4])
    entry = np.maximum(c0, z0)
    leave = np.minimum(c1, z1)
    hit = (entry <= leave) & (entry > 0)
    return np.where(hit, entry, np.inf), z0 > c0


def point_segment_distance(x: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from points ``x`` to segments ``a``-``b`` (broadcast over leading axes)."""
    ab = b - a
    L2 = _dot(ab, ab)
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(L2 > 0, _dot(x - a, ab) / L2, 0.0)
    s = np.clip(s, 0.0, 1.0)
    gap = x - (a + s[..., None] * ab)
    return np.sqrt(_dot(gap, gap))


def closest_segment_points(p1: np.ndarray, q1: np.ndarray, p2: np.ndarray, q2: np.ndarray):
    """Closest points of segments ``p1``-``q1`` and ``p2``-``q2`` (Ericson, 5.1.9), broadcast.

    The first segment must not be degenerate; the second may be a point.

    Returns
    -------
    s, t : (...,) ndarray
        Parameters in [0, 1] of the closest points on the first and second segment.
    dist : (...,) ndarray
        Their distance.
    """
    d1 = q1 - p1
    d2 = q2 - p2
    r = p1 - p2
    a = _dot(d1, d1)
    e = _dot(d2, d2)
    f = _dot(d2, r)
    c = _dot(d1, r)
    b = _dot(d1, d2)
    denom = a * e - b * b
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(denom > 1e-12 * a * e, np.clip((b * f - c * e) / denom, 0.0, 1.0), 0.0)
        t = np.where(e > 0, (b * s + f) / e, 0.0)
        s = np.where((t < 0) | (e <= 0), np.clip(-c / a, 0.0, 1.0), s)
        s = np.where(t > 1, np.clip((b - c) / a, 0.0, 1.0), s)
    t = np.clip(t, 0.0, 1.0)
    gap = p1 + s[..., None] * d1 - (p2 + t[..., None] * d2)
    return s, t, np.sqrt(_dot(gap, gap))


def static_blocked(p: np.ndarray, q: np.ndarray, boxes: np.ndarray, cyls: np.ndarray) -> np.ndarray:
    """Whether a static object blocks the open segment from ``p`` to ``q`` (..., 3), broadcast."""
    p, q = np.broadcast_arrays(p, q)
    seg = q - p
    out = np.zeros(p.shape[:-1], dtype=bool)
    for box in boxes:
        near, far = _slab(p, seg, box[0::2], box[1::2])
        entry, leave = near.max(axis=-1), far.min(axis=-1)
        out |= (entry <= leave) & (entry > 0) & (entry < 1)
    for cx, cy, r, z0, z1 in cyls:
        # Clip the segment to the cylinder's height range, then measure in the floor plane.
        u0, u1 = _slab(p[..., 2], seg[..., 2], z0, z1)
        u0, u1 = np.maximum(u0, 0.0), np.minimum(u1, 1.0)
        some = u0 <= u1
        u0, u1 = np.where(some, u0, 0.0), np.where(some, u1, 0.0)
        a = p[..., :2] + u0[..., None] * seg[..., :2]
        b = p[..., :2] + u1[..., None] * seg[..., :2]
        out |= some & (point_segment_distance(np.array([cx, cy]), a, b) <= r)
    return out


def background_reference(
    origin: np.ndarray,
    dirs: np.ndarray,
    room: np.ndarray,
    boxes: np.ndarray,
    box_mat: np.ndarray,
    cyls: np.ndarray,
    cyl_mat: np.ndarray,
    lights: np.ndarray,
) -> dict[str, np.ndarray]:
    """The empty room through every pixel, as ``_background_pass`` computes it (less albedo).

    Parameters
    ----------
    origin : (3,) ndarray
    dirs : (H, W, 3) ndarray
        Unit ray directions.
    room, boxes, box_mat, cyls, cyl_mat
        As :class:`~humantrack.render.studio.scene.Scene`.
    lights : (S, 3) ndarray
        Light samples, row 0 the centre.

    Returns
    -------
    dict
        ``depth`` (H, W), ``points`` (H, W, 3) lifted 0.5 mm along the normal, ``normals``,
        ``materials`` (H, W) int, ``ndotl`` (H, W) and ``visibility`` (H, W).
    """
    o = np.broadcast_to(origin, dirs.shape)
    t, axis, high = room_exit(o, dirs, room)
    normal = np.zeros(dirs.shape)
    np.put_along_axis(normal, axis[..., None], np.where(high, -1.0, 1.0)[..., None], axis=-1)
    mat = np.where(axis == 2, np.where(high, _CEILING, _FLOOR), _WALL)
    for box, m in zip(boxes, box_mat, strict=True):
        tb, ax = box_entry(o, dirs, box)
        closer = tb < t
        face = np.zeros(dirs.shape)
        sign = -np.sign(np.take_along_axis(dirs, ax[..., None], axis=-1))
        np.put_along_axis(face, ax[..., None], sign, axis=-1)
        t = np.where(closer, tb, t)
        normal = np.where(closer[..., None], face, normal)
        mat = np.where(closer, m, mat)
    for cyl, m in zip(cyls, cyl_mat, strict=True):
        tc, cap = cylinder_entry(o, dirs, cyl)
        closer = tc < t
        hit = o + np.where(np.isfinite(tc), tc, 0.0)[..., None] * dirs
        radial = np.stack([hit[..., 0] - cyl[0], hit[..., 1] - cyl[1], 0.0 * hit[..., 2]], -1)
        radial /= np.maximum(np.linalg.norm(radial, axis=-1, keepdims=True), 1e-300)
        face = np.where(cap[..., None], np.array([0.0, 0.0, 1.0]), radial)
        t = np.where(closer, tc, t)
        normal = np.where(closer[..., None], face, normal)
        mat = np.where(closer, m, mat)
    surface = o + t[..., None] * dirs
    to_light = lights[0] - surface
    ndotl = np.maximum(_dot(normal, to_light) / np.linalg.norm(to_light, axis=-1), 0.0)
    points = surface + 0.5 * normal
    free = ~static_blocked(points[..., None, :], lights, boxes, cyls)
    visibility = np.where(ndotl > 0, free.mean(axis=-1), 0.0)
    return {
        "depth": t,
        "points": points,
        "normals": normal,
        "materials": mat,
        "ndotl": ndotl,
        "visibility": visibility,
    }


def person_mask_reference(
    origin: np.ndarray, dirs: np.ndarray, max_t: np.ndarray, caps: np.ndarray
) -> np.ndarray:
    """Pixels whose ray meets a capsule before ``max_t``: (H, W) bool.

    A ray segment ``origin``-``origin + max_t d`` meets capsule ``a b r`` iff the distance between
    the segment and the capsule's axis ``a``-``b`` is at most ``r``.
    """
    end = origin + max_t[..., None] * dirs
    _, _, dist = closest_segment_points(origin, end[..., None, :], caps[:, 0:3], caps[:, 3:6])
    return np.any(dist <= caps[:, 6], axis=-1)


def first_hit_reference(
    origin: np.ndarray,
    dirs: np.ndarray,
    max_t: np.ndarray,
    caps: np.ndarray,
    iterations: int = 64,
):
    """First capsule each ray meets before ``max_t``, by bisection.

    Along a ray, the distance to a capsule's axis segment is convex, so ``distance - r`` has one
    root between the ray's origin (outside every capsule) and the ray's closest approach to the
    axis; it is bracketed and bisected.

    Returns
    -------
    t : (H, W) ndarray
        Ray length to the first hit, inf where none.
    index : (H, W) int ndarray
        Row of the capsule hit, -1 where none.
    normal : (H, W, 3) ndarray
        Outward unit surface normal at the hit (zeros where none).
    """
    shape = dirs.shape[:-1]
    d = dirs.reshape(-1, 3)
    tmax = max_t.reshape(-1)
    a, b, r = caps[:, 0:3], caps[:, 3:6], caps[:, 6]
    s_close, _, dist = closest_segment_points(
        origin, origin + (tmax[:, None] * d)[:, None, :], a, b
    )
    pix, cap = np.nonzero(dist <= r)
    lo = np.zeros(len(pix))
    hi = s_close[pix, cap] * tmax[pix]
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        inside = point_segment_distance(origin + mid[:, None] * d[pix], a[cap], b[cap]) <= r[cap]
        hi = np.where(inside, mid, hi)
        lo = np.where(inside, lo, mid)
    t_all = np.full((len(d), len(caps)), np.inf)
    t_all[pix, cap] = hi
    index = np.argmin(t_all, axis=1)
    t = t_all[np.arange(len(d)), index]
    index = np.where(np.isfinite(t), index, -1)
    x = origin + np.where(np.isfinite(t), t, 0.0)[:, None] * d
    ab = b[index] - a[index]
    s = np.clip(_dot(x - a[index], ab) / np.maximum(_dot(ab, ab), 1e-300), 0.0, 1.0)
    normal = (x - a[index] - s[:, None] * ab) / r[index][:, None]
    normal[index < 0] = 0.0
    return t.reshape(shape), index.reshape(shape), normal.reshape(*shape, 3)


def shadow_reference(
    points: np.ndarray,
    ndotl: np.ndarray,
    vis_static: np.ndarray,
    person_mask: np.ndarray,
    caps: np.ndarray,
    lights: np.ndarray,
    boxes: np.ndarray,
    cyls: np.ndarray,
    chunk: int = 2048,
):
    """Fraction of the light the person hides from each room pixel, and what stays visible.

    A sample ``q`` of the light is hidden from ``p`` by the person iff the segment ``p``-``q`` comes
    within ``r`` of a capsule's axis segment, and by the room iff :func:`static_blocked`.

    Returns
    -------
    blocked : (H, W) ndarray
        ``vis_static`` minus the fraction of samples neither hides (0 where the pixel is the
        person, faces away from the light or is hidden from all of it by the room).
    visibility : (H, W) ndarray
        Fraction of samples neither hides (``vis_static`` where ``blocked`` is 0 by the above).
    """
    p_all = points.reshape(-1, 3)
    v_in = vis_static.reshape(-1)
    active = ~person_mask.reshape(-1) & (ndotl.reshape(-1) > 0) & (v_in > 0)
    blocked = np.zeros(len(p_all))
    vis = v_in.astype(np.float64).copy()
    idx = np.flatnonzero(active)
    for start in range(0, len(idx), chunk):
        sel = idx[start : start + chunk]
        p = p_all[sel][:, None, :]  # (n, 1, 3) against lights (S, 3)
        _, _, dist = closest_segment_points(
            p[:, :, None, :], lights[None, :, None, :], caps[:, 0:3], caps[:, 3:6]
        )
        by_person = np.any(dist <= caps[:, 6], axis=-1)
        by_room = static_blocked(
            np.broadcast_to(p, (len(sel), len(lights), 3)), lights, boxes, cyls
        )
        free = np.mean(~by_person & ~by_room, axis=-1)
        blocked[sel] = v_in[sel] - free
        vis[sel] = free
    return blocked.reshape(ndotl.shape), vis.reshape(ndotl.shape)


def mosaic_reference(
    radiance: np.ndarray,
    gain: float,
    lut: np.ndarray,
    read_var: float,
    shot_var: float,
    noise: np.ndarray,
) -> np.ndarray:
    """RGGB mosaic of ``radiance`` (H, W, 3) through the response ``lut``, with noise: (H, W) uint8.

    Channel per pixel: R where row and column are even, B where both are odd, G elsewhere. The
    response is ``numpy.interp`` of ``lut`` sampled at ``x = i / (len(lut) - 1)``; noise of
    variance ``read_var + shot_var * level`` scales the standard normal ``noise``.
    """
    h, w = noise.shape
    rows, cols = np.indices((h, w))
    channel = np.full((h, w), 1)
    channel[(rows % 2 == 0) & (cols % 2 == 0)] = 0
    channel[(rows % 2 == 1) & (cols % 2 == 1)] = 2
    x = np.take_along_axis(radiance, channel[..., None], axis=2)[..., 0] * gain
    k = len(lut) - 1
    level = np.interp(np.clip(x, 0.0, 1.0) * k, np.arange(k + 1), lut)
    level = level + np.sqrt(read_var + shot_var * level) * noise
    return np.clip(np.rint(level), 0, 255).astype(np.uint8)
