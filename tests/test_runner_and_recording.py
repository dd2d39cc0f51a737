"""The runner's dataflow and the Rerun recording it writes; the interim demo end to end."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import rerun.chunk as rrc

from humantrack.camera import humaneva_like_rig
from humantrack.cli import main
from humantrack.pipeline.runner import FramePacket, RunContext, Runner
from humantrack.pipeline.stages import ModelRenderStage, ground_truth_packets
from humantrack.record.rerun_sink import RerunSink


def rrd_entities(path: Path) -> dict[str, set[str]]:
    """Entity path -> component columns logged there, read back from an .rrd file."""
    out: dict[str, set[str]] = {}
    for chunk in rrc.RrdReader(path).stream().to_chunks():
        names = chunk.to_record_batch().schema.names
        out.setdefault(chunk.entity_path, set()).update(n for n in names if ":" in n)
    return out


def rrd_frames(path: Path, entity: str) -> set[int]:
    """Values of the ``frame`` timeline at which ``entity`` has data."""
    frames: set[int] = set()
    for chunk in rrc.RrdReader(path).stream().to_chunks():
        if chunk.entity_path == entity and "frame" in chunk.timeline_names:
            frames.update(chunk.to_record_batch().column("frame").to_pylist())
    return frames


class Recorder:
    def __init__(self) -> None:
        self.events: list[str] = []

    def open(self, context: RunContext) -> None:
        self.events.append(f"open {context.name}")

    def write(self, packet: FramePacket) -> None:
        self.events.append(f"write {packet.index} {packet.data.get('double')}")

    def close(self) -> None:
        self.events.append("close")


class Double:
    def process(self, packet: FramePacket) -> None:
        packet.data["double"] = 2 * packet.index


class Fails:
    def process(self, packet: FramePacket) -> None:
        if packet.index == 2:
            raise RuntimeError("stage failed on frame 2")


def test_runner_runs_stages_in_order_then_sinks():
    ctx = RunContext("toy", [], 60.0, 3)
    sink = Recorder()
    summary = Runner(ctx, (FramePacket(i) for i in range(3)), [Double()], [sink]).run()
    assert summary.frames == 3
    assert sink.events == ["open toy", "write 0 0", "write 1 2", "write 2 4", "close"]


def test_runner_closes_sinks_when_a_stage_fails():
    sink = Recorder()
    runner = Runner(
        RunContext("toy", [], 60.0, 5), (FramePacket(i) for i in range(5)), [Fails()], [sink]
    )
    with pytest.raises(RuntimeError, match="frame 2"):
        runner.run()
    assert sink.events == ["open toy", "write 0 None", "write 1 None", "close"]


def test_runner_refuses_objects_that_are_not_stages():
    with pytest.raises(TypeError, match="not a stage"):
        Runner(RunContext("toy", [], 60.0, 1), [], stages=[object()])


def test_rerun_sink_records_rig_skeleton_and_model(retargeted, tmp_path):
    clip = retargeted["jog"]
    cams = humaneva_like_rig()
    path = tmp_path / "rec.rrd"
    ctx = RunContext("jog", cams, 60.0, 4)
    Runner(
        ctx,
        ground_truth_packets(clip, stop=4),
        stages=[ModelRenderStage(clip.shape, cams, scale=4)],
        sinks=[RerunSink(path)],
    ).run()
    ents = rrd_entities(path)
    for cam in cams:
        assert {"Transform3D:translation", "Transform3D:mat3x3"} <= ents[f"/world/{cam.name}"]
        assert "Pinhole:image_from_camera" in ents[f"/world/{cam.name}/image"]
        assert "SegmentationImage:buffer" in ents[f"/world/{cam.name}/image/model"]
        assert "LineStrips2D:strips" in ents[f"/world/{cam.name}/image/ground_truth"]
    assert "LineStrips3D:strips" in ents["/world/ground_truth/bones"]
    assert rrd_frames(path, "/world/ground_truth/markers") == {0, 1, 2, 3}


def test_rerun_sink_keeps_frames_written_before_a_failure(retargeted, tmp_path):
    clip = retargeted["walk"]
    path = tmp_path / "partial.rrd"
    runner = Runner(
        RunContext("walk", humaneva_like_rig(), 60.0, 5),
        ground_truth_packets(clip, stop=5),
        stages=[Fails()],
        sinks=[RerunSink(path)],
    )
    with pytest.raises(RuntimeError):
        runner.run()
    assert rrd_frames(path, "/world/ground_truth/markers") == {0, 1}


def test_model_render_stage_draws_every_view(retargeted):
    clip = retargeted["balance"]
    cams = humaneva_like_rig()
    packet = next(ground_truth_packets(clip))
    packet.data["gt_state"] = packet.data["gt_state"].copy()
    packet.data["gt_state"][:2] = 0.0  # stand at the centre of the capture area
    ModelRenderStage(clip.shape, cams, scale=2).process(packet)
    for cam in cams:
        labels = packet.data["model_labels"][cam.name]
        assert labels.shape == (cam.height // 2, cam.width // 2)
        assert np.count_nonzero(labels) > 500


def test_demo_command_films_tracks_four_methods_and_records(tmp_path, capsys):
    out, cache = tmp_path / "demo", tmp_path / "cache"
    args = ["demo", "--quick", "--out", str(out), "--cache", str(cache), "--frames", "3"]
    assert main(args) == 0
    printed = capsys.readouterr().out
    assert "rerun " in printed and "jog" in printed and "4 improved + adaptive + search" in printed
    assert (cache / "jog-first3" / "sequence.toml").is_file()  # a short render has its own folder
    for name in ("errors.csv", "summary.csv", "error_jog.png", "jog.rrd"):
        assert (out / name).is_file(), name
    for k in (1, 2, 3, 4):
        assert (out / "jog" / f"method{k}" / "metrics.csv").is_file()
    # the paper's methods run the paper's filter; method 4 adds the search
    for k, rounds in ((1, 0), (2, 0), (3, 0), (4, 20)):
        config = (out / "jog" / f"method{k}" / "config.toml").read_text(encoding="utf-8")
        assert f"refine_iterations = {rounds}\n" in config, k
    rec = out / "jog.rrd"
    assert rrd_frames(rec, "/world/ground_truth/markers") == {0, 1, 2}
    ents = rrd_entities(rec)
    assert "EncodedImage:blob" in ents["/world/C1/image/truth"]
    for k in (1, 2, 3, 4):
        assert "Capsules3D:lengths" in ents[f"/world/method{k}/body"]
        assert "Scalars:scalars" in ents[f"/metrics/error_3d_mm/method{k}"]


def test_demo_refuses_an_unknown_clip(capsys):
    with pytest.raises(SystemExit):
        main(["demo", "--clips", "swim"])
    assert "unknown clip" in capsys.readouterr().err


@pytest.mark.slow
def test_demo_quick_end_to_end(tmp_path, capsys):
    """`humantrack demo --quick` exactly as a user runs it (about 30 s with the studio cached)."""
    out = tmp_path / "demo"
    assert main(["demo", "--quick", "--out", str(out), "--cache", str(tmp_path / "cache")]) == 0
    printed = capsys.readouterr().out
    assert "20 frames" in printed and f"rerun {out / 'jog.rrd'}" in printed
    assert len(pd.read_csv(out / "errors.csv")) == 4 * 20
