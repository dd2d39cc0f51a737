"""The paper's experiment pipeline runs end to end and writes every output (tiny settings)."""

from __future__ import annotations

import cv2
import pandas as pd
from test_runner_and_recording import rrd_entities

from humantrack.config import METHODS
from humantrack.jobs.experiment import paper_experiment
from humantrack.tracking.apf import APFConfig


def test_paper_experiment_writes_table_figure_and_recording(tmp_path):
    out = tmp_path / "exp"
    result = paper_experiment(
        out,
        clips=("jog",),
        seeds=(0, 1),
        max_frames=3,
        apf=APFConfig(layers=2, particles=30),
        cache_root=tmp_path / "cache",
        log=lambda _: None,
    )
    errors = pd.read_csv(out / "errors.csv")
    assert len(errors) == len(METHODS) * 2 * 3
    assert (errors["error_mm"] >= 0).all()
    summary = pd.read_csv(out / "summary.csv")
    labels = {m.label for m in METHODS}  # the paper's three and method 4
    assert set(summary["method"]) == labels and (summary["seeds"] == 2).all()
    assert len(result.summary) == len(METHODS)
    image = cv2.imread(str(out / "error_jog.png"))
    assert image is not None and image.shape[2] == 3
    ents = rrd_entities(out / "experiment.rrd")
    assert "LineStrips3D:strips" in ents["/world/estimate/jog/method3/bones"]
    assert "Scalars:scalars" in ents["/metrics/error_mm/jog/method1"]
    assert "Scalars:scalars" in ents["/metrics/error_mm/jog/method4"]
