"""The HumanEva reader on small files in the dataset's layout (tests/layout_fixtures.py):
hardware and software synchronisation, the 15 markers from Plug-in Gait outputs, frame ranges,
background plates, and every bad input naming its file."""

from __future__ import annotations

import numpy as np
import pytest
from layout_fixtures import ORIGINS, SHOULDER_OFFSET, STEP_MM, write_humaneva_subject

from humantrack.body.layout import MARKER_NAMES
from humantrack.errors import CalibrationError, MocapError, SequenceError
from humantrack.io.humaneva import humaneva_trials, open_humaneva, read_ofs
from humantrack.io.humaneva_mocap import HEAD_LENGTH_MM, read_mocap_mat
from humantrack.io.sequence import FrameSource


def _o(name: str) -> np.ndarray:
    return np.array(ORIGINS[name])


def expected_markers(mocap_frame: float) -> np.ndarray:
    """The 15 markers of the upright fixture subject, written out from the toolbox's rules."""
    shift = np.array([STEP_MM * mocap_frame, 0.0, 0.0])
    torso = np.linalg.norm(_o("TRXO") - _o("PELO"))
    radius = np.linalg.norm(_o("LSHO") - _o("RSHO")) / 2 - 7.0
    tilt = np.arctan2(radius / 2, torso)
    pelvis = _o("PELO") - [50.0, 0, 0]
    torso_top = pelvis + torso * np.array([np.sin(tilt), 0, np.cos(tilt)])
    out = {
        "pelvis": pelvis,
        "thorax": (torso_top + _o("TRXO")) / 2,
        "head": _o("TRXO") + [0, 0, HEAD_LENGTH_MM],
    }
    for s in "lr":
        S = s.upper()
        upper = np.linalg.norm(_o(f"{S}CLO") - _o(f"{S}HUO"))
        lower = np.linalg.norm(_o(f"{S}HUO") - _o(f"{S}RAO"))
        phi = np.arctan2(SHOULDER_OFFSET / 2, upper)
        end = _o(f"{S}CLO") + upper * np.array([np.sin(phi), 0, -np.cos(phi)])
        start = end + _o(f"{S}HUO") - (_o(f"{S}CLO") - [0, 0, upper])
        out[f"shoulder_{s}"] = _o(f"{S}CLO")
        out[f"elbow_{s}"] = (end + start) / 2
        out[f"wrist_{s}"] = start + lower * np.array([-np.sin(phi), 0, -np.cos(phi)])
        out[f"hip_{s}"] = _o(f"{S}FEP")
        out[f"knee_{s}"] = _o(f"{S}FEO")
        out[f"ankle_{s}"] = _o(f"{S}TIO")
    return np.array([out[m] for m in MARKER_NAMES]) + shift


def test_humaneva_ii_hardware_sync(tmp_path):
    sub = write_humaneva_subject(tmp_path, "S2", "Combo_1", ("C1", "C2", "C3", "C4"), n_video=5)
    assert humaneva_trials(sub) == {"Combo_1": ["C1", "C2", "C3", "C4"]}
    seq = open_humaneva(sub)
    assert seq.camera_names == ("C1", "C2", "C3", "C4")
    assert seq.n_frames == 5 and seq.info.fps == 60.0
    assert [c.size for c in seq.cameras] == [(64, 48)] * 4
    frames = list(seq.frames())
    assert [f.index for f in frames] == list(range(5))
    assert frames[0].images["C3"].shape == (48, 64, 3)
    frames_t, joints = seq.ground_truth_joints()
    assert joints.shape == (5, 15, 3)
    for k in range(5):  # video frame k = mocap frame 2k
        np.testing.assert_allclose(joints[k], expected_markers(2 * k), atol=1e-9)
    np.testing.assert_allclose(seq.init_joints(), joints[0])
    plates = seq.background("C2")
    assert plates is not None and plates.n_frames == 3
    assert seq.info.source["sync"].startswith("hardware")


def test_humaneva_i_software_sync_aligns_cameras(tmp_path):
    # C2's video starts one frame earlier than C1's relative to the mocap; C1 maps to mocap 0.5.
    ofs = {"C1": (1, 1.5, 2.0), "C2": (2, 1.5, 2.0), "C3": (1, 1.5, 2.0)}
    sub = write_humaneva_subject(tmp_path, "S1", "Walking_1", n_video=5, ofs=ofs)
    seq = open_humaneva(sub, "Walking_1")
    assert seq.info.source["first_video_frame_C1"] == 0
    assert seq.info.source["first_video_frame_C2"] == 1
    assert seq.n_frames == 4
    direct = list(FrameSource(sub / "Image_Data" / "Walking_1_(C2).avi", "C2").frames(1, 2))
    first = next(seq.frames())
    np.testing.assert_array_equal(first.images["C2"], direct[0][1])
    _, joints = seq.ground_truth_joints()
    np.testing.assert_allclose(joints[1], expected_markers(0.5 + 2.0), atol=1e-9)


def test_frame_range_and_no_truth(tmp_path):
    sub = write_humaneva_subject(tmp_path, n_video=5)
    seq = open_humaneva(sub, frames=(2, 4))
    assert seq.n_frames == 2
    np.testing.assert_allclose(seq.ground_truth_joints()[1][0], expected_markers(4), atol=1e-9)
    assert open_humaneva(sub, truth=False).ground_truth_joints() is None
    with pytest.raises(SequenceError, match="frames 3:9 requested"):
        open_humaneva(sub, frames=(3, 9))


def test_cal_with_wrong_number_of_values(tmp_path):
    sub = write_humaneva_subject(tmp_path)
    cal = sub / "Calibration_Data" / "C2.cal"
    cal.write_text("\n".join(cal.read_text().split()[:20]))
    with pytest.raises(CalibrationError, match="expected 22 numbers.*found 20") as err:
        open_humaneva(sub)
    assert err.value.path == cal and err.value.camera == "C2"


def test_missing_cal_file(tmp_path):
    sub = write_humaneva_subject(tmp_path)
    (sub / "Calibration_Data" / "C3.cal").unlink()
    with pytest.raises(CalibrationError, match=r"no calibration: expected .*C3\.cal"):
        open_humaneva(sub)


def test_mocap_missing_marker_labels(tmp_path):
    from layout_fixtures import mocap_positions, write_mocap_mat

    sub = write_humaneva_subject(tmp_path)
    labels, pos = mocap_positions(14)
    drop = labels.index("LFEP")
    mat = write_mocap_mat(
        sub / "Mocap_Data" / "Combo_1.mat",
        labels[:drop] + labels[drop + 1 :],
        np.delete(pos, drop, axis=1),
    )
    with pytest.raises(MocapError, match="missing marker.*LFEP") as err:
        open_humaneva(sub)
    assert err.value.path == mat


def test_mocap_lost_markers_in_range(tmp_path):
    from layout_fixtures import mocap_positions, write_mocap_mat

    sub = write_humaneva_subject(tmp_path)
    labels, pos = mocap_positions(14)
    pos[6, labels.index("RTIO")] = 0.0  # Vicon writes a lost marker as 0 0 0
    write_mocap_mat(sub / "Mocap_Data" / "Combo_1.mat", labels, pos)
    assert np.isnan(read_mocap_mat(sub / "Mocap_Data" / "Combo_1.mat").positions[6, -1]).sum() == 0
    with pytest.raises(MocapError, match="video frame 3.*lost RTIO.*--no-truth") as err:
        open_humaneva(sub)
    assert err.value.frame == 3
    assert open_humaneva(sub, frames=(0, 3)).n_frames == 3  # frames before the gap are fine


def test_bad_ofs_and_actor_file(tmp_path):
    bad = tmp_path / "x.ofs"
    bad.write_text("1\n2\n")
    with pytest.raises(SequenceError, match="expected 3 numbers"):
        read_ofs(bad, "C1")
    sub = write_humaneva_subject(tmp_path / "a")
    (sub / "Mocap_Data" / "S2.mp").write_text("$LKneeWidth = 100\n")
    with pytest.raises(MocapError, match="missing LShoulderOffset"):
        open_humaneva(sub)


def test_several_trials_need_a_choice(tmp_path):
    sub = write_humaneva_subject(tmp_path, trial="Walking_1")
    write_humaneva_subject(tmp_path, trial="Jog_1")
    with pytest.raises(SequenceError, match="choose one with --trial: Jog_1, Walking_1"):
        open_humaneva(sub)
    with pytest.raises(SequenceError, match="no video of trial Jog_1 for camera"):
        open_humaneva(sub, "Jog_1", cameras=["C9"])
