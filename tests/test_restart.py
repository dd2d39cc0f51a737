"""The restart of a lost track (humantrack.jobs.start.lost_track_restart): frames that show no
one give no restart and say so, so the tracker goes on (the restart on a frame that shows the
person is covered in tests/test_tracker.py through the tracker stage, and measured by
pipelines/benchmark_recovery.py)."""

from __future__ import annotations

import logging
from types import SimpleNamespace

import numpy as np

from humantrack.camera import humaneva_like_rig
from humantrack.config import TrackConfig
from humantrack.jobs.start import lost_track_restart
from humantrack.progress import LOGGER_NAME
from humantrack.tracking.apf import APFConfig
from humantrack.tracking.auto_start import default_shape
from humantrack.tracking.tracker import BodyTracker, TrackerConfig

RIG = humaneva_like_rig()


def _restart():
    """A restart hook on a 1700 mm default body and a quick filter."""
    shape = default_shape(1700.0)
    config = TrackConfig(tracker=TrackerConfig(apf=APFConfig(layers=2, particles=20)))
    tracker = BodyTracker(shape, RIG, config.tracker, np.random.default_rng(0))
    return shape, lost_track_restart(SimpleNamespace(cameras=RIG), tracker, config)


def test_blank_views_give_no_restart_and_a_warning(caplog):
    _, restart = _restart()
    blank = [np.zeros((c.height, c.width), bool) for c in RIG]
    with caplog.at_level(logging.WARNING, logger=LOGGER_NAME):
        assert restart(12, blank) is None
    text = caplog.text
    assert "frame 12: the track is lost" in text
    assert "frame 12: no restart, the automatic start found no one (silhouettes: 0 of 4 views" in (
        text
    )
