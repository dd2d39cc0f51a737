"""The silhouette chains end to end on a small studio sequence and on real footage."""

from __future__ import annotations

import dataclasses

import cv2
import numpy as np
import pytest
from levelset_helpers import assert_same_as_whole_image
from test_cleanup import cv2_remove
from test_runner_and_recording import rrd_entities

from humantrack.camera import humaneva_like_rig
from humantrack.cli import main
from humantrack.errors import InputError
from humantrack.io.sequence import Sequence
from humantrack.jobs.silhouette_scores import STAGES, evaluate_sequence
from humantrack.jobs.silhouettes import bundled_video, silhouettes_of_video
from humantrack.metrics import segmentation_scores
from humantrack.pipeline.runner import RunContext, Runner
from humantrack.pipeline.stages import (
    SilhouetteStage,
    calibrated_backgrounds,
    sequence_backgrounds,
    sequence_packets,
)
from humantrack.record.rerun_sink import RerunSink
from humantrack.render.studio import synthesize_clip
from humantrack.silhouette.background import foreground
from humantrack.silhouette.chain import (
    _groups,
    baseline_silhouette,
    improved_silhouette,
    level_set_feature,
    refine_by_region,
)
from humantrack.silhouette.cleanup import cleanup, remove_small_components
from humantrack.silhouette.config import SilhouetteConfig
from humantrack.silhouette.levelset import refine
from humantrack.silhouette.shadow import hsv_of, shadow_mask_hsv


@pytest.fixture(scope="module")
def small_sequence(tmp_path_factory):
    """Four frames of the jog in the studio, filmed by two cameras of the default rig at half
    size."""
    # 656 x 490 halves to 328 x 245; video needs even sizes, so crop the last row off.
    cams = [
        dataclasses.replace(c, size=(c.width, c.height - 1))
        for c in (cam.scaled(2) for cam in humaneva_like_rig()[:2])
    ]
    root = tmp_path_factory.mktemp("studio")
    return Sequence(synthesize_clip("jog", root, cameras=cams, max_frames=4))


def test_improved_chain_stages_are_consistent_and_find_the_person(small_sequence):
    seq = small_sequence
    config = SilhouetteConfig()
    backgrounds = sequence_backgrounds(seq, config)
    for frame in seq.frames():
        for cam in seq.camera_names:
            person = seq.ground_truth_mask(cam, frame.index)
            imp = improved_silhouette(frame.images[cam], backgrounds[cam], config)
            assert not (imp.shadow & ~imp.foreground).any()  # eq. 6 runs on eq. 5's pixels
            assert not (imp.shadow_free & imp.shadow).any()
            # Without delta, eq. 5 keeps (nearly) the whole person, and its cast shadow.
            assert segmentation_scores(imp.foreground, person).recall > 0.95
            assert segmentation_scores(imp.silhouette, person).f_measure > 0.7
            base = baseline_silhouette(frame.images[cam], backgrounds[cam], config, 0, 0.0)
            np.testing.assert_array_equal(base.foreground, imp.foreground)  # same delta, same eq. 5


def test_calibrated_backgrounds_attach_the_sequence_parameters_only_when_asked(small_sequence):
    seq = small_sequence
    config = SilhouetteConfig()  # track's default: shadow and level set from the sequence
    found = calibrated_backgrounds(seq, config)
    plain = sequence_backgrounds(seq, config)
    assert list(found) == list(seq.camera_names)
    for cam in seq.camera_names:
        assert plain[cam].calibration is None
        assert found[cam].calibration is not None
        np.testing.assert_array_equal(found[cam].mean_rgb, plain[cam].mean_rgb)
    for cam, bg in calibrated_backgrounds(seq, config.fixed()).items():
        assert bg.calibration is None, cam


def test_evaluation_scores_every_stage_and_peer(small_sequence):
    result = evaluate_sequence(small_sequence.root)
    assert set(result.stages) == set(STAGES)
    assert len(result.log10_delta_baseline) == len(small_sequence.camera_names)
    for scores in result.stages.values():
        assert 0.0 <= scores.f_measure <= 1.0 and scores.tp > 0
    eq6 = result.shadows["eq6"]
    assert 0.0 <= eq6.detection_rate <= 1.0 and 0.0 <= eq6.discrimination_rate <= 1.0
    # Removing shadows raises precision over eq. 5 alone: the studio's shadows are large.
    assert result.stages["shadow_free"].precision > result.stages["eq5"].precision


def test_silhouette_stage_records_every_stage(small_sequence, tmp_path):
    seq = small_sequence
    config = SilhouetteConfig()
    stage = SilhouetteStage(sequence_backgrounds(seq, config), config, seq.camera_names)
    path = tmp_path / "sil.rrd"
    Runner(
        RunContext("jog", seq.cameras, seq.info.fps, seq.n_frames),
        sequence_packets(seq, stop=2),
        stages=[stage],
        sinks=[RerunSink(path)],
    ).run()
    ents = rrd_entities(path)
    cam = seq.camera_names[0]
    for name in ("eq5", "shadow", "baseline", "improved"):
        assert "SegmentationImage:buffer" in ents[f"/world/{cam}/image/silhouette/{name}"]
    assert "LineStrips2D:strips" in ents[f"/world/{cam}/image/silhouette/contour"]
    assert "Scalars:scalars" in ents[f"/metrics/F/improved/{cam}"]


def test_real_footage_without_plates_gives_plausible_masks():
    result = silhouettes_of_video(bundled_video(), max_frames=30)
    assert result.background.model.source == "masked median"
    assert result.estimate is not None and result.estimate.frames == 30
    share = result.masks.mean(axis=(1, 2))
    assert result.masks.shape[0] == 30
    # Several pedestrians in a 768 x 576 street view: a few percent of the image, never none.
    assert np.all(share > 0.002) and np.all(share < 0.3)


def test_silhouettes_command_on_the_bundled_video(tmp_path, capsys):
    assert main(["silhouettes", "--video", "bundled", "--frames", "8", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "background from the masked median" in out and "unknown" in out
    assert len(list((tmp_path / "masks").glob("*.png"))) == 8


def test_config_round_trip_and_unknown_keys(tmp_path):
    path = tmp_path / "sil.toml"
    path.write_text("[shadow]\ntau_h = 30.0\n[levelset]\niterations = 5\n")
    config = SilhouetteConfig.read(path)
    assert config.shadow.tau_h == 30.0 and config.levelset.iterations == 5
    assert SilhouetteConfig.from_dict(config.to_dict()) == config
    path.write_text("[shadow]\ntau_x = 1.0\n")
    with pytest.raises(InputError, match="shadow.tau_x"):
        SilhouetteConfig.read(path)


def test_silhouette_report_writes_tables_and_recordings(tmp_path):
    from humantrack.jobs.silhouettes import silhouette_report

    out = tmp_path / "out"
    results = silhouette_report(
        out, clips=["jog"], max_frames=2, cache_root=tmp_path / "cache", record_frames=2
    )
    assert len(results) == 1 and results[0].frames == 2
    table = (out / "silhouettes.md").read_text()
    assert "s2like-jog" in table and "improved" in table
    assert (out / "silhouettes.csv").is_file()
    ents = rrd_entities(out / "jog.rrd")
    assert "LineStrips2D:strips" in ents["/world/C1/image/silhouette/contour"]


def old_groups(mask, pad):
    """The former grouping: OpenCV's stats and whole-image masks per group."""
    n, labels, stats, _ = cv2.connectedComponentsWithStats(mask.astype(np.uint8), connectivity=8)
    boxes = [[x - pad, y - pad, x + w + pad, y + h + pad, a, [k]] for k, (x, y, w, h, a) in
             enumerate(stats[1:], start=1)]  # fmt: skip
    merged = True
    while merged:
        merged = False
        for i, j in ((p, q) for p in range(len(boxes)) for q in range(p + 1, len(boxes))):
            a, b = boxes[i], boxes[j]
            if a[0] <= b[2] and b[0] <= a[2] and a[1] <= b[3] and b[1] <= a[3]:
                a[0:4] = [min(a[0], b[0]), min(a[1], b[1]), max(a[2], b[2]), max(a[3], b[3])]
                a[4] += b[4]
                a[5] += b[5]
                del boxes[j]
                merged = True
                break
    boxes.sort(key=lambda b: -b[4])
    return [(np.isin(labels, b[5]), int(b[4])) for b in boxes]


def test_boxes_and_narrow_band_equal_the_whole_image_on_studio_frames(small_sequence):
    """Components in boxes, the level set in its region of interest and narrow band: the same
    masks, phi and groups as the whole-image computation, also with the person cut by the
    image border (the frame cropped through the person's middle)."""
    seq = small_sequence
    config = SilhouetteConfig()
    lc = config.levelset
    backgrounds = sequence_backgrounds(seq, config)
    frame = next(iter(seq.frames(2, 3)))
    for cam in seq.camera_names:
        image, bg = frame.images[cam], backgrounds[cam]
        fg = foreground(image, bg.model, config.background.log10_delta_improved)
        rows, cols = np.nonzero(seq.ground_truth_mask(cam, frame.index))
        crop = (slice(int(rows.mean()), None), slice(int(cols.mean()), None))
        for view in ((slice(None), slice(None)), crop):
            shadow = shadow_mask_hsv(
                hsv_of(image[view]), bg.mean_hsv[view], fg[view], config.shadow
            )
            raw = fg[view] & ~shadow
            np.testing.assert_array_equal(remove_small_components(raw, 10), cv2_remove(raw, 10, 4))
            start = cleanup(raw, config.cleanup)
            groups = _groups(start, lc.margin + lc.radius)
            old = old_groups(start, lc.margin + lc.radius)
            assert [g[1] for g in groups] == [a for _, a in old]
            wholes = []
            for (members, _, (r0, r1, c0, c1)), (members_old, _) in zip(groups, old, strict=True):
                whole = np.zeros_like(start)
                whole[r0:r1, c0:c1] = members
                np.testing.assert_array_equal(whole, members_old)
                wholes.append(whole)
            feature = level_set_feature(image[view], bg, lc.feature)
            # Groups refined on their crops = each refined on the whole frame, joined.
            seen = []
            joined = refine_by_region(
                feature, start, config, lambda i, m, seen=seen: seen.append(m)
            )
            whole_frame = [refine(feature, m, lc) for m in wholes]
            np.testing.assert_array_equal(
                joined.mask, np.logical_or.reduce([r.mask for r in whole_frame])
            )
            np.testing.assert_array_equal(
                joined.phi, np.minimum.reduce([r.phi for r in whole_frame])
            )
            lines = [line for r in whole_frame for line in r.contours]
            assert len(joined.contours) == len(lines)
            for a, b in zip(joined.contours, lines, strict=True):
                np.testing.assert_array_equal(a, b)
            assert joined.iterations == whole_frame[0].iterations == len(seen)
            assert seen[-1].shape == start.shape
            np.testing.assert_array_equal(seen[-1], whole_frame[0].mask)
            person = wholes[0]
            if view is crop:
                assert person[0].any() and person[:, 0].any()  # cut by the top and left borders
            assert_same_as_whole_image(feature, person, lc)
