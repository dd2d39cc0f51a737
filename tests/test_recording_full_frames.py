"""`output.record_full_frames`: with a working size smaller than the frames, the track
recording holds every camera's full-size frame under a full-size pinhole, and the tracking is
the same with it on or off; the recording's layout shows each camera's silhouettes beside its
frame."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
import rerun.chunk as rrc
from test_runner_and_recording import rrd_entities, rrd_frames
from track_helpers import FRAMES, TINY, small_sequence

from humantrack.cli import main
from humantrack.io.sequence import Sequence

WORK = ["--set", "run.working_size=328"]  # the studio's 656 x 490 frames become 328 x 245
CAMS = ("C1", "C2", "C3", "C4")


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("full")
    out = {}
    for on in (True, False):
        run = root / ("on" if on else "off")
        flag = ["--set", f"output.record_full_frames={'true' if on else 'false'}"]
        assert main(["track", str(small_sequence()), "--out", str(run), *TINY, *WORK, *flag]) == 0
        out[on] = run
    return out


def _static(path, entity: str, column: str) -> list:
    for chunk in rrc.RrdReader(path).stream().to_chunks():
        if chunk.entity_path == entity and not chunk.timeline_names:
            batch = chunk.to_record_batch()
            if column in batch.schema.names:
                return batch.column(column).to_pylist()[0]
    raise AssertionError(f"no static {column} at {entity}")


def _frames(path, entity: str) -> dict[int, np.ndarray]:
    """Frame -> the decoded JPEG logged at ``entity`` (H, W, 3) RGB."""
    out = {}
    for chunk in rrc.RrdReader(path).stream().to_chunks():
        if chunk.entity_path == entity and "frame" in chunk.timeline_names:
            batch = chunk.to_record_batch()
            if "EncodedImage:blob" not in batch.schema.names:
                continue
            for frame, blob in zip(
                batch.column("frame").to_pylist(),
                batch.column("EncodedImage:blob").to_pylist(),
                strict=True,
            ):
                data = np.asarray(blob[0], dtype=np.uint8)
                out[frame] = cv2.imdecode(data, cv2.IMREAD_COLOR)[:, :, ::-1]
    return out


def test_the_full_size_frames_are_recorded_at_their_size_under_a_full_size_pinhole(runs):
    rec = runs[True] / "track.rrd"
    seq = Sequence(small_sequence(), working_size=328)
    full = {c.name: c for c in seq.full_cameras}
    work = {c.name: c for c in seq.cameras}
    truth = list(seq.full_frames(0, 2))
    for cam in CAMS:
        assert full[cam].size == (656, 490) and work[cam].size == (328, 245)
        entity = f"/world/{cam}/full"
        assert _static(rec, entity, "Pinhole:resolution") == [[656.0, 490.0]]
        k = np.asarray(_static(rec, entity, "Pinhole:image_from_camera")[0]).reshape(3, 3).T
        np.testing.assert_allclose(k, full[cam].K, rtol=1e-6)  # Rerun stores it by columns
        image = f"/world/{cam}/image"
        assert _static(rec, image, "Pinhole:resolution") == [[328.0, 245.0]]
        frames = _frames(rec, entity)
        assert sorted(frames) == list(range(FRAMES))
        assert {f.shape for f in frames.values()} == {(490, 656, 3)}
        assert {f.shape for f in _frames(rec, image).values()} == {(245, 328, 3)}
        for t in (0, 1):  # the file's own frame, JPEG-compressed at quality 75
            diff = np.abs(frames[t].astype(int) - truth[t].images[cam].astype(int))
            assert diff.mean() < 3.0
        # the overlays stay at the working size, under the working-size pinhole
        assert rrd_frames(rec, f"{image}/silhouette/improved") == set(range(FRAMES))
        assert not [e for e in rrd_entities(rec) if e.startswith(f"{entity}/")]


def test_without_the_setting_no_full_size_frame_is_recorded(runs):
    ents = rrd_entities(runs[False] / "track.rrd")
    assert not [e for e in ents if "/full" in e]
    for cam in CAMS:
        assert "EncodedImage:blob" in ents[f"/world/{cam}/image"]


def test_the_tracking_is_the_same_with_and_without_the_full_size_frames(runs):
    for name in ("joints.csv", "poses.csv", "views.csv", "metrics.csv", "joints.trc"):
        on, off = (runs[k] / name for k in (True, False))
        assert on.read_bytes() == off.read_bytes(), name
    sizes = {k: (runs[k] / "track.rrd").stat().st_size for k in runs}
    assert sizes[True] > sizes[False]


def _views(path) -> dict[str, dict]:
    """Display name -> the view's class, origin and contents query, from the blueprint."""
    reader = rrc.RrdReader(path)
    views: dict[str, dict] = {}
    for chunk in reader.stream(store=reader.blueprints()[0]).to_chunks():
        batch = chunk.to_record_batch()
        key = chunk.entity_path.removesuffix("/ViewContents")
        for name in batch.schema.names:
            if name.startswith(("ViewBlueprint:", "ViewContents:")):
                views.setdefault(key, {})[name.split(":")[1]] = batch.column(name).to_pylist()[0]
    return {v["display_name"][0]: v for v in views.values() if "display_name" in v}


def test_the_layout_shows_the_silhouettes_beside_the_frames_and_the_full_size_frames(runs):
    for on, run in runs.items():
        views = _views(run / "track.rrd")
        for cam in CAMS:
            frame, masks = views[cam], views[f"{cam} silhouettes"]
            assert frame["space_origin"] == masks["space_origin"] == [f"world/{cam}/image"]
            assert "- $origin/silhouette/**" in frame["query"]
            assert masks["query"] == ["+ $origin/silhouette/**"]
            full = views.get(f"{cam} 656 x 490")
            assert (full is not None) == on
            if on:
                assert full["space_origin"] == [f"world/{cam}/full"]
        rig = views["rig, body and particles"]["query"]
        assert ("- world/C1/full/**" in rig) == on


def test_the_frame_is_drawn_below_the_masks(runs):
    rec = runs[True] / "track.rrd"
    assert _static(rec, "/world/C1/image", "EncodedImage:draw_order") == [-10.0]
    for chunk in rrc.RrdReader(rec).stream().to_chunks():
        if chunk.entity_path == "/world/C1/image/silhouette/improved":
            orders = chunk.to_record_batch().column("EncodedImage:draw_order").to_pylist()
            assert all(o == [0.0] for o in orders)
