"""Peers' 3-D keypoints as our markers (Pose2Sim's TRC, anipose's CSV, our own TRC), the marker
map, and `humantrack evaluate RUN --reference PEER`."""

from __future__ import annotations

import tomllib
import warnings
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import rerun.chunk as rrc

from humantrack.body.layout import MARKER_NAMES
from humantrack.camera import read_qca, write_calibration_toml
from humantrack.cli import main
from humantrack.errors import InputError
from humantrack.io.reference import (
    canonical_name,
    map_to_markers,
    read_anipose_csv,
    read_reference,
    read_trc,
)
from humantrack.io.tables import joint_columns, read_joints_csv, write_joints_csv
from humantrack.metrics import marker_agreement
from humantrack.pipeline.tables import write_trc

DEMO = Path(__file__).resolve().parents[1] / "data" / "pose2sim-demo"
STATIC = DEMO / "static" / "pose-3d" / "static_pose2sim_filt_butterworth.trc"
M = {name: i for i, name in enumerate(MARKER_NAMES)}


def test_pose2sims_static_trial_is_a_standing_person_in_our_world():
    peer = read_trc(STATIC)
    assert peer.rate == 60.0 and list(peer.frames) == list(range(12))
    assert peer.names[:3] == ("RHip", "RKnee", "RAnkle") and len(peer.names) == 21
    # First row, RHip: TRC (X, Y, Z) = (-0.08059, 0.86970, 0.07616) m = world (y, z, x).
    np.testing.assert_allclose(peer.points[0, 0], [76.164, -80.589, 869.695], atol=1e-3)
    mapped = map_to_markers(peer)
    assert mapped.missing == [] and mapped.sources["pelvis"] == ("RHip", "LHip")
    assert mapped.sources["thorax"] == ("Neck",) and mapped.sources["head"] == ("Head",)
    z = mapped.markers[:, :, 2]
    # Feet near the floor: the calibration's z = 0 is the floor, and a detector's toe and heel
    # keypoints sit on the foot's surface, 2-6 cm above the sole, give or take the
    # triangulation's few centimetres: the lowest keypoint is within -3 to +10 cm of z = 0.
    lowest = np.min(peer.points[:, :, 2], axis=1)
    assert np.all((lowest > -30) & (lowest < 100)), lowest
    assert np.all((z[:, M["ankle_l"]] > 40) & (z[:, M["ankle_l"]] < 200))
    # Standing, head up: 1.5-1.9 m from the lowest keypoint to the top of the head.
    stature = z[:, M["head"]] - lowest
    assert np.all((stature > 1500) & (stature < 1900)), stature
    for upper, lower in (("head", "thorax"), ("thorax", "pelvis"), ("pelvis", "knee_l")):
        assert np.all(z[:, M[upper]] > z[:, M[lower]] + 200), (upper, lower)
    assert np.all(z[:, M["knee_r"]] > z[:, M["ankle_r"]] + 200)
    # The pelvis is above the feet, not beside them.
    feet = mapped.markers[:, [M["ankle_l"], M["ankle_r"]], :2].mean(axis=1)
    assert np.all(np.linalg.norm(mapped.markers[:, M["pelvis"], :2] - feet, axis=1) < 250)


@pytest.mark.parametrize("axes", ["y_up", "z_up"])
def test_our_trc_reads_back(tmp_path, axes, rng):
    joints = rng.normal(0, 500, (4, 15, 3)) + [0, 0, 1000]
    write_joints_csv(tmp_path / "joints.csv", joints, np.arange(3, 7))
    assert write_trc(tmp_path / "j.trc", tmp_path / "joints.csv", 50.0, axes=axes) == 4
    lines = (tmp_path / "j.trc").read_text().splitlines()
    assert lines[2].split("\t")[4] == "mm"
    first = [float(v) for v in lines[6].split("\t")[2:5]]
    expected = joints[0, 0][[1, 2, 0]] if axes == "y_up" else joints[0, 0]
    np.testing.assert_allclose(first, expected, atol=1e-4)
    back = read_trc(tmp_path / "j.trc", axes)
    assert list(back.frames) == [3, 4, 5, 6] and back.rate == 50.0 and back.names == MARKER_NAMES
    np.testing.assert_allclose(back.points, joints, atol=1e-4)
    mapped = map_to_markers(back)
    np.testing.assert_allclose(mapped.markers, joints, atol=1e-4)  # our names map to themselves


def test_canonical_names():
    for name in ("LShoulder", "left_shoulder", "shoulder_l", "L_Shoulder", "shoulder-left"):
        assert canonical_name(name) == "lshoulder", name
    assert canonical_name("RHip") == "rhip" and canonical_name("head_top") == "headtop"
    assert canonical_name("Neck") == "neck" and canonical_name("l") == "l"


def _anipose_csv(path: Path, world_m: np.ndarray, names, first_frame: int) -> None:
    """anipose's layout with its axis alignment: rows X @ M.T - center, M a rotation."""
    a = np.deg2rad(30)
    rot = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
    centre = np.array([0.1, -0.2, 0.05])
    adjusted = world_m @ rot.T - centre
    table = {}
    for k, name in enumerate(names):
        for j, axis in enumerate("xyz"):
            table[f"{name}_{axis}"] = adjusted[:, k, j]
        table[f"{name}_error"] = 1.5
        table[f"{name}_ncams"] = 3
        table[f"{name}_score"] = 0.9
    for i in range(3):
        for j in range(3):
            table[f"M_{i}{j}"] = rot[i, j]
    for i in range(3):
        table[f"center_{i}"] = centre[i]
    table["fnum"] = np.arange(first_frame, first_frame + len(world_m))
    pd.DataFrame(table).to_csv(path, index=False)


COCO = ("nose", "left_shoulder", "right_shoulder", "left_elbow", "right_elbow", "left_wrist")
COCO += ("right_wrist", "left_hip", "right_hip", "left_knee", "right_knee", "left_ankle")
COCO += ("right_ankle",)


def test_anipose_csv_with_coco_names(tmp_path, rng):
    world = rng.normal(0, 0.4, (5, len(COCO), 3)) + [0, 0, 1.0]  # metres
    world[2, 3] = np.nan  # anipose writes NaN where it could not triangulate
    _anipose_csv(tmp_path / "pose.csv", world, COCO, first_frame=7)
    peer = read_anipose_csv(tmp_path / "pose.csv", length_unit_mm=1000.0)
    assert peer.names == COCO and list(peer.frames) == [7, 8, 9, 10, 11] and peer.rate is None
    np.testing.assert_allclose(peer.points, world * 1000, atol=1e-6)
    assert "axis alignment" in peer.note
    mapped = map_to_markers(peer)
    assert mapped.missing == ["head"]  # COCO has no head top; the nose is not one
    assert mapped.sources["thorax"] == ("right_shoulder", "left_shoulder")
    np.testing.assert_allclose(
        mapped.markers[:, M["pelvis"]], world[:, [8, 7]].mean(axis=1) * 1000, atol=1e-6
    )
    assert np.isnan(mapped.markers[2, M["elbow_l"]]).all()
    assert np.isnan(mapped.markers[:, M["head"]]).all()
    assert read_reference(tmp_path).path.name == "pose.csv"  # a folder holding one file
    (tmp_path / "bad.csv").write_text("nose_x,nose_y,nose_z\n1,2,abc\n")
    with pytest.raises(InputError, match="expected a number on line 2, found 'abc'") as e:
        read_anipose_csv(tmp_path / "bad.csv")
    assert e.value.field == "nose_z"
    with pytest.raises(InputError, match="several 3-D keypoint files"):
        read_reference(tmp_path)


def test_bad_trc_files(tmp_path):
    text = STATIC.read_text()
    (tmp_path / "u.trc").write_text(text.replace("\t12\t21\tm\t", "\t12\t21\tinch\t", 1))
    with pytest.raises(InputError, match="expected Units m, cm or mm, found 'inch'"):
        read_trc(tmp_path / "u.trc")
    lines = text.splitlines()
    lines[7] = lines[7].replace("\t", "\tx", 3)
    (tmp_path / "c.trc").write_text("\n".join(lines))
    with pytest.raises(InputError, match="on line 8"):
        read_trc(tmp_path / "c.trc")
    (tmp_path / "n.trc").write_text("hello\n")
    with pytest.raises(InputError, match="not a TRC file"):
        read_trc(tmp_path / "n.trc")


def test_agreement_of_a_shifted_copy_is_the_shift_raw_and_zero_without_offsets(rng):
    est = rng.normal(0, 300, (20, 15, 3))
    shift = rng.normal(0, 40, (15, 3))
    agreement = marker_agreement(est, est + shift)
    np.testing.assert_allclose(
        agreement.raw, np.broadcast_to(np.linalg.norm(shift, axis=1), (20, 15))
    )
    np.testing.assert_allclose(agreement.offset, shift)
    np.testing.assert_allclose(agreement.aligned, 0.0, atol=1e-9)
    raw_f, aligned_f = agreement.per_frame()
    np.testing.assert_allclose(raw_f, np.linalg.norm(shift, axis=1).mean())
    np.testing.assert_allclose(aligned_f, 0.0, atol=1e-9)
    # Missing values are left out, not counted as zero; a varying difference remains.
    ref = est + shift
    ref[3, 2] = np.nan
    ref[:, 5] += rng.normal(0, 10, (20, 3))
    other = marker_agreement(est, ref)
    assert np.isnan(other.raw[3, 2]) and other.frames_seen()[2] == 19
    assert other.per_marker()[1][5] > 1.0 and other.per_marker()[1][4] < 1e-9


def _run_folder(tmp_path: Path, joints: np.ndarray, fps: float = 60.0, unit_mm: float = 1.0):
    seq = tmp_path / "seq"
    seq.mkdir()
    (seq / "sequence.toml").write_text(f"name = 'static'\n[source]\nlength_unit_mm = {unit_mm}\n")
    write_calibration_toml(
        seq / "calibration.toml", read_qca(DEMO / "calibration" / "Calib.qca.txt")
    )
    run = tmp_path / "run"
    run.mkdir()
    (run / "run.toml").write_text(
        f"name = 'static'\nsequence = '{seq}'\nfps = {fps}\nfingerprint = 'abc123'\n"
    )
    write_joints_csv(run / "joints.csv", joints)
    return run


def test_evaluate_against_pose2sims_trc(tmp_path, capsys, rng):
    truth = map_to_markers(read_trc(STATIC)).markers[:11]  # the trial's videos hold 11 frames
    shift = rng.normal(0, 30, (15, 3))
    run = _run_folder(tmp_path, truth - shift)
    assert main(["evaluate", str(run), "--reference", str(DEMO)]) == 1  # the session folder
    assert "no .trc or .csv file here or in pose-3d/" in capsys.readouterr().err
    assert main(["evaluate", str(run), "--reference", str(DEMO / "static")]) == 0  # the trial
    out = capsys.readouterr().out
    assert "11 frames compared" in out and "not ground truth" in out
    assert "reference frames without a run frame: 1" in out and "pelvis      RHip+LHip" in out
    markers = pd.read_csv(run / "reference_markers.csv")
    assert list(markers["marker"]) == list(MARKER_NAMES)
    np.testing.assert_allclose(markers["raw_mean_mm"], np.linalg.norm(shift, axis=1), atol=2e-3)
    np.testing.assert_allclose(
        markers[["offset_x_mm", "offset_y_mm", "offset_z_mm"]], shift, atol=2e-3
    )
    np.testing.assert_allclose(markers["offset_removed_max_mm"], 0.0, atol=2e-3)
    frames = pd.read_csv(run / "reference_frames.csv")
    assert list(frames["frame"]) == list(range(11))
    np.testing.assert_allclose(frames["raw_mm"], np.linalg.norm(shift, axis=1).mean(), atol=2e-3)
    entities: dict[str, set[str]] = {}
    reader = rrc.RrdReader(run / "reference.rrd")
    for chunk in reader.stream().to_chunks():
        entities.setdefault(chunk.entity_path, set()).update(chunk.to_record_batch().schema.names)
    for entity in ("peer/markers", "peer/bones", "run/markers", "peer_keypoints"):
        assert f"/world/reference/{entity}" in entities, entity
    assert "/world/cam_03/image/reference/peer" in entities  # projected through the calibration
    assert "/metrics/reference/offset_removed_mm" in entities
    # The run recording's ids (run.toml's name and fingerprint): one recording with track.rrd.
    store = reader.recordings()[0]
    assert (store.application_id, store.recording_id) == ("humantrack-track", "static-abc123")


def test_evaluate_a_run_against_itself_shifted(tmp_path, capsys, rng):
    joints = rng.normal(0, 400, (6, 15, 3)) + [0, 0, 1000]
    run = _run_folder(tmp_path, joints, unit_mm=1000.0)
    frames, ours = read_joints_csv(run / "joints.csv")
    shift = np.array([25.0, -10.0, 40.0])
    table = pd.DataFrame(((ours + shift) / 1000.0).reshape(len(ours), -1), columns=joint_columns())
    table.insert(0, "frame", frames)
    table.to_csv(tmp_path / "peer.csv", index=False)  # our own layout, in the sequence's metres
    assert (
        main(["evaluate", str(run), "--reference", str(tmp_path / "peer.csv"), "--no-write"]) == 0
    )
    out = capsys.readouterr().out
    assert "1000 mm per unit (the sequence's calibration)" in out
    assert not (run / "reference_markers.csv").exists() and not (run / "reference.rrd").exists()
    from humantrack.jobs.reference import compare_with_reference

    result = compare_with_reference(run, tmp_path / "peer.csv")
    np.testing.assert_allclose(result.markers["raw_mean_mm"], np.linalg.norm(shift), atol=1e-6)
    np.testing.assert_allclose(result.markers["offset_removed_mean_mm"], 0.0, atol=1e-6)
    np.testing.assert_allclose(result.frames["offset_removed_mm"], 0.0, atol=1e-6)
    assert [p.name for p in result.written] == [
        "reference_markers.csv",
        "reference_frames.csv",
        "reference.rrd",
    ]
    info = tomllib.loads((run / "run.toml").read_text())
    assert info["fingerprint"] == "abc123"
    # A keypoint the peer never triangulated: no frames, no numbers, the others unaffected.
    table[["elbow_l_x", "elbow_l_y", "elbow_l_z"]] = np.nan
    table.to_csv(tmp_path / "holes.csv", index=False)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        holes = compare_with_reference(run, tmp_path / "holes.csv", write=False).markers
    row = holes.set_index("marker").loc["elbow_l"]
    assert row["frames"] == 0 and np.isnan(row["raw_mean_mm"]) and np.isnan(row["offset_mm"])
    np.testing.assert_allclose(holes["offset_removed_max_mm"].dropna(), 0.0, atol=1e-6)


def test_evaluate_refuses_another_rate(tmp_path, capsys):
    run = _run_folder(tmp_path, map_to_markers(read_trc(STATIC)).markers[:11], fps=30.0)
    assert main(["evaluate", str(run), "--reference", str(STATIC)]) == 1
    assert "the reference has 60 frames/s and the run 30" in capsys.readouterr().err
