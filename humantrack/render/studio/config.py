"""Every setting of the synthetic capture studio, with documented defaults, in one object.

The studio films real motion capture (CMU subject 02) with calibrated cameras in a textured room
lit by a key light that casts the person's shadow, then adds sensor noise, gain flicker and lossy
video compression. It is where every silhouette and tracking result of the project is measured,
so its defaults aim at a HumanEva-II-like capture: an indoor room, a few strong shadows on the
floor, mild noise, compressed video.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from humantrack import settings
from humantrack.fileio import atomic_write_text
from humantrack.io import toml_write
from humantrack.settings import setting

__all__ = [
    "RoomConfig",
    "LightConfig",
    "PersonConfig",
    "BystanderConfig",
    "SensorConfig",
    "StudioConfig",
]


@dataclass(frozen=True)
class RoomConfig:
    """The room: an axis-aligned box with a floor at z = 0, and some static objects.

    Attributes
    ----------
    half_extent_mm : (float, float)
        Half size of the room along world x and y (the floor spans +-x by +-y), mm. Default 4.2 m
        by 3.8 m, so the HumanEva-like cameras at about 4.3 m from the centre are inside.
    height_mm : float
        Ceiling height.
    floor_tile_mm : float
        Side of the floor tiles.
    objects : bool
        Place the default static objects (cabinet, crate, table-like box, pillar) near walls.
    floor_color : (float, float, float)
        Linear-RGB base colour (albedo) of the floor tiles; the default is a warm beige.
    wall_color : (float, float, float)
        Linear-RGB base colour of the walls; the default is a light grey-green.
    """

    half_extent_mm: tuple[float, float] = setting((4200.0, 3800.0), above=0.0)
    height_mm: float = setting(3200.0, above=0.0)
    floor_tile_mm: float = setting(600.0, above=0.0)
    objects: bool = True
    floor_color: tuple[float, float, float] = setting((0.42, 0.38, 0.33), low=0.0, high=1.0)
    wall_color: tuple[float, float, float] = setting((0.55, 0.58, 0.52), low=0.0, high=1.0)


@dataclass(frozen=True)
class LightConfig:
    """Key light (a sphere light, so shadows have soft edges) and ambient light.

    Attributes
    ----------
    position_mm : (float, float, float)
        Centre of the key light. Default high and off-centre, so the person's shadow falls
        across the floor and reaches a wall when the person is near it.
    radius_mm : float
        Radius of the light: 0 gives hard shadows, larger gives wider penumbrae (softness).
    samples : int
        Points on the light used for visibility (penumbra quality); 1 when ``radius_mm`` is 0.
    key : (float, float, float)
        Linear RGB irradiance of the key light at normal incidence.
    ambient : (float, float, float)
        Linear RGB ambient irradiance, everywhere. Shadow strength is set by the ratio
        ``ambient / (ambient + key)``: a fully shadowed floor keeps that fraction of its light.
    """

    position_mm: tuple[float, float, float] = setting((1800.0, -1400.0, 3000.0))
    radius_mm: float = setting(120.0, low=0.0)
    samples: int = setting(8, low=1)
    key: tuple[float, float, float] = setting((0.62, 0.60, 0.56), low=0.0)
    ambient: tuple[float, float, float] = setting((0.34, 0.34, 0.35), low=0.0)


@dataclass(frozen=True)
class PersonConfig:
    """Clothing of the filmed person (linear RGB albedos) and radius scale.

    The person is a union of capsules around the CMU skeleton's bones (see
    :mod:`humantrack.render.studio.person`), not the tracker's truncated-cone model.
    """

    shirt: tuple[float, float, float] = setting((0.55, 0.12, 0.10), low=0.0, high=1.0)
    trousers: tuple[float, float, float] = setting((0.10, 0.13, 0.22), low=0.0, high=1.0)
    skin: tuple[float, float, float] = setting((0.60, 0.42, 0.32), low=0.0, high=1.0)
    shoes: tuple[float, float, float] = setting((0.06, 0.06, 0.06), low=0.0, high=1.0)
    hair: tuple[float, float, float] = setting((0.08, 0.05, 0.03), low=0.0, high=1.0)
    radius_scale: float = setting(1.0, above=0.0)


@dataclass(frozen=True)
class BystanderConfig:
    """A second person, who walks through the back of the room and is not tracked.

    They are filmed like the tracked person (the same clothes, capsule body and shading, and
    they cast a shadow), but they are not in the ground truth. ``groundtruth/masks`` holds
    only the tracked person's visible pixels: where the bystander stands in front of the
    tracked person, those pixels are not the tracked person's. ``groundtruth/shadows`` holds
    the cast shadow of both (a shadow is background either way). The markers, states and shape
    are the tracked person's alone.

    Attributes
    ----------
    enabled : bool
        Film the bystander (off by default: the studio's clips have one person).
    clip : str
        The bundled CMU clip that moves them (``walk``, ``jog`` or ``balance``), placed as the
        tracked clip is, then turned and shifted.
    heading_deg : float
        Turn about the vertical axis of the placed clip (which travels along +x), degrees.
    centre_mm : (float, float)
        Where the middle of their path is on the floor, mm. The default, 3.4 m behind the
        capture area's centre, is seen by cameras C3 and C4 of the default rig (C1 and C2
        stand on that side of the room and do not see it).
    radius_scale : float
        Multiplies every radius of their body.
    """

    enabled: bool = False
    clip: str = setting("walk", choices=("walk", "jog", "balance"))
    heading_deg: float = setting(180.0, low=-360.0, high=360.0)
    centre_mm: tuple[float, float] = setting((0.0, 3400.0))
    radius_scale: float = setting(1.0, above=0.0)


@dataclass(frozen=True)
class SensorConfig:
    """What the camera does to the light: gain, response, noise, blur, compression.

    Attributes
    ----------
    exposure : float
        Linear gain before the response curve.
    gamma : float
        Display gamma of the response (pixel = 255 * (exposure * radiance) ** (1 / gamma)).
    optics_blur_sigma : float
        Gaussian blur of the lens and the sensor's anti-aliasing filter, pixels, applied before
        the Bayer mosaic (0 for none, which leaves false colour on sharp edges).
    noise_sigma : float
        Standard deviation of additive Gaussian read noise, 8-bit levels.
    shot_noise : float
        Signal-dependent noise: extra sigma of ``shot_noise * sqrt(level)`` levels.
    flicker_sigma : float
        Standard deviation of the per-frame, per-camera gain factor around 1.
    motion_blur_samples : int
        Sub-frame samples over the exposure (1 = no motion blur).
    exposure_fraction : float
        Fraction of the frame interval the shutter is open (for motion blur).
    codec : str
        FourCC of the OpenCV video writer (``MJPG`` is built into OpenCV and lossy).
    quality : int
        Encoder quality (0-100) for codecs that take one.
    """

    exposure: float = setting(1.0, above=0.0)
    gamma: float = setting(2.2, above=0.0)
    optics_blur_sigma: float = setting(0.5, low=0.0)
    noise_sigma: float = setting(2.0, low=0.0)
    shot_noise: float = setting(0.15, low=0.0)
    flicker_sigma: float = setting(0.01, low=0.0)
    motion_blur_samples: int = setting(1, low=1)
    exposure_fraction: float = setting(0.5, low=0.0, high=1.0)
    codec: str = "MJPG"
    quality: int = setting(85, low=0, high=100)


@dataclass(frozen=True)
class StudioConfig:
    """The whole studio: room, light, person, sensor, background plates.

    Attributes
    ----------
    plates : int
        Frames of the empty room written per camera as background plates.
    bystander : BystanderConfig
        A second, untracked person at the back of the room (off by default).
    """

    room: RoomConfig = field(default_factory=RoomConfig)
    light: LightConfig = field(default_factory=LightConfig)
    person: PersonConfig = field(default_factory=PersonConfig)
    sensor: SensorConfig = field(default_factory=SensorConfig)
    plates: int = setting(20, low=0)
    bystander: BystanderConfig = field(default_factory=BystanderConfig)

    def to_dict(self) -> dict[str, Any]:
        """Nested plain dict (for TOML)."""
        return settings.to_dict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any], path: Path | None = None) -> StudioConfig:
        """Inverse of :meth:`to_dict` (:func:`humantrack.settings.build`): an unknown key, a
        value of the wrong type or out of range is an error naming the dotted key."""
        return settings.build(cls, data, path=path)

    def write(self, path: str | Path) -> None:
        """Write as TOML."""
        atomic_write_text(path, toml_write.dumps(self.to_dict()))

    @classmethod
    def read(cls, path: str | Path) -> StudioConfig:
        """Read a TOML file written by :meth:`write` (any subset of settings)."""
        return settings.read(cls, path)
