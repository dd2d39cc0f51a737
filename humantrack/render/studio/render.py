"""Render studio frames: the room once per camera, then the person and its cast shadow per frame.

Image formation (linear RGB radiance, before the sensor of :mod:`~humantrack.render.studio.sensor`):
room surfaces reflect ``albedo * (ambient + key * cos(theta) * v)``, where theta is the angle
between the surface normal and the direction to the key light's centre and v the fraction of
points on the (spherical) key light visible from the surface point, past the static objects and
the person. The person reflects ``albedo * (ambient + key * cos(theta))``: shading, but no cast
shadow on the body itself. Shadows are therefore exact geometry: the set of room points from
which the person hides the light.

Ground truth per view: the person mask (pixels whose ray meets the person before the room) and
the cast-shadow mask (room pixels where the person hides at least half of the light's samples
and the surface faces the light).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from humantrack.camera import Camera
from humantrack.errors import InputError
from humantrack.render.studio import _render_kernels
from humantrack.render.studio.config import LightConfig, StudioConfig
from humantrack.render.studio.person import (
    CAPSULE_GROUPS,
    bounding_sphere,
    capsule_reference_vectors,
    capsule_spheres,
    group_spheres,
)
from humantrack.render.studio.scene import Scene, build_scene

__all__ = ["BackgroundLayers", "ViewRender", "StudioRenderer", "light_samples", "SHADOW_THRESHOLD"]

#: Fraction of the key light the person must hide for a room pixel to count as cast shadow.
SHADOW_THRESHOLD = 0.5


def light_samples(light: LightConfig) -> np.ndarray:
    """Points on the key light used for visibility, (S, 3) mm; row 0 is the centre.

    The other points are a Fibonacci lattice on the light's sphere, so penumbrae are smooth and
    deterministic.
    """
    centre = np.asarray(light.position_mm, dtype=np.float64)
    n = 1 if light.radius_mm <= 0 else max(int(light.samples), 1)
    if n == 1:
        return centre[None].copy()
    k = np.arange(n - 1) + 0.5
    z = 1.0 - 2.0 * k / (n - 1)
    phi = np.pi * (1.0 + 5.0**0.5) * k
    rho = np.sqrt(1.0 - z * z)
    pts = np.stack([rho * np.cos(phi), rho * np.sin(phi), z], axis=1) * light.radius_mm
    return np.ascontiguousarray(np.concatenate([centre[None], centre + pts]))


@dataclass(frozen=True)
class BackgroundLayers:
    """The empty room seen by one camera: what every pixel's ray meets.

    Attributes
    ----------
    depth : (H, W) ndarray
        Ray length to the room surface, mm.
    points : (H, W, 3) ndarray
        The surface point (lifted 0.5 mm off the surface), world mm.
    normals : (H, W, 3) ndarray
    materials : (H, W) int64 ndarray
        Material ids (:mod:`~humantrack.render.studio.scene`).
    albedo : (H, W, 3) ndarray
    ndotl : (H, W) ndarray
        Cosine factor towards the key light's centre (0 facing away).
    visibility : (H, W) ndarray
        Fraction of the light's samples the static objects leave visible.
    radiance : (H, W, 3) ndarray
        The lit empty room, linear RGB.
    """

    depth: np.ndarray
    points: np.ndarray
    normals: np.ndarray
    materials: np.ndarray
    albedo: np.ndarray
    ndotl: np.ndarray
    visibility: np.ndarray
    radiance: np.ndarray


@dataclass(frozen=True)
class ViewRender:
    """One camera's render of one instant: radiance and ground-truth masks.

    Attributes
    ----------
    radiance : (H, W, 3) ndarray
        Linear RGB.
    person : (H, W) bool ndarray
    shadow : (H, W) bool ndarray
        Cast shadow of the person on the room (never inside ``person``).
    blocked : (H, W) ndarray
        Fraction of the key light the person hides from each room pixel.
    """

    radiance: np.ndarray
    person: np.ndarray
    shadow: np.ndarray
    blocked: np.ndarray


def _camera_key(cam: Camera) -> tuple:
    """Cache key of a camera: its name, size and every calibration number.

    Not the name alone: ``cam.scaled(4)`` keeps the name, and rays or layers of another size
    would be read out of bounds by the kernels.
    """
    return (cam.name, tuple(cam.size), *(a.tobytes() for a in (cam.K, cam.dist, cam.R, cam.t)))


class StudioRenderer:
    """Renders the studio for a rig; the static room is traced once per camera.

    Parameters
    ----------
    cameras : list of Camera
    config : StudioConfig
    """

    def __init__(self, cameras: list[Camera], config: StudioConfig) -> None:
        self.cameras = list(cameras)
        self.config = config
        self.scene: Scene = build_scene(config.room, config.person)
        self.lights = light_samples(config.light)
        self.key = np.asarray(config.light.key, dtype=np.float64)
        self.ambient = np.asarray(config.light.ambient, dtype=np.float64)
        self._rays: dict[tuple, tuple[np.ndarray, np.ndarray]] = {}
        self._layers: dict[tuple, BackgroundLayers] = {}

    def _camera_rays(self, cam: Camera) -> tuple[np.ndarray, np.ndarray]:
        key = _camera_key(cam)
        if key not in self._rays:
            rows, cols = np.mgrid[0 : cam.height, 0 : cam.width].astype(np.float64)
            origins, dirs = cam.backproject(np.stack([cols, rows], axis=-1))
            if not np.all(np.isfinite(dirs)):
                raise InputError(f"camera {cam.name!r}: some pixels cannot be undistorted")
            self._rays[key] = (np.ascontiguousarray(origins[0, 0]), np.ascontiguousarray(dirs))
        return self._rays[key]

    def background(self, cam: Camera) -> BackgroundLayers:
        """The empty room as seen by ``cam`` (computed once per calibration, then cached)."""
        key = _camera_key(cam)
        if key in self._layers:
            return self._layers[key]
        origin, dirs = self._camera_rays(cam)
        sc = self.scene
        h, w = cam.height, cam.width
        depth = np.empty((h, w))
        points = np.empty((h, w, 3))
        normals = np.empty((h, w, 3))
        materials = np.empty((h, w), dtype=np.int64)
        albedo = np.empty((h, w, 3))
        ndotl = np.empty((h, w))
        vis = np.empty((h, w))
        _render_kernels._background_pass(
            origin, dirs, sc.room, sc.boxes, sc.box_materials, sc.cylinders,
            sc.cylinder_materials, sc.colors, sc.tile_mm, self.lights,
            depth, points, normals, materials, albedo, ndotl, vis,
        )  # fmt: skip
        radiance = albedo * (self.ambient + self.key * (ndotl * vis)[:, :, None])
        layers = BackgroundLayers(depth, points, normals, materials, albedo, ndotl, vis, radiance)
        self._layers[key] = layers
        return layers

    def render_view(
        self,
        cam: Camera,
        capsules: np.ndarray,
        materials: np.ndarray,
        groups: np.ndarray = CAPSULE_GROUPS,
    ) -> ViewRender:
        """Render one camera at one instant.

        Parameters
        ----------
        cam : Camera
        capsules : (C, 7) ndarray
            The person (:func:`~humantrack.render.studio.person.person_capsules`, one frame),
            or several people's capsules one after the other.
        materials : (C,) int64 ndarray
        groups : (G, 2) int ndarray
            Row ranges of the capsule groups (:data:`CAPSULE_GROUPS` for one person; with
            more people, each person's groups shifted by the rows before them).

        Returns
        -------
        ViewRender
            ``person`` is every person's mask.
        """
        caps = np.ascontiguousarray(capsules, dtype=np.float64)
        mats = np.ascontiguousarray(materials, dtype=np.int64)
        groups = np.ascontiguousarray(groups, dtype=np.int64)
        layers = self.background(cam)
        origin, dirs = self._camera_rays(cam)
        sphere = bounding_sphere(caps)
        spheres = group_spheres(caps, groups)
        h, w = cam.height, cam.width
        rgb = np.empty((h, w, 3))
        person = np.zeros((h, w), dtype=np.uint8)
        blocked = np.zeros((h, w))
        _render_kernels._person_pass(
            origin, dirs, layers.depth, caps, mats, capsule_reference_vectors(caps),
            groups, spheres, sphere,
            self.scene.colors, self.lights[0], self.key, self.ambient, rgb, person,
        )  # fmt: skip
        _render_kernels._shadow_pass(
            layers.points, layers.albedo, layers.ndotl, layers.visibility, person, caps,
            capsule_spheres(caps), groups, spheres, sphere,
            self.lights, float(self.config.light.radius_mm), self.scene.boxes,
            self.scene.cylinders, self.key, self.ambient, rgb, blocked,
        )  # fmt: skip
        mask = person.view(bool)
        shadow = (blocked >= SHADOW_THRESHOLD) & ~mask
        return ViewRender(rgb, mask, shadow, blocked)

    def first_hit_mask(
        self, cam: Camera, capsules: np.ndarray, first_rows: int, groups: np.ndarray
    ) -> np.ndarray:
        """Pixels whose ray meets one of the first ``first_rows`` capsules before any other
        capsule and before the room, (H, W) bool: the visible pixels of the first person
        when several are filmed together.

        The person pass of :meth:`render_view` is run with every capsule, shaded with
        ambient light only and a colour of 1 for the first person's capsules and 0 for the
        others, so a pixel is lit exactly where the nearest hit is the first person's.
        """
        caps = np.ascontiguousarray(capsules, dtype=np.float64)
        groups = np.ascontiguousarray(groups, dtype=np.int64)
        first, other = len(self.scene.colors), len(self.scene.colors) + 1
        colors = np.zeros((len(self.scene.colors) + 2, 3))
        colors[first] = 1.0
        mats = np.where(np.arange(len(caps)) < first_rows, first, other).astype(np.int64)
        layers = self.background(cam)
        origin, dirs = self._camera_rays(cam)
        rgb = np.zeros((cam.height, cam.width, 3))
        hit = np.zeros((cam.height, cam.width), dtype=np.uint8)
        _render_kernels._person_pass(
            origin, dirs, layers.depth, caps, mats, capsule_reference_vectors(caps),
            groups, group_spheres(caps, groups), bounding_sphere(caps),
            colors, self.lights[0], np.zeros(3), np.ones(3), rgb, hit,
        )  # fmt: skip
        return (hit > 0) & (rgb[:, :, 0] > 0.0)
