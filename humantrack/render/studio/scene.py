"""The studio's static room: floor, walls, ceiling and a few objects, with their materials.

Geometry is kept to what a ray caster intersects exactly: the room is the inside of an
axis-aligned box with the floor at z = 0; objects are axis-aligned boxes and vertical cylinders
standing on the floor near the walls (away from the capture area, so that the person's shadow
reaches the floor and walls rather than the objects). Materials are linear-RGB base colours with
procedural texture chosen per material in the kernels (tiles with grout on the floor, panels and
a dado rail on the walls, wood grain, drawer lines).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from humantrack.render.studio.config import PersonConfig, RoomConfig

__all__ = [
    "FLOOR",
    "WALL",
    "CEILING",
    "CABINET",
    "CRATE",
    "TABLE",
    "PILLAR",
    "SHIRT",
    "TROUSERS",
    "SKIN",
    "SHOES",
    "HAIR",
    "N_MATERIALS",
    "Scene",
    "build_scene",
    "surface_kind",
]

FLOOR, WALL, CEILING, CABINET, CRATE, TABLE, PILLAR = 0, 1, 2, 3, 4, 5, 6
SHIRT, TROUSERS, SKIN, SHOES, HAIR = 10, 11, 12, 13, 14
N_MATERIALS = 16

_STATIC_COLORS = {
    FLOOR: (0.42, 0.38, 0.33),
    WALL: (0.55, 0.58, 0.52),
    CEILING: (0.75, 0.75, 0.74),
    CABINET: (0.20, 0.27, 0.38),
    CRATE: (0.45, 0.30, 0.16),
    TABLE: (0.30, 0.20, 0.12),
    PILLAR: (0.50, 0.50, 0.48),
}


@dataclass(frozen=True)
class Scene:
    """Arrays the studio kernels read.

    Attributes
    ----------
    room : (6,) ndarray
        ``xmin, xmax, ymin, ymax, zmin, zmax`` of the room's inside, mm.
    boxes : (K, 6) ndarray
        Axis-aligned boxes, same layout as ``room``.
    box_materials : (K,) int64 ndarray
    cylinders : (M, 5) ndarray
        Vertical cylinders ``cx, cy, radius, z0, z1``.
    cylinder_materials : (M,) int64 ndarray
    colors : (N_MATERIALS, 3) ndarray
        Linear-RGB base colour of every material (static and clothing).
    tile_mm : float
        Floor tile side.
    """

    room: np.ndarray
    boxes: np.ndarray
    box_materials: np.ndarray
    cylinders: np.ndarray
    cylinder_materials: np.ndarray
    colors: np.ndarray
    tile_mm: float


def build_scene(room: RoomConfig, person: PersonConfig) -> Scene:
    """The room of ``room`` (its floor and wall colours) with the default objects, and the
    clothing colours of ``person``."""
    hx, hy = room.half_extent_mm
    box = np.array([-hx, hx, -hy, hy, 0.0, room.height_mm])
    boxes, box_mats, cyls, cyl_mats = [], [], [], []
    if room.objects:
        # A tall cabinet against the +y wall, a crate and a low table near the -y wall, a pillar
        # in a corner: all well outside the 3 m x 2 m capture area.
        boxes += [
            [-1400.0, -500.0, hy - 450.0, hy, 0.0, 1900.0],
            [2300.0, 2900.0, -hy + 100.0, -hy + 700.0, 0.0, 600.0],
            [-2600.0, -1400.0, -hy, -hy + 600.0, 0.0, 750.0],
        ]
        box_mats += [CABINET, CRATE, TABLE]
        cyls += [[-hx + 450.0, hy - 450.0, 220.0, 0.0, room.height_mm]]
        cyl_mats += [PILLAR]
    colors = np.zeros((N_MATERIALS, 3))
    for mat, rgb in _STATIC_COLORS.items():
        colors[mat] = rgb
    colors[FLOOR], colors[WALL] = room.floor_color, room.wall_color
    colors[SHIRT], colors[TROUSERS], colors[SKIN] = person.shirt, person.trousers, person.skin
    colors[SHOES], colors[HAIR] = person.shoes, person.hair
    return Scene(
        room=box,
        boxes=np.array(boxes, dtype=np.float64).reshape(-1, 6),
        box_materials=np.array(box_mats, dtype=np.int64),
        cylinders=np.array(cyls, dtype=np.float64).reshape(-1, 5),
        cylinder_materials=np.array(cyl_mats, dtype=np.int64),
        colors=colors,
        tile_mm=float(room.floor_tile_mm),
    )


def surface_kind(materials: np.ndarray) -> np.ndarray:
    """Name the surface behind each material id: "floor", "wall", "ceiling" or "object"."""
    names = np.array(["floor", "wall", "ceiling"] + ["object"] * (N_MATERIALS - 3))
    return names[np.asarray(materials)]
