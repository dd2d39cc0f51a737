"""The synthetic capture studio: real motion capture filmed by calibrated cameras, with shadows."""

from humantrack.render.studio.config import (
    BystanderConfig,
    LightConfig,
    PersonConfig,
    RoomConfig,
    SensorConfig,
    StudioConfig,
)
from humantrack.render.studio.render import StudioRenderer, ViewRender
from humantrack.render.studio.synth import synthesize_clip, synthesize_clips

__all__ = [
    "BystanderConfig",
    "LightConfig",
    "PersonConfig",
    "RoomConfig",
    "SensorConfig",
    "StudioConfig",
    "StudioRenderer",
    "ViewRender",
    "synthesize_clip",
    "synthesize_clips",
]
