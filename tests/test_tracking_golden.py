"""Golden test: the paper's configuration tracks a short studio clip within a stated bound.

The studio renders a capsule person from motion capture (not the tracker's cone model), with
shadows, sensor noise and video compression; the tracker sees only the improved silhouettes.
"""

from __future__ import annotations

import numpy as np
import pytest

from humantrack.experiment import clip_silhouettes, track_clip
from humantrack.io.sequence import Sequence
from humantrack.jobs import synthesize_default
from humantrack.silhouette.config import SilhouetteConfig
from humantrack.tracking.apf import APFConfig

FRAMES = 20


@pytest.fixture(scope="module")
def jog():
    folder = synthesize_default(None, clips=("jog",), max_frames=FRAMES, record=False)[0]
    seq = Sequence(folder)
    return seq, clip_silhouettes(seq, SilhouetteConfig(), 4)


def test_paper_configuration_tracks_the_studio_jog_within_bound(jog):
    seq, sils = jog
    states, errors = track_clip(
        seq, sils["improved"], "equal", 0, APFConfig(), 4, None, sils["improved_first"][0]
    )
    assert states.shape == (FRAMES, 32) and np.all(np.isfinite(states))
    # Measured (python, this machine): 49.2 mm for seed 0, 37-55 mm over seeds 0-5; the old
    # Sigma without the radius fit gave about 80 mm, a lost track is well over 100.
    assert errors.mean() < 70.0, errors.round(1)
    again = track_clip(
        seq, sils["improved"], "equal", 0, APFConfig(), 4, None, sils["improved_first"][0]
    )[0]
    np.testing.assert_array_equal(states, again)  # one seed, bit-identical
