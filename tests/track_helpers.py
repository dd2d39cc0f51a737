"""Shared by the track tests: one tiny studio sequence (rendered once into the session's cache)
and tiny tracker settings."""

from __future__ import annotations

from pathlib import Path

#: Tiny tracker settings: 2 layers x 30 particles, silhouettes compared at 1/4.
TINY = ["--set", "tracker.apf.layers=2", "--set", "tracker.apf.particles=30"]
FRAMES = 5


def small_sequence() -> Path:
    """A 5-frame studio jog (4 views): cached under $HUMANTRACK_CACHE, which the session's
    autouse fixture points at a temporary folder, so every test module shares one rendering."""
    from humantrack.jobs.studio import synthesize_default

    return synthesize_default(None, clips=("jog",), max_frames=FRAMES, record=False)[0]
