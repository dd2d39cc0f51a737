"""Named variations of the studio: other lights, materials, noise, rigs and bodies.

Each variation changes one aspect of the default studio (:class:`StudioConfig` and the
HumanEva-like 4-camera rig) so that a measurement made on it shows what that aspect does to the
silhouettes or the tracker. Nothing in the silhouette chain is tuned on them: they exist to test
that what the chain estimates from a sequence carries over.

=====================  ==============================================================
name                   what changes
=====================  ==============================================================
``default``            nothing (the studio every other measurement uses)
``light-low``          key light low and to the side: long shadows reaching the walls
``light-hard``         a point key light: hard shadow edges, no penumbra
``light-large``        a large key light (400 mm radius): wide penumbrae
``light-warm``         warm key light and bluish ambient: shadows change hue
``light-dim-ambient``  little ambient light: dark shadows (V ratio about 0.45)
``floor-dark``         dark grey floor and dark walls
``floor-blue``         blue floor and ochre walls
``noise-high``         3x read noise, 2.5x shot noise, 2x flicker, stronger compression
``rig-3``              3 cameras of 640 x 480 px on a ring, 120 degrees apart
``rig-6``              the 4 cameras plus 2 on the long walls
``body-light``         green shirt and beige trousers close to the floor's colour
``body-large``         a 20% wider body in a dark grey shirt
``body-slim``          a 15% slimmer body in white
=====================  ==============================================================
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from humantrack.camera import Camera, humaneva_like_rig
from humantrack.camera.rig import look_at
from humantrack.errors import InputError
from humantrack.render.studio.config import StudioConfig

__all__ = ["RIGS", "Variation", "variation", "variation_names", "rig_cameras"]

#: The camera rigs a variation can use.
RIGS = ("humaneva-4", "ring-3", "humaneva-6")


@dataclass(frozen=True)
class Variation:
    """A named studio: settings and a camera rig.

    Attributes
    ----------
    name : str
    description : str
    studio : StudioConfig
    rig : str
        One of :data:`RIGS` (:func:`rig_cameras`).
    """

    name: str
    description: str
    studio: StudioConfig
    rig: str = "humaneva-4"

    def cameras(self) -> list[Camera]:
        """The rig's cameras (:func:`rig_cameras`)."""
        return rig_cameras(self.rig)


def rig_cameras(rig: str) -> list[Camera]:
    """Cameras of a named rig.

    ``"humaneva-4"`` is :func:`~humantrack.camera.humaneva_like_rig`. ``"ring-3"`` is 3 cameras
    of 640 x 480 px, 4.0 m from the centre at azimuths 0, 120 and 240 degrees, 2.3 m high,
    focal length 360 px, without distortion. ``"humaneva-6"`` adds to the 4 cameras two on the
    long walls, 3.5 m from the centre at azimuths 90 and 270 degrees, 2.4 m high, 380 px. Every
    camera aims at (0, 0, 900) mm.

    Parameters
    ----------
    rig : str
        One of :data:`RIGS`.

    Returns
    -------
    list of Camera
    """
    if rig not in RIGS:
        raise InputError(f"expected a rig among {', '.join(RIGS)}, found {rig!r}", field="rig")
    target = (0.0, 0.0, 900.0)
    if rig == "humaneva-4":
        return humaneva_like_rig()
    if rig == "ring-3":
        cams = []
        for k, az in enumerate((0.0, 120.0, 240.0)):
            a = np.radians(az)
            pos = (4000.0 * np.cos(a), 4000.0 * np.sin(a), 2300.0)
            cams.append(look_at(f"R{k + 1}", pos, target, size=(640, 480), focal=360.0))
        return cams
    cams = humaneva_like_rig()
    for name, y in (("C5", 3500.0), ("C6", -3500.0)):
        cams.append(look_at(name, (0.0, y, 2400.0), target, focal=380.0))
    return cams


def _variations() -> dict[str, Variation]:
    base = StudioConfig()
    room, light, person, sensor = base.room, base.light, base.person, base.sensor
    rows = [
        ("default", "the default studio", base, "humaneva-4"),
        (
            "light-low",
            "key light low and to the side: long shadows reaching the walls",
            replace(base, light=replace(light, position_mm=(3300.0, 600.0, 1900.0))),
            "humaneva-4",
        ),
        (
            "light-hard",
            "a point key light: hard shadow edges",
            replace(base, light=replace(light, radius_mm=0.0, samples=1)),
            "humaneva-4",
        ),
        (
            "light-large",
            "a key light of 400 mm radius: wide penumbrae",
            replace(base, light=replace(light, radius_mm=400.0, samples=12)),
            "humaneva-4",
        ),
        (
            "light-warm",
            "warm key light, bluish ambient light",
            replace(base, light=replace(light, key=(0.72, 0.55, 0.36), ambient=(0.24, 0.30, 0.44))),
            "humaneva-4",
        ),
        (
            "light-dim-ambient",
            "little ambient light: dark shadows",
            replace(base, light=replace(light, key=(0.80, 0.78, 0.74), ambient=(0.16, 0.16, 0.17))),
            "humaneva-4",
        ),
        (
            "floor-dark",
            "dark grey floor, dark walls",
            replace(
                base,
                room=replace(room, floor_color=(0.12, 0.12, 0.11), wall_color=(0.25, 0.24, 0.22)),
            ),
            "humaneva-4",
        ),
        (
            "floor-blue",
            "blue floor, ochre walls",
            replace(
                base,
                room=replace(room, floor_color=(0.18, 0.28, 0.50), wall_color=(0.62, 0.48, 0.22)),
            ),
            "humaneva-4",
        ),
        (
            "noise-high",
            "3x read noise, 2.5x shot noise, 2x flicker, JPEG quality 70",
            replace(
                base,
                sensor=replace(
                    sensor, noise_sigma=6.0, shot_noise=0.4, flicker_sigma=0.02, quality=70
                ),
            ),
            "humaneva-4",
        ),
        ("rig-3", "3 cameras of 640 x 480 px on a ring", base, "ring-3"),
        ("rig-6", "the 4 cameras plus 2 on the long walls", base, "humaneva-6"),
        (
            "body-light",
            "green shirt, beige trousers close to the floor's colour",
            replace(
                base, person=replace(person, shirt=(0.15, 0.42, 0.18), trousers=(0.46, 0.40, 0.32))
            ),
            "humaneva-4",
        ),
        (
            "body-large",
            "a 20% wider body in a dark grey shirt",
            replace(base, person=replace(person, shirt=(0.10, 0.10, 0.11), radius_scale=1.2)),
            "humaneva-4",
        ),
        (
            "body-slim",
            "a 15% slimmer body in white",
            replace(
                base,
                person=replace(
                    person, shirt=(0.80, 0.80, 0.78), trousers=(0.75, 0.74, 0.70), radius_scale=0.85
                ),
            ),
            "humaneva-4",
        ),
    ]
    return {name: Variation(name, text, studio, rig) for name, text, studio, rig in rows}


_VARIATIONS = _variations()


def variation_names() -> tuple[str, ...]:
    """Names of every variation, ``"default"`` first."""
    return tuple(_VARIATIONS)


def variation(name: str) -> Variation:
    """The variation called ``name`` (see the module's table).

    Raises
    ------
    InputError
        For an unknown name, listing the known ones.
    """
    if name not in _VARIATIONS:
        raise InputError(
            f"expected a studio variation among {', '.join(_VARIATIONS)}, found {name!r}",
            field="variation",
        )
    return _VARIATIONS[name]
