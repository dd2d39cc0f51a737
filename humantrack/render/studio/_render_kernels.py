"""Numba kernels of the studio's ray caster (wrapped by :mod:`humantrack.render.studio.render`).

Intersections (exact): the inside of the room box, axis-aligned boxes, vertical cylinders and
capsules (the person). Rays are ``o + t d`` with unit ``d``. Capsules are rows
``ax ay az bx by bz r``. The kernels trust their inputs.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from humantrack._jit import kernel

EPS = 1e-6
FLOOR, WALL, CEILING = 0, 1, 2
CABINET, CRATE, TABLE, PILLAR = 3, 4, 5, 6
SHIRT, TROUSERS, SKIN, SHOES, HAIR = 10, 11, 12, 13, 14


@kernel(inline="always")
def _hash3(i: int, j: int, k: int) -> float:
    """Deterministic pseudo-random value in [0, 1) for an integer lattice point."""
    h = (i * 73856093) ^ (j * 19349663) ^ (k * 83492791)
    h = (h ^ (h >> 13)) * 1274126177
    h = h ^ (h >> 16)
    return (h & 0xFFFFFF) / 16777216.0


@kernel
def _value_noise(x: float, y: float, k: int) -> float:
    """Smooth 2-D value noise in [0, 1) at cell coordinates (x, y), octave seed k."""
    ix = int(np.floor(x))
    iy = int(np.floor(y))
    fx = x - ix
    fy = y - iy
    sx = fx * fx * (3.0 - 2.0 * fx)
    sy = fy * fy * (3.0 - 2.0 * fy)
    a = _hash3(ix, iy, k)
    b = _hash3(ix + 1, iy, k)
    c = _hash3(ix, iy + 1, k)
    d = _hash3(ix + 1, iy + 1, k)
    return (a + (b - a) * sx) + ((c + (d - c) * sx) - (a + (b - a) * sx)) * sy


@kernel
def _texture(mat: int, u: float, v: float, w: float, tile: float) -> float:
    """Brightness factor of a material's texture at surface coordinates (mm)."""
    if mat == FLOOR:
        fu = u / tile - np.floor(u / tile)
        fv = v / tile - np.floor(v / tile)
        grout = 8.0 / tile
        if fu < grout or fv < grout:
            return 0.55
        tone = 0.88 + 0.24 * _hash3(int(np.floor(u / tile)), int(np.floor(v / tile)), 1)
        return tone * (0.9 + 0.2 * _value_noise(u / 35.0, v / 35.0, 2))
    if mat == WALL:
        # u runs along the wall, w is the height.
        if w < 110.0:
            return 0.45
        if 1000.0 < w < 1060.0:
            return 0.7
        seam = u / 1200.0 - np.floor(u / 1200.0)
        if seam < 0.006:
            return 0.75
        return 0.93 + 0.14 * _value_noise(u / 60.0, w / 60.0, 3)
    if mat == CEILING:
        return 0.95 + 0.05 * _value_noise(u / 80.0, v / 80.0, 4)
    if mat == CABINET:
        drawer = w / 320.0 - np.floor(w / 320.0)
        return 0.6 if drawer < 0.03 else 0.95 + 0.1 * _value_noise(u / 50.0, w / 50.0, 5)
    if mat == CRATE or mat == TABLE:
        grain = 0.5 + 0.5 * np.sin(u / 9.0 + 3.0 * _value_noise(u / 120.0, w / 30.0, 6))
        return 0.8 + 0.3 * grain
    if mat == PILLAR:
        return 0.85 + 0.3 * _value_noise(u / 25.0, w / 25.0, 7)
    if mat == SHIRT:
        stripe = u / 45.0 - np.floor(u / 45.0)
        return (0.75 if stripe < 0.3 else 1.0) * (0.92 + 0.16 * _value_noise(u / 8.0, v / 8.0, 8))
    if mat == TROUSERS:
        return 0.85 + 0.3 * _value_noise(u / 6.0, v / 6.0, 9)
    return 0.95 + 0.1 * _value_noise(u / 15.0, v / 15.0, 10)


@kernel
def _ray_room(o: np.ndarray, d: np.ndarray, room: np.ndarray) -> tuple[float, int, int]:
    """Exit of a ray from inside the room box: (t, axis 0-2, side 0 low / 1 high)."""
    best = np.inf
    axis = -1
    side = 0
    for a in range(3):
        if d[a] > EPS:
            t = (room[2 * a + 1] - o[a]) / d[a]
            s = 1
        elif d[a] < -EPS:
            t = (room[2 * a] - o[a]) / d[a]
            s = 0
        else:
            continue
        if t < best:
            best = t
            axis = a
            side = s
    return best, axis, side


@kernel
def _ray_box(o: np.ndarray, d: np.ndarray, box: np.ndarray) -> tuple[float, int, int]:
    """Entry of a ray into a box from outside: (t or inf, axis, side of the face hit)."""
    t0 = -np.inf
    t1 = np.inf
    axis = -1
    side = 0
    for a in range(3):
        lo = box[2 * a]
        hi = box[2 * a + 1]
        if abs(d[a]) < EPS:
            if o[a] < lo or o[a] > hi:
                return np.inf, -1, 0
            continue
        ta = (lo - o[a]) / d[a]
        tb = (hi - o[a]) / d[a]
        s = 0
        if ta > tb:
            ta, tb = tb, ta
            s = 1
        if ta > t0:
            t0 = ta
            axis = a
            side = s
        t1 = min(t1, tb)
    if t0 > t1 or t0 < EPS:
        return np.inf, -1, 0
    return t0, axis, side


@kernel
def _ray_cylinder(o: np.ndarray, d: np.ndarray, cyl: np.ndarray) -> tuple[float, int]:
    """First hit of a vertical cylinder ``cx cy r z0 z1`` from outside: (t or inf, 0 side/1 top)."""
    ox = o[0] - cyl[0]
    oy = o[1] - cyl[1]
    a = d[0] * d[0] + d[1] * d[1]
    best = np.inf
    part = 0
    if a > EPS:
        b = ox * d[0] + oy * d[1]
        c = ox * ox + oy * oy - cyl[2] * cyl[2]
        h = b * b - a * c
        if h >= 0.0:
            t = (-b - np.sqrt(h)) / a
            z = o[2] + t * d[2]
            if t > EPS and cyl[3] <= z <= cyl[4]:
                best = t
    if abs(d[2]) > EPS:
        for zc in (cyl[3], cyl[4]):
            t = (zc - o[2]) / d[2]
            if EPS < t < best:
                x = ox + t * d[0]
                y = oy + t * d[1]
                if x * x + y * y <= cyl[2] * cyl[2]:
                    best = t
                    part = 1
    return best, part


@kernel(inline="always")
def _ray_capsule(o: np.ndarray, d: np.ndarray, cap: np.ndarray) -> float:
    """First hit of a capsule from outside, or inf (after Quilez's closed form)."""
    bax = cap[3] - cap[0]
    bay = cap[4] - cap[1]
    baz = cap[5] - cap[2]
    oax = o[0] - cap[0]
    oay = o[1] - cap[1]
    oaz = o[2] - cap[2]
    r = cap[6]
    baba = bax * bax + bay * bay + baz * baz
    bard = bax * d[0] + bay * d[1] + baz * d[2]
    baoa = bax * oax + bay * oay + baz * oaz
    rdoa = d[0] * oax + d[1] * oay + d[2] * oaz
    oaoa = oax * oax + oay * oay + oaz * oaz
    a = baba - bard * bard
    b = baba * rdoa - baoa * bard
    c = baba * oaoa - baoa * baoa - r * r * baba
    h = b * b - a * c
    if h >= 0.0 and a > EPS:
        t = (-b - np.sqrt(h)) / a
        y = baoa + t * bard
        if 0.0 < y < baba and t > EPS:
            return t
        # End caps.
        if y <= 0.0:
            ocx, ocy, ocz = oax, oay, oaz
        else:
            ocx = o[0] - cap[3]
            ocy = o[1] - cap[4]
            ocz = o[2] - cap[5]
        b2 = d[0] * ocx + d[1] * ocy + d[2] * ocz
        c2 = ocx * ocx + ocy * ocy + ocz * ocz - r * r
        h2 = b2 * b2 - c2
        if h2 > 0.0:
            t = -b2 - np.sqrt(h2)
            if t > EPS:
                return t
    elif a <= EPS:
        # Ray parallel to the axis: only the end spheres can be hit first.
        best = np.inf
        for e in range(2):
            ocx = o[0] - cap[3 * e]
            ocy = o[1] - cap[3 * e + 1]
            ocz = o[2] - cap[3 * e + 2]
            b2 = d[0] * ocx + d[1] * ocy + d[2] * ocz
            h2 = b2 * b2 - (ocx * ocx + ocy * ocy + ocz * ocz - r * r)
            if h2 > 0.0:
                t = -b2 - np.sqrt(h2)
                if EPS < t < best:
                    best = t
        return best
    return np.inf


@kernel(inline="always")
def _segment_near_sphere(p: np.ndarray, q: np.ndarray, sphere: np.ndarray, pad: float) -> bool:
    """Whether the segment p-q passes within ``sphere[3] + pad`` of ``sphere[:3]``."""
    dx = q[0] - p[0]
    dy = q[1] - p[1]
    dz = q[2] - p[2]
    L2 = dx * dx + dy * dy + dz * dz
    s = ((sphere[0] - p[0]) * dx + (sphere[1] - p[1]) * dy + (sphere[2] - p[2]) * dz) / L2
    s = min(max(s, 0.0), 1.0)
    ex = p[0] + s * dx - sphere[0]
    ey = p[1] + s * dy - sphere[1]
    ez = p[2] + s * dz - sphere[2]
    rr = sphere[3] + pad
    return ex * ex + ey * ey + ez * ez <= rr * rr


@kernel
def _blocked_static(p: np.ndarray, q: np.ndarray, boxes: np.ndarray, cyls: np.ndarray) -> bool:
    """Whether a static object blocks the open segment from p to q."""
    d = q - p
    L = np.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
    d = d / L
    for k in range(boxes.shape[0]):
        t, _, _ = _ray_box(p, d, boxes[k])
        if t < L - 1.0:
            return True
    for k in range(cyls.shape[0]):
        t, _ = _ray_cylinder(p, d, cyls[k])
        if t < L - 1.0:
            return True
    return False


@kernel
def _blocked_person(p: np.ndarray, q: np.ndarray, caps: np.ndarray) -> bool:
    """Whether a capsule blocks the open segment from p to q."""
    d = q - p
    L = np.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
    d = d / L
    for k in range(caps.shape[0]):
        if _ray_capsule(p, d, caps[k]) < L:
            return True
    return False


@kernel(parallel=True)
def _background_pass(
    origin: np.ndarray,
    dirs: np.ndarray,
    room: np.ndarray,
    boxes: np.ndarray,
    box_mat: np.ndarray,
    cyls: np.ndarray,
    cyl_mat: np.ndarray,
    colors: np.ndarray,
    tile: float,
    lights: np.ndarray,
    out_t: np.ndarray,
    out_pos: np.ndarray,
    out_nrm: np.ndarray,
    out_mat: np.ndarray,
    out_albedo: np.ndarray,
    out_ndotl: np.ndarray,
    out_vis: np.ndarray,
) -> None:
    """Static surface seen through every pixel: depth, point, normal, material, albedo, the key
    light's cosine factor (towards the light centre ``lights[0]``) and the fraction of light
    samples (rows of ``lights``) the static objects leave visible."""
    h, w = out_t.shape
    n_light = lights.shape[0]
    for r in nb.prange(h):
        nrm = np.empty(3)
        pos = np.empty(3)
        for c in range(w):
            d = dirs[r, c]
            t, axis, side = _ray_room(origin, d, room)
            nrm[:] = 0.0
            nrm[axis] = -1.0 if side == 1 else 1.0
            if axis == 2:
                mat = FLOOR if side == 0 else CEILING
            else:
                mat = WALL
            for k in range(boxes.shape[0]):
                tb, ax, sd = _ray_box(origin, d, boxes[k])
                if tb < t:
                    t = tb
                    nrm[:] = 0.0
                    nrm[ax] = -1.0 if sd == 0 else 1.0
                    mat = box_mat[k]
            for k in range(cyls.shape[0]):
                tc, part = _ray_cylinder(origin, d, cyls[k])
                if tc < t:
                    t = tc
                    mat = cyl_mat[k]
                    if part == 1:
                        nrm[0] = 0.0
                        nrm[1] = 0.0
                        nrm[2] = 1.0
                    else:
                        px = origin[0] + t * d[0] - cyls[k, 0]
                        py = origin[1] + t * d[1] - cyls[k, 1]
                        rho = np.sqrt(px * px + py * py)
                        nrm[0] = px / rho
                        nrm[1] = py / rho
                        nrm[2] = 0.0
            for i in range(3):
                pos[i] = origin[i] + t * d[i]
            # Texture coordinates: along the surface, and the height for vertical surfaces.
            if abs(nrm[2]) > 0.5:
                tex = _texture(mat, pos[0], pos[1], pos[2], tile)
            elif abs(nrm[0]) > abs(nrm[1]):
                tex = _texture(mat, pos[1], pos[0], pos[2], tile)
            else:
                tex = _texture(mat, pos[0], pos[1], pos[2], tile)
            lx = lights[0, 0] - pos[0]
            ly = lights[0, 1] - pos[1]
            lz = lights[0, 2] - pos[2]
            ll = np.sqrt(lx * lx + ly * ly + lz * lz)
            ndotl = (nrm[0] * lx + nrm[1] * ly + nrm[2] * lz) / ll
            # Lift the point off its surface before shadow rays leave it.
            for i in range(3):
                pos[i] += 0.5 * nrm[i]
            visible = 0
            if ndotl > 0.0:
                for s in range(n_light):
                    if not _blocked_static(pos, lights[s], boxes, cyls):
                        visible += 1
            out_t[r, c] = t
            out_mat[r, c] = mat
            out_ndotl[r, c] = max(ndotl, 0.0)
            out_vis[r, c] = visible / n_light
            for i in range(3):
                out_pos[r, c, i] = pos[i]
                out_nrm[r, c, i] = nrm[i]
                out_albedo[r, c, i] = colors[mat, i] * tex


@kernel(parallel=True)
def _person_pass(
    origin: np.ndarray,
    dirs: np.ndarray,
    bg_t: np.ndarray,
    caps: np.ndarray,
    cap_mat: np.ndarray,
    cap_ref: np.ndarray,
    groups: np.ndarray,
    group_spheres: np.ndarray,
    sphere: np.ndarray,
    colors: np.ndarray,
    light: np.ndarray,
    key: np.ndarray,
    ambient: np.ndarray,
    out_rgb: np.ndarray,
    out_mask: np.ndarray,
) -> None:
    """Cast every pixel's ray at the person; where it is hit in front of the room, write the
    shaded person colour into ``out_rgb`` (H, W, 3) and 1 into ``out_mask``. ``cap_ref`` (C, 3)
    are unit vectors perpendicular to each capsule axis, for its texture's angle coordinate."""
    h, w = out_mask.shape
    for r in nb.prange(h):
        for c in range(w):
            d = dirs[r, c]
            # Quick reject: the ray misses the person's bounding sphere.
            ox = origin[0] - sphere[0]
            oy = origin[1] - sphere[1]
            oz = origin[2] - sphere[2]
            b = ox * d[0] + oy * d[1] + oz * d[2]
            if b * b - (ox * ox + oy * oy + oz * oz - sphere[3] * sphere[3]) < 0.0:
                continue
            best = bg_t[r, c]
            hit = -1
            for g in range(groups.shape[0]):
                gx = origin[0] - group_spheres[g, 0]
                gy = origin[1] - group_spheres[g, 1]
                gz = origin[2] - group_spheres[g, 2]
                gb = gx * d[0] + gy * d[1] + gz * d[2]
                gr = group_spheres[g, 3]
                if gb * gb - (gx * gx + gy * gy + gz * gz - gr * gr) < 0.0:
                    continue
                for k in range(groups[g, 0], groups[g, 1]):
                    t = _ray_capsule(origin, d, caps[k])
                    if t < best:
                        best = t
                        hit = k
            if hit < 0:
                continue
            cap = caps[hit]
            px = origin[0] + best * d[0]
            py = origin[1] + best * d[1]
            pz = origin[2] + best * d[2]
            bx = cap[3] - cap[0]
            by = cap[4] - cap[1]
            bz = cap[5] - cap[2]
            L2 = bx * bx + by * by + bz * bz
            s = ((px - cap[0]) * bx + (py - cap[1]) * by + (pz - cap[2]) * bz) / max(L2, EPS)
            s = min(max(s, 0.0), 1.0)
            nx = (px - cap[0] - s * bx) / cap[6]
            ny = (py - cap[1] - s * by) / cap[6]
            nz = (pz - cap[2] - s * bz) / cap[6]
            lx = light[0] - px
            ly = light[1] - py
            lz = light[2] - pz
            ll = np.sqrt(lx * lx + ly * ly + lz * lz)
            ndotl = max((nx * lx + ny * ly + nz * lz) / ll, 0.0)
            angle = np.arccos(
                min(
                    max(nx * cap_ref[hit, 0] + ny * cap_ref[hit, 1] + nz * cap_ref[hit, 2], -1.0),
                    1.0,
                )
            )
            mat = cap_mat[hit]
            tex = _texture(mat, s * np.sqrt(L2) + 1000.0 * hit, angle * cap[6], 0.0, 1.0)
            for i in range(3):
                out_rgb[r, c, i] = colors[mat, i] * tex * (ambient[i] + key[i] * ndotl)
            out_mask[r, c] = 1


@kernel(parallel=True)
def _shadow_pass(
    pos: np.ndarray,
    albedo: np.ndarray,
    ndotl: np.ndarray,
    vis_static: np.ndarray,
    person_mask: np.ndarray,
    caps: np.ndarray,
    cap_spheres: np.ndarray,
    groups: np.ndarray,
    group_spheres: np.ndarray,
    sphere: np.ndarray,
    lights: np.ndarray,
    light_radius: float,
    boxes: np.ndarray,
    cyls: np.ndarray,
    key: np.ndarray,
    ambient: np.ndarray,
    out_rgb: np.ndarray,
    out_blocked: np.ndarray,
) -> None:
    """Light the room pixels: ``out_rgb = albedo (ambient + key ndotl v)`` where v is the fraction
    of light samples visible past the static objects and the person. ``out_blocked`` receives the
    fraction of samples the person alone takes away (0 where it casts no shadow).

    ``cap_spheres`` (C, 4) bound each capsule and ``group_spheres`` (G, 4) each group of capsules
    ``groups[g, 0]:groups[g, 1]``; only capsules whose spheres come within the light's radius of
    the segment to the light's centre are tested against the samples."""
    h, w = ndotl.shape
    n_light = lights.shape[0]
    n_caps = caps.shape[0]
    for r in nb.prange(h):
        near = np.empty(n_caps, dtype=np.int64)
        d = np.empty(3)
        for c in range(w):
            if person_mask[r, c]:
                continue
            v = vis_static[r, c]
            lost = 0.0
            p = pos[r, c]
            if (
                ndotl[r, c] > 0.0
                and v > 0.0
                and _segment_near_sphere(p, lights[0], sphere, light_radius)
            ):
                n_near = 0
                for g in range(groups.shape[0]):
                    if _segment_near_sphere(p, lights[0], group_spheres[g], light_radius):
                        for k in range(groups[g, 0], groups[g, 1]):
                            if _segment_near_sphere(p, lights[0], cap_spheres[k], light_radius):
                                near[n_near] = k
                                n_near += 1
                if n_near > 0:
                    free = 0
                    for s in range(n_light):
                        q = lights[s]
                        dx = q[0] - p[0]
                        dy = q[1] - p[1]
                        dz = q[2] - p[2]
                        L = np.sqrt(dx * dx + dy * dy + dz * dz)
                        d[0] = dx / L
                        d[1] = dy / L
                        d[2] = dz / L
                        hit = False
                        for i in range(n_near):
                            if _ray_capsule(p, d, caps[near[i]]) < L:
                                hit = True
                                break
                        if not hit and (v >= 1.0 or not _blocked_static(p, q, boxes, cyls)):
                            free += 1
                    lost = v - free / n_light
                    v = free / n_light
            out_blocked[r, c] = lost
            for i in range(3):
                out_rgb[r, c, i] = albedo[r, c, i] * (ambient[i] + key[i] * ndotl[r, c] * v)
