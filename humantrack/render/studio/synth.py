"""Film a motion-capture clip in the studio and write it as a sequence folder with ground truth.

:func:`synthesize_clip` renders one bundled CMU clip into the sequence format of
``docs/sequence-format.md``: compressed video per camera, background plates, calibration,
person and cast-shadow masks per view and frame, the 15 ground-truth markers, the retargeted
body-model state per frame, the first-frame joints and the studio settings. It writes into a
folder of its own, ``<name>.partial-<random>``, removed if the render fails or is interrupted,
and renames it to ``<name>`` when complete: no render leaves a sequence that looks finished, and
two processes rendering the same clip into one cache (a batch's workers) do not write into each
other's folder. A finished sequence with the same settings is reused (a cache).

Determinism: one seed gives identical files. The seed drives only the sensor (noise and
flicker); the geometry, and so every ground-truth file, does not depend on it.
"""

from __future__ import annotations

import hashlib
import json
import shutil
import tempfile
import tomllib
import uuid
import zlib
from collections.abc import Callable, Sequence
from pathlib import Path

import cv2
import numpy as np

from humantrack import __version__
from humantrack.body.layout import MARKER_NAMES
from humantrack.camera import Camera, humaneva_like_rig, write_calibration_toml
from humantrack.datasets import cmu_clip_paths
from humantrack.fileio import atomic_write_text
from humantrack.io import toml_write
from humantrack.io.acclaim import MocapPositions, load_cmu_clip
from humantrack.io.placement import place_in_capture_area
from humantrack.io.retarget import RetargetResult, estimate_stature, retarget
from humantrack.io.sequence import (
    SequenceInfo,
    frame_file_name,
    write_sequence_info,
    write_shape_toml,
)
from humantrack.io.tables import write_joints_csv, write_states_csv
from humantrack.render.studio.bystander import bystander_capsules, with_bystander
from humantrack.render.studio.config import StudioConfig
from humantrack.render.studio.person import person_capsules
from humantrack.render.studio.render import StudioRenderer
from humantrack.render.studio.sensor import VideoWriter, expose, flicker_gains

__all__ = [
    "STUDIO_FORMAT",
    "cache_key",
    "clip_folder_name",
    "interpolate_mocap",
    "synthesize_clip",
    "synthesize_clips",
]

#: Bumped whenever the studio's output for the same settings changes.
STUDIO_FORMAT = 1


def _rng(seed: int, clip: str, camera: int, stream: int) -> np.random.Generator:
    """Independent stream per (seed, clip, camera, purpose); stable across runs and machines."""
    return np.random.default_rng([int(seed), zlib.crc32(clip.encode()), camera, stream])


def cache_key(
    clip: str, config: StudioConfig, seed: int, cameras: Sequence[Camera], frames: int | None
) -> str:
    """Hash of everything a rendered clip depends on."""
    settings = config.to_dict()
    if not config.bystander.enabled:  # the key of a one-person clip is what it always was
        settings.pop("bystander")
    payload = {
        "clip": clip,
        "config": settings,
        "seed": int(seed),
        "frames": frames,
        "studio_format": STUDIO_FORMAT,
        "cameras": [
            [c.name, list(c.size), c.K.tolist(), c.dist.tolist(), c.R.tolist(), c.t.tolist()]
            for c in cameras
        ],
    }
    return hashlib.sha256(json.dumps(payload, sort_keys=True).encode()).hexdigest()[:16]


def interpolate_mocap(mocap: MocapPositions, times: np.ndarray) -> np.ndarray:
    """Joint positions at fractional frame times (clamped to the clip), (len(times), J, 3)."""
    p = mocap.positions
    t = np.clip(np.asarray(times, dtype=np.float64), 0.0, len(p) - 1.0)
    i0 = (
        np.minimum(np.floor(t).astype(np.int64), len(p) - 2)
        if len(p) > 1
        else np.zeros_like(t, int)
    )
    if len(p) == 1:
        return p[i0]
    w = (t - i0)[:, None, None]
    return (1.0 - w) * p[i0] + w * p[i0 + 1]


def _stamped_key(stamp: Path) -> str | None:
    """The cache key recorded in a finished clip's ``studio.toml`` (None if unreadable)."""
    try:
        return tomllib.loads(stamp.read_text(encoding="utf-8"))["synth"]["cache_key"]
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError, KeyError, TypeError):
        return None


def _write_mask(path: Path, mask: np.ndarray) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(str(path), mask.astype(np.uint8) * 255):
        raise OSError(f"cannot write {path}")


def clip_folder_name(clip: str, max_frames: int | None = None) -> str:
    """The sequence folder's name of a clip rendered whole (``"jog"``) or only its first
    ``max_frames`` frames (``"jog-first20"``)."""
    return clip if max_frames is None else f"{clip}-first{int(max_frames)}"


def synthesize_clip(
    clip: str,
    out_root: str | Path,
    *,
    config: StudioConfig | None = None,
    seed: int = 0,
    cameras: Sequence[Camera] | None = None,
    max_frames: int | None = None,
    force: bool = False,
    progress: Callable[[int, int], None] | None = None,
) -> Path:
    """Render a bundled clip (``walk``, ``jog`` or ``balance``) into ``out_root/<clip>``, or
    with ``max_frames`` into ``out_root/<clip>-first<max_frames>`` (:func:`clip_folder_name`), so
    that a short render never replaces a cached whole clip, nor the other way round.

    Parameters
    ----------
    clip : str
    out_root : str or Path
        Folder that receives one sequence folder per clip.
    config : StudioConfig, optional
    seed : int
        Seed of the sensor noise and flicker.
    cameras : sequence of Camera, optional
        Default :func:`~humantrack.camera.humaneva_like_rig`. Video needs even image sizes.
    max_frames : int, optional
        Render only the first frames (shorter test sequences).
    force : bool
        Render even when a finished sequence with the same settings exists.
    progress : callable, optional
        Called as ``progress(frames_done, frames_total)``.

    Returns
    -------
    Path
        The sequence folder.
    """
    config = StudioConfig() if config is None else config
    cameras = list(humaneva_like_rig() if cameras is None else cameras)
    out_root = Path(out_root)
    final = out_root / clip_folder_name(clip, max_frames)
    key = cache_key(clip, config, seed, cameras, max_frames)
    stamp = final / "studio.toml"
    if not force and (final / "sequence.toml").is_file() and stamp.is_file():
        if _stamped_key(stamp) == key:
            return final

    mocap = place_in_capture_area(load_cmu_clip(*cmu_clip_paths(clip)))
    truth = retarget(mocap)
    n = mocap.n_frames if max_frames is None else min(int(max_frames), mocap.n_frames)
    stature = estimate_stature(mocap)
    out_root.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix=f"{final.name}.partial-", dir=out_root))
    work.chmod(0o755)  # mkdtemp makes it private; the cache may be shared
    try:
        _render_into(work, cameras, config, mocap, truth, n, clip, seed, stature, key, progress)
        return _install(work, final, key)
    except BaseException:
        shutil.rmtree(work, ignore_errors=True)
        raise


def _install(work: Path, final: Path, key: str) -> Path:
    """Put the finished ``work`` folder in place of ``final`` and return ``final``.

    A previous ``final`` is first renamed aside, so that ``final`` never holds a mix of two
    renders. When another process installed the same render first, its folder is kept and
    ``work`` removed."""
    old = None
    if final.exists():
        old = final.with_name(f"{final.name}.old-{uuid.uuid4().hex[:8]}")
        try:
            final.rename(old)
        except FileNotFoundError:  # another process moved it first
            old = None
    try:
        work.rename(final)
    except OSError:
        stamp = final / "studio.toml"
        if not (stamp.is_file() and _stamped_key(stamp) == key):
            raise
        shutil.rmtree(work, ignore_errors=True)  # the same render, installed by another process
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)
    return final


def _render_into(
    work: Path, cameras, config, mocap, truth, n, clip, seed, stature, key, progress
) -> None:
    """Write the whole sequence folder into ``work`` (see :func:`synthesize_clip`)."""
    sensor = config.sensor
    blur = max(int(sensor.motion_blur_samples), 1)
    offsets = ((np.arange(blur) + 0.5) / blur - 0.5) * sensor.exposure_fraction
    centre_caps, materials = person_capsules(mocap, stature, config.person.radius_scale)
    write_calibration_toml(work / "calibration.toml", cameras)
    _write_truth(work, truth, n)
    renderer = StudioRenderer(cameras, config)
    _film_plates(work, renderer, cameras, config, clip=clip, seed=seed, fps=mocap.rate_hz)
    _film_frames(
        work,
        renderer,
        cameras,
        config,
        mocap,
        n,
        clip=clip,
        seed=seed,
        stature=stature,
        capsules=(centre_caps, materials),
        offsets=offsets,
        progress=progress,
    )
    _write_settings(work, config, cameras, clip=clip, seed=seed, n=n, key=key, fps=mocap.rate_hz)


def _write_truth(work: Path, truth: RetargetResult, n: int) -> None:
    """The ground truth of the first ``n`` frames: ``groundtruth/`` joints, states, shape and
    retargeting residuals, and the first frame's joints ``init_joints.csv``."""
    gt = work / "groundtruth"
    write_joints_csv(gt / "joints.csv", truth.markers[:n])
    write_states_csv(gt / "states.csv", truth.states[:n])
    write_shape_toml(gt / "shape.toml", truth.shape)
    write_joints_csv(work / "init_joints.csv", truth.markers[:1])
    res = truth.residuals[:n]
    atomic_write_text(
        gt / "retarget_residuals.csv",
        "marker,mean_mm,max_mm\n"
        + "".join(
            f"{m},{res[:, i].mean():.3f},{res[:, i].max():.3f}\n"
            for i, m in enumerate(MARKER_NAMES)
        ),
    )


def _film_plates(
    work: Path,
    renderer: StudioRenderer,
    cameras: Sequence[Camera],
    config: StudioConfig,
    *,
    clip: str,
    seed: int,
    fps: float,
) -> None:
    """``background/<camera>.avi``: ``config.plates`` exposures of the empty studio per camera,
    with the sensor's noise and flicker (random stream 1)."""
    sensor = config.sensor
    for k, cam in enumerate(cameras):
        plates_rng = _rng(seed, clip, k, 1)
        gains = flicker_gains(config.plates, sensor, plates_rng)
        empty = renderer.background(cam).radiance
        with VideoWriter(
            work / "background" / f"{cam.name}.avi", fps, cam.size, sensor.codec, sensor.quality
        ) as vw:
            for p in range(config.plates):
                vw.write(expose(empty, gains[p], sensor, plates_rng))


def _film_frames(
    work: Path,
    renderer: StudioRenderer,
    cameras: Sequence[Camera],
    config: StudioConfig,
    mocap: MocapPositions,
    n: int,
    *,
    clip: str,
    seed: int,
    stature: float,
    capsules: tuple[np.ndarray, np.ndarray],
    offsets: np.ndarray,
    progress: Callable[[int, int], None] | None,
) -> None:
    """``video/<camera>.avi`` and the person and shadow masks ``groundtruth/masks`` and
    ``groundtruth/shadows`` of the first ``n`` frames.

    ``capsules`` are the person's capsules per frame and their materials
    (:func:`~humantrack.render.studio.person.person_capsules`). With
    ``config.bystander.enabled`` the bystander is filmed too: the person masks are the
    tracked person's visible pixels only and the shadow masks hold both people's shadows
    (:class:`~humantrack.render.studio.config.BystanderConfig`). ``offsets`` (B,) are the times
    the exposure samples, in frames from the frame's own time: with more than one (motion blur)
    the radiance is the mean over the poses at those times, and the masks are those of the
    frame's own pose. Sensor noise is random stream 0, flicker stream 2.
    """
    sensor = config.sensor
    fps = mocap.rate_hz
    centre_caps, materials = capsules
    blur = len(offsets)
    other = bystander_capsules(config.bystander, n) if config.bystander.enabled else None
    gt = work / "groundtruth"
    writers = [
        VideoWriter(work / "video" / f"{cam.name}.avi", fps, cam.size, sensor.codec, sensor.quality)
        for cam in cameras
    ]
    noise = [_rng(seed, clip, k, 0) for k in range(len(cameras))]
    gains = [flicker_gains(n, sensor, _rng(seed, clip, k, 2)) for k in range(len(cameras))]
    try:
        for t in range(n):
            if blur > 1:
                sub = MocapPositions(mocap.names, interpolate_mocap(mocap, t + offsets), fps)
                sub_caps, _ = person_capsules(sub, stature, config.person.radius_scale)
            for k, cam in enumerate(cameras):
                if other is None:
                    view = renderer.render_view(cam, centre_caps[t], materials)
                    person = view.person
                else:
                    both = with_bystander(centre_caps[t], materials, other[0][t], other[1])
                    view = renderer.render_view(cam, *both)
                    person = renderer.first_hit_mask(cam, both[0], len(materials), both[2])
                radiance = view.radiance
                if blur > 1:
                    radiance = np.mean(
                        [
                            renderer.render_view(
                                cam,
                                *(
                                    (c, materials)
                                    if other is None
                                    else with_bystander(c, materials, other[0][t], other[1])
                                ),
                            ).radiance
                            for c in sub_caps
                        ],
                        axis=0,
                    )
                writers[k].write(expose(radiance, gains[k][t], sensor, noise[k]))
                name = frame_file_name(t)
                _write_mask(gt / "masks" / cam.name / name, person)
                _write_mask(gt / "shadows" / cam.name / name, view.shadow)
            if progress is not None:
                progress(t + 1, n)
    finally:
        for w in writers:
            w.close()


def _write_settings(
    work: Path,
    config: StudioConfig,
    cameras: Sequence[Camera],
    *,
    clip: str,
    seed: int,
    n: int,
    key: str,
    fps: float,
) -> None:
    """``studio.toml`` (the settings and the cache key) and ``sequence.toml``."""
    settings = config.to_dict()
    settings["synth"] = {
        "clip": clip,
        "seed": int(seed),
        "frames": n,
        "cache_key": key,
        "studio_format": STUDIO_FORMAT,
        "humantrack": __version__,
    }
    atomic_write_text(work / "studio.toml", toml_write.dumps(settings))
    source = {
        "mocap": f"CMU subject 02, clip {clip} ({cmu_clip_paths(clip)[1].name}), mocap.cs.cmu.edu",
        "renderer": "humantrack synthetic studio",
        "seed": int(seed),
    }
    info = SequenceInfo(f"s2like-{clip}", fps, n, tuple(c.name for c in cameras), source)
    write_sequence_info(work, info)


def synthesize_clips(
    clips: Sequence[str],
    out_root: str | Path,
    **kwargs: object,
) -> list[Path]:
    """:func:`synthesize_clip` for several clips; finished clips are kept if a later one fails."""
    return [synthesize_clip(c, out_root, **kwargs) for c in clips]  # type: ignore[arg-type]
