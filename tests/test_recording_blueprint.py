"""The recording of `humantrack track`, read back: rig, images, silhouettes, estimated body and
outlines, ground truth, particles on the `layer` timeline, series matching metrics.csv, and a
default blueprint."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
import rerun.chunk as rrc
from test_runner_and_recording import rrd_entities, rrd_frames
from track_helpers import FRAMES, TINY, small_sequence

from humantrack.cli import main


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("rec") / "run"
    assert main(["track", str(small_sequence()), "--out", str(out), *TINY]) == 0
    return out


def _series(path, entity: str) -> dict[int, float]:
    out = {}
    for chunk in rrc.RrdReader(path).stream().to_chunks():
        if chunk.entity_path == entity and "frame" in chunk.timeline_names:
            batch = chunk.to_record_batch()
            for frame, value in zip(
                batch.column("frame").to_pylist(),
                batch.column("Scalars:scalars").to_pylist(),
                strict=True,
            ):
                out[frame] = value[0]
    return out


def test_recording_holds_every_kind_of_entity(run):
    rec = run / "track.rrd"
    ents = rrd_entities(rec)
    for cam in ("C1", "C2", "C3", "C4"):
        image = f"/world/{cam}/image"
        assert "Pinhole:image_from_camera" in ents[image]
        assert "EncodedImage:blob" in ents[image]  # JPEG-compressed frames
        for stage in ("shadow", "improved"):
            assert "EncodedImage:blob" in ents[f"{image}/silhouette/{stage}"]
        assert "EncodedImage:blob" in ents[f"{image}/truth"]
        assert "LineStrips2D:strips" in ents[f"{image}/estimate/outline"]
        assert "LineStrips2D:strips" in ents[f"{image}/estimate/skeleton"]
        assert "LineStrips2D:strips" in ents[f"{image}/ground_truth"]
        assert "Scalars:scalars" in ents[f"/metrics/theta/{cam}"]
        assert "Scalars:scalars" in ents[f"/metrics/error_2d_px/{cam}"]
    assert "Capsules3D:lengths" in ents["/world/estimate/body"]
    assert "LineStrips3D:strips" in ents["/world/estimate/skeleton/bones"]
    assert "LineStrips3D:strips" in ents["/world/ground_truth/bones"]
    assert "Points3D:positions" in ents["/world/estimate/particles"]
    assert rrd_frames(rec, "/world/estimate/body") == set(range(FRAMES))


def test_particles_of_every_layer_are_on_the_layer_timeline(run):
    layers = set()
    for chunk in rrc.RrdReader(run / "track.rrd").stream().to_chunks():
        if chunk.entity_path == "/world/estimate/particles":
            assert "layer" in chunk.timeline_names
            layers.update(chunk.to_record_batch().column("layer").to_pylist())
    assert layers == set(range(2 * FRAMES))  # 2 layers per frame


def test_error_series_matches_metrics_csv(run):
    metrics = pd.read_csv(run / "metrics.csv")
    series = _series(run / "track.rrd", "/metrics/error_3d_mm")
    assert sorted(series) == list(metrics["frame"])
    recorded = np.array([series[f] for f in metrics["frame"]])
    np.testing.assert_allclose(recorded, metrics["error_3d_mm"], rtol=1e-5)
    theta = _series(run / "track.rrd", "/metrics/theta/C1")
    views = pd.read_csv(run / "views.csv")
    np.testing.assert_allclose([theta[f] for f in views["frame"]], views["theta_C1"], rtol=1e-5)


def test_recording_carries_a_default_blueprint(run):
    reader = rrc.RrdReader(run / "track.rrd")
    assert len(reader.recordings()) == 1 and len(reader.blueprints()) == 1
    blueprint = reader.stream(store=reader.blueprints()[0]).to_chunks()
    paths = {c.entity_path for c in blueprint}
    assert any("container" in p for p in paths) and any("view" in p for p in paths)


def test_recording_in_parts_holds_every_frame_once_with_the_rig_in_each(tmp_path):
    out = tmp_path / "parts"
    args = ["--set", "output.recording_part_frames=2", "--set", "output.record_images=false"]
    assert main(["track", str(small_sequence()), "--out", str(out), *TINY, *args]) == 0
    parts = sorted(out.glob("track*.rrd"))
    assert [p.name for p in parts] == [
        "track.part000002.rrd",
        "track.part000004.rrd",
        "track.rrd",
    ]
    metrics = pd.read_csv(out / "metrics.csv")
    series = {}
    for part in parts:
        assert "Pinhole:image_from_camera" in rrd_entities(part)["/world/C1/image"]
        got = _series(part, "/metrics/error_3d_mm")
        assert not set(got) & set(series)  # no frame in two parts
        series.update(got)
    assert sorted(series) == list(range(FRAMES))
    np.testing.assert_allclose(
        [series[t] for t in range(FRAMES)], metrics["error_3d_mm"], rtol=1e-5
    )  # the CSV keeps 4 decimals
