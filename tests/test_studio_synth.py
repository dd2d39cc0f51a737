"""Synthetic capture studio, the sequence files synthesize_clip writes: determinism per seed,
what another seed changes, decoding, recorded shadows, calibration and joints files, the cache
of finished sequences and interrupted renders.

Measured values behind the bounds are quoted beside them (default settings, this checkout).
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
from studio_helpers import clip_loader, truth_markers

from humantrack.camera import humaneva_like_rig, read_calibration_toml
from humantrack.io.retarget import retarget
from humantrack.io.sequence import Sequence
from humantrack.io.tables import read_joints_csv
from humantrack.render.studio import StudioConfig, synthesize_clip
from humantrack.render.studio import synth as studio_synth
from humantrack.render.studio.synth import clip_folder_name


@pytest.fixture(scope="module")
def clip_data():
    """``get(name) -> (mocap, capsules, materials)``, placed and built exactly as synth does."""
    return clip_loader()


# ------------------------------------------------------------ sequence files (synth)

SYNTH_CLIP = "jog"  # the shortest clip: the cheapest to retarget
SYNTH_FRAMES = 6


@pytest.fixture(scope="module")
def synth_cameras():
    return [c.scaled(4) for c in humaneva_like_rig()]  # 164 x 122: even, as video needs


def synth(root: Path, cameras, seed: int = 0, **kwargs) -> Path:
    return synthesize_clip(
        SYNTH_CLIP, root, seed=seed, cameras=cameras, max_frames=SYNTH_FRAMES, **kwargs
    )


@pytest.fixture(scope="module")
def fits():
    """(positions, RetargetResult) of every clip synth has fitted in this module."""
    return []


def replaying(fits):
    """synth's ``retarget``, replaying a fit of the same motion from ``fits`` (or recording one).

    The fit is deterministic and not what the cache, interruption and seed tests test; replaying
    it saves a second of each render, many seconds when other work loads the CPU (each of its
    hundreds of small parallel kernel calls then waits for a time slice).
    """

    def fit(mocap):
        for positions, result in fits:
            if np.array_equal(positions, mocap.positions):
                return result
        fits.append((mocap.positions.copy(), retarget(mocap)))
        return fits[-1][1]

    return fit


@pytest.fixture()
def replay(monkeypatch, fits, seq_dir):
    monkeypatch.setattr(studio_synth, "retarget", replaying(fits))


@pytest.fixture(scope="module")
def seq_dir(tmp_path_factory, synth_cameras, fits):
    with pytest.MonkeyPatch.context() as mp:  # records the fit
        mp.setattr(studio_synth, "retarget", replaying(fits))
        return synth(tmp_path_factory.mktemp("seed0"), synth_cameras)


@pytest.fixture(scope="module")
def seq_dir_again(tmp_path_factory, synth_cameras):
    """A second, wholly independent render (its own fit) with the same settings and seed."""
    return synth(tmp_path_factory.mktemp("seed0_again"), synth_cameras)


def files(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in root.rglob("*") if p.is_file()}


def test_same_seed_gives_identical_files(seq_dir, seq_dir_again):
    a, b = files(seq_dir), files(seq_dir_again)
    assert sorted(a) == sorted(b)
    assert [k for k in a if a[k] != b[k]] == []
    n_masks = 2 * len(humaneva_like_rig()) * SYNTH_FRAMES
    assert len([k for k in a if k.endswith(".png")]) == n_masks


def test_another_seed_changes_noise_not_geometry(seq_dir, tmp_path, synth_cameras, replay):
    shutil.copytree(seq_dir, tmp_path / SYNTH_CLIP)  # a finished seed-0 sequence is not reused
    calls = []
    other = synth(tmp_path, synth_cameras, seed=1, progress=lambda i, n: calls.append(i))
    assert calls == list(range(1, SYNTH_FRAMES + 1))
    a, b = files(seq_dir), files(other)
    assert sorted(a) == sorted(b)
    videos = [k for k in a if k.startswith(("video", "background"))]
    assert len(videos) == 8 and all(a[k] != b[k] for k in videos)
    truth = [
        k
        for k in a
        if k.startswith("groundtruth") or k.endswith(("calibration.toml", "init_joints.csv"))
    ]
    for name in ("joints.csv", "states.csv", "shape.toml"):
        assert f"groundtruth/{name}" in truth
    assert [k for k in truth if a[k] != b[k]] == []
    # The frames differ by sensor noise only. Measured per view and frame: mean |difference|
    # 2.1-2.9 levels, 3.1-4.1 over the person (a moved person would differ by tens of levels
    # there); its standard deviation 2.7-3.0, against 1.0-1.5 when only the flicker gains
    # change (measured with the video noise stream's seed fixed).
    sa, sb = Sequence(seq_dir), Sequence(other)
    for fa, fb in zip(sa.frames(), sb.frames(), strict=True):
        for cam in sa.camera_names:
            diff = fa.images[cam].astype(float) - fb.images[cam]
            person = sa.ground_truth_mask(cam, fa.index)
            assert np.abs(diff).mean() < 5.0 and np.abs(diff[person]).mean() < 8.0
            assert diff.std() > 2.0


def test_video_and_plates_decode_to_the_declared_frames(seq_dir, synth_cameras):
    seq = Sequence(seq_dir)
    assert seq.n_frames == SYNTH_FRAMES
    sizes = {c.name: (c.height, c.width, 3) for c in synth_cameras}
    count = 0
    for frame in seq.frames():
        assert frame.index == count
        assert {k: im.shape for k, im in frame.images.items()} == sizes
        assert all(im.dtype == np.uint8 for im in frame.images.values())
        count += 1
    assert count == SYNTH_FRAMES
    for cam in seq.camera_names:
        plates = seq.background(cam)
        assert plates is not None and plates.n_frames == StudioConfig().plates
        shapes = [im.shape for _, im in plates.frames()]
        assert shapes == [sizes[cam]] * StudioConfig().plates
        for t in range(SYNTH_FRAMES):
            assert seq.ground_truth_mask(cam, t).shape == sizes[cam][:2]
            assert seq.ground_truth_mask(cam, t, "shadows").shape == sizes[cam][:2]


def test_recorded_shadow_is_darker_than_the_plates(seq_dir):
    """Per view and frame, over the ground-truth shadow: video frame minus the mean plate.
    Measured -28.8 to -35.0 levels there, and -1.3 to +1.8 over the rest of the room."""
    seq = Sequence(seq_dir)
    plates = {
        c: np.mean([im.astype(float) for _, im in seq.background(c).frames()], axis=0)
        for c in seq.camera_names
    }
    for frame in seq.frames():
        for cam, image in frame.images.items():
            shadow = seq.ground_truth_mask(cam, frame.index, "shadows")
            room = ~shadow & ~seq.ground_truth_mask(cam, frame.index)
            diff = image.astype(float) - plates[cam]
            assert shadow.sum() >= 50
            assert diff[shadow].mean() < -15.0, (cam, frame.index)
            assert abs(diff[room].mean()) < 5.0, (cam, frame.index)


def test_calibration_written_equals_calibration_read(seq_dir, synth_cameras):
    for read in (Sequence(seq_dir).cameras, read_calibration_toml(seq_dir / "calibration.toml")):
        assert [c.name for c in read] == [c.name for c in synth_cameras]
        for got, want in zip(read, synth_cameras, strict=True):
            assert tuple(got.size) == tuple(want.size)
            for field in ("K", "dist", "R", "t"):
                np.testing.assert_allclose(getattr(got, field), getattr(want, field), atol=1e-9)


def test_joints_csv_holds_the_mocap_markers(seq_dir, clip_data):
    frames, joints = read_joints_csv(seq_dir / "groundtruth" / "joints.csv")
    np.testing.assert_array_equal(frames, np.arange(SYNTH_FRAMES))
    want = truth_markers(clip_data(SYNTH_CLIP)[0])[:SYNTH_FRAMES]
    np.testing.assert_allclose(joints, want, atol=1e-3)


def test_cache_reuses_finished_sequences_and_force_renders(seq_dir_again, synth_cameras, replay):
    root = seq_dir_again.parent
    before = {p: p.stat().st_mtime_ns for p in seq_dir_again.rglob("*") if p.is_file()}
    content = files(seq_dir_again)
    calls = []
    assert synth(root, synth_cameras, progress=lambda i, n: calls.append(i)) == seq_dir_again
    assert calls == []
    assert {p: p.stat().st_mtime_ns for p in before} == before
    synth(root, synth_cameras, force=True, progress=lambda i, n: calls.append(i))
    assert calls == list(range(1, SYNTH_FRAMES + 1))
    assert files(seq_dir_again) == content


def test_interrupted_render_leaves_no_finished_sequence(tmp_path, synth_cameras, replay):
    def stop(done, total):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        synth(tmp_path, synth_cameras, progress=stop)
    name = clip_folder_name(SYNTH_CLIP, SYNTH_FRAMES)
    assert name == f"{SYNTH_CLIP}-first{SYNTH_FRAMES}"
    assert not (tmp_path / name).exists()
    assert list(tmp_path.iterdir()) == []  # the interrupted render's own folder is removed


def test_a_short_render_keeps_the_whole_clip_in_its_own_folder(tmp_path, synth_cameras, replay):
    """The first frames of a clip go to <clip>-first<N>, beside the whole clip's <clip>
    folder, so that neither replaces the other in a shared cache."""
    short = synth(tmp_path, synth_cameras)
    assert short == tmp_path / f"{SYNTH_CLIP}-first{SYNTH_FRAMES}"
    assert clip_folder_name(SYNTH_CLIP) == SYNTH_CLIP
    assert not (tmp_path / SYNTH_CLIP).exists()


def _finished(folder: Path, key: str, text: str) -> Path:
    folder.mkdir()
    (folder / "studio.toml").write_text(f'[synth]\ncache_key = "{key}"\n')
    (folder / "frame.txt").write_text(text)
    return folder


def test_a_finished_render_replaces_the_cached_one_whole(tmp_path):
    """The new render takes the old one's place in one rename; nothing of the old is left."""
    final = _finished(tmp_path / "walk", "old", "old frames")
    work = _finished(tmp_path / "walk.partial-1", "new", "new frames")
    assert studio_synth._install(work, final, "new") == final
    assert (final / "frame.txt").read_text() == "new frames"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["walk"]


def _racing(monkeypatch, work: Path, final: Path, their_key: str) -> None:
    """Path.rename such that another worker installs ``final`` just before ``work`` is moved."""
    real_rename = Path.rename

    def rename(self, target):
        if self == work and not final.exists():
            _finished(final, their_key, "theirs")
        return real_rename(self, target)

    monkeypatch.setattr(Path, "rename", rename)


def test_the_same_render_installed_by_another_process_is_kept(tmp_path, monkeypatch):
    """Two workers render the same clip: the one that finishes second keeps the first's folder
    and removes its own."""
    final = tmp_path / "walk"
    work = _finished(tmp_path / "walk.partial-2", "same", "mine")
    _racing(monkeypatch, work, final, "same")
    assert studio_synth._install(work, final, "same") == final
    assert (final / "frame.txt").read_text() == "theirs"
    assert not work.exists()


def test_another_render_in_the_way_is_an_error_not_a_mix(tmp_path, monkeypatch):
    final = tmp_path / "walk"
    work = _finished(tmp_path / "walk.partial-3", "mine", "mine")
    _racing(monkeypatch, work, final, "theirs")
    with pytest.raises(OSError):
        studio_synth._install(work, final, "mine")
    assert (final / "frame.txt").read_text() == "theirs" and work.is_dir()
