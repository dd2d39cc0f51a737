"""The search ablation writes one row per run and one per frame (tiny settings)."""

from __future__ import annotations

import numpy as np
import pandas as pd

from humantrack.body.layout import MARKER_NAMES
from humantrack.jobs import search_ablation as ablation
from humantrack.jobs.studio import synthesize_default
from humantrack.tracking.apf import APFConfig

FRAMES = 3


def test_ablation_writes_runs_and_frames_that_agree(tmp_path, monkeypatch):
    def short(root, clips, record):  # the whole clip is the job's default; 3 frames here
        return synthesize_default(root, clips=clips, max_frames=FRAMES, record=record)

    monkeypatch.setattr(ablation, "synthesize_default", short)
    out = tmp_path / "abl"
    table = ablation.search_ablation(
        out, ["paper", "method4"], clips=("jog",), seeds=(0,), max_frames=FRAMES,
        apf=APFConfig(layers=2, particles=20), studio_root=tmp_path / "cache", log=lambda _: None,
    )  # fmt: skip
    runs = pd.read_csv(out / "ablation.csv")
    frames = pd.read_csv(out / "frames.csv")
    assert len(table) == len(runs) == 2
    assert len(frames) == 2 * FRAMES
    assert list(frames.columns[:9]) == [
        "clip", "variant", "seed", "frame", "error_mm", "cost", "truth_cost", "swapped",
        f"{MARKER_NAMES[0]}_mm",
    ]  # fmt: skip
    for _, run in runs.iterrows():
        mine = frames[frames["variant"] == run["variant"]]
        assert mine["frame"].tolist() == list(range(FRAMES))
        np.testing.assert_allclose(mine["error_mm"].mean(), run["mean_mm"], atol=1e-3)
        np.testing.assert_allclose(mine["cost"].mean(), run["cost"], atol=1e-3)
        np.testing.assert_allclose(mine["truth_cost"].mean(), run["truth_cost"], atol=1e-3)
        np.testing.assert_allclose(mine["swapped"].mean(), run["swap_share"], atol=1e-3)
        for m in MARKER_NAMES:
            np.testing.assert_allclose(mine[f"{m}_mm"].mean(), run[f"{m}_mm"], atol=1e-3)
        # the per-marker errors average to the HumanEva error of each frame
        per_frame = mine[[f"{m}_mm" for m in MARKER_NAMES]].mean(axis=1)
        np.testing.assert_allclose(per_frame, mine["error_mm"], atol=1e-3)
