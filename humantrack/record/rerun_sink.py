"""The Rerun recorder: with :mod:`humantrack.record.blueprint` (its default layout) and
:mod:`humantrack.record.frustums`, the only code that talks to Rerun.

A :class:`RerunSink` writes an ``.rrd`` file as the runner goes, so a run that stops early still
leaves a readable recording of the frames it finished. Entity paths follow the rig (Rerun's own
examples): ``world/<cam>`` holds the camera's pose, ``world/<cam>/image`` its pinhole and images,
``world/<cam>/image/...`` 2-D overlays, ``world/<cam>/full`` the full-size frames when they are
recorded; time is the ``frame`` sequence timeline; constant things are static.

Packet entries it records (when present in ``packet.data``)
-------------------------------------------------------------
``gt_markers`` : (15, 3) ndarray
    Ground-truth virtual markers, world mm: ``world/ground_truth`` in 3-D and, projected with
    the project's own lens model (Rerun's pinhole has no distortion),
    ``world/<cam>/image/ground_truth``.
``model_labels`` : dict of camera name to (h, w) uint8
    Part labels of the model (0 background); logged at full image resolution as
    ``world/<cam>/image/model`` segmentation images, with part names as annotations.
``gt_masks``, ``gt_shadows`` : dict of camera name to (H, W) bool
    Ground-truth person and cast-shadow masks, as one segmentation image per view at
    ``world/<cam>/image/truth`` (class 1 person, 2 cast shadow).
``silhouettes`` : dict of camera name to dict
    Silhouette stages (:class:`humantrack.pipeline.stages.SilhouetteStage`): the eq. 5 foreground,
    the shadow mask, the baseline and final silhouettes as segmentation images under
    ``world/<cam>/image/silhouette/``, and the level-set contour as 2-D line strips.
``scalars`` : dict of str to float
    Time series under ``metrics/<name>`` (with a ``scalar_group`` g, ``metrics/<head>/g/<rest>``
    so that the runs of several methods share a panel).
``est_markers`` : (15, 3) ndarray
    The tracker's estimated markers: ``world/<estimate>/skeleton`` in 3-D and projected as
    ``world/<cam>/image/<estimate>/skeleton``.
``est_parts`` : (15, 2, 3) ndarray
    End points of the estimated body's parts, drawn as capsules at ``world/<estimate>/body``
    (radii from ``context.info["part_radii"]``, (15,) mm), coloured by part.
``est_labels`` : dict of camera name to (h, w) uint8
    Part labels of the estimated body (any 1/s resolution); their outlines, per part and in the
    project's own lens model, as ``world/<cam>/image/<estimate>/outline`` line strips.
``layers`` : list of LayerSnapshot
    The particles of every annealing layer (root positions, radius growing with weight) at
    ``world/<estimate>/particles`` on the ``layer`` timeline, which counts layers over the whole
    run (``frame * M + (M - m)``), and each layer's ``beta`` under ``metrics/beta``.
``packet.images``
    RGB frames, JPEG-compressed, as ``world/<cam>/image`` (drawn below the masks).
``full_images`` : dict of camera name to (H, W, 3) uint8
    With ``full_cameras``, the frames at the files' own size, from which ``packet.images``
    were reduced to the working size: JPEG-compressed as ``world/<cam>/full``, under a pinhole
    of the full-size camera (its own intrinsics and resolution), so that the frame can be seen
    at its own resolution; the overlays stay at the working size under ``world/<cam>/image``.
"""

from __future__ import annotations

import errno
import os
import shutil
from collections.abc import Sequence
from pathlib import Path

import cv2
import numpy as np
import rerun as rr
import rerun.blueprint as rrb
import rerun.chunk as rrc

from humantrack.body.layout import PART_NAMES, SKELETON_EDGES
from humantrack.camera import Camera
from humantrack.errors import InputError
from humantrack.pipeline.runner import FramePacket, RunContext
from humantrack.record.blueprint import (
    TRACK_SERIES,
    camera_entity,
    default_blueprint,
    full_entity,
)
from humantrack.record.frustums import log_camera

__all__ = [
    "RerunSink",
    "PART_COLORS",
    "TRACK_SERIES",
    "compact_recording",
    "default_blueprint",
]

#: One colour per part (RGB), left side blue-ish, right side orange-ish, as in the paper's figures.
PART_COLORS: dict[str, tuple[int, int, int]] = {
    "pelvis": (200, 200, 200),
    "torso": (170, 170, 170),
    "head": (230, 210, 180),
    "upper_arm_l": (60, 110, 230),
    "lower_arm_l": (80, 150, 240),
    "hand_l": (120, 190, 250),
    "upper_arm_r": (240, 150, 40),
    "lower_arm_r": (245, 180, 70),
    "hand_r": (250, 210, 120),
    "thigh_l": (40, 80, 200),
    "shin_l": (60, 120, 220),
    "foot_l": (100, 160, 240),
    "thigh_r": (220, 110, 20),
    "shin_r": (235, 140, 50),
    "foot_r": (245, 175, 90),
}
#: Frames between flushes of the recording stream (keeps the SDK's buffers from growing).
FLUSH_EVERY = 20
_GT_COLOR = (40, 220, 90)
_EST_COLOR = (250, 60, 60)
_TRUTH_COLORS = {1: (40, 220, 90), 2: (220, 40, 200)}
#: Silhouette stages logged, with their class id in the silhouette annotation context.
_SILHOUETTE_CLASSES = {"eq5": 1, "shadow": 2, "baseline": 3, "improved": 4}
_SILHOUETTE_COLORS = {1: (80, 160, 255), 2: (220, 40, 200), 3: (255, 140, 0), 4: (40, 220, 90)}


#: 2-D draw order: the frame below the masks, the masks below the lines (Rerun leaves the order
#: of two images with the same draw order undefined, and gives every image the same default).
_FRAME_ORDER = -10.0
_MASK_ORDER = 0.0


class RerunSink:
    """Record a run to an ``.rrd`` file (see the module notes for what is logged).

    Parameters
    ----------
    path : str or Path
        The ``.rrd`` file to write (its folder is created).
    application_id : str
        Rerun application id.
    jpeg_quality : int
        Quality of the JPEG-compressed RGB frames.
    frustum_mm : float
        Distance of the drawn image plane from each camera centre, mm.
    series : sequence of (str, str)
        Time-series panels of the default blueprint (see :func:`default_blueprint`).
    estimate_name : str
        Entity name of the tracker's estimate (``world/<estimate_name>/...``).
    scalar_group : str, optional
        Group inserted in the scalars' entity paths (see the module notes).
    record_images, record_truth, record_silhouettes : bool
        Whether to log the camera frames, the ground truth (masks and skeleton) and the
        silhouette stages when packets carry them.
    recording_id : str, optional
        Rerun recording id (default: the run's name); two files with the same id open as one
        recording.
    silhouette_stages : sequence of str
        Which silhouette stages to log (default all: ``eq5``, ``shadow``, ``baseline``,
        ``improved`` and ``contour``).
    part_frames : int
        When > 0, start a new file every ``part_frames`` frames (``<stem>.part<frame>.rrd``
        beside ``path``, same recording id, the static rig and annotations logged again), so
        that a long run's memory stays bounded: the SDK's recording stream grew by 0.1-0.16 MB
        per tracked frame and gave it back only when replaced (docs/performance.md). Open all
        parts together (``rerun <stem>*.rrd``). 0 writes one file.
    compact : bool
        Rewrite the file when the recording ends (:func:`compact_recording`); it holds the
        whole recording in memory meanwhile, so it is for bounded runs such as the demo.
    masks_as_png : bool
        Log the ground-truth and silhouette masks as colour PNG overlays (``EncodedImage``,
        about 4 kB each) instead of ``SegmentationImage`` (about 17 kB each in an ``.rrd``),
        so that long recordings stay small.
    full_cameras : sequence of Camera
        The cameras at the files' own size (:attr:`humantrack.io.sequence.Sequence.full_cameras`),
        to record the full-size frames the packets carry (``packet.data["full_images"]``) at
        ``world/<cam>/full``, each under a pinhole of that size; only the cameras whose size is
        not the working camera's of the same name. Empty (default): not recorded.

    Attributes
    ----------
    keep_open : bool
        When true, :meth:`close` only flushes, so that several runs (the demo's methods) log to
        one recording; set it false before the last close.
    """

    def __init__(
        self,
        path: str | Path,
        application_id: str = "humantrack",
        jpeg_quality: int = 75,
        frustum_mm: float = 400.0,
        series: Sequence[tuple[str, str]] = (("metrics", "metrics"),),
        estimate_name: str = "estimate",
        scalar_group: str | None = None,
        record_images: bool = True,
        record_truth: bool = True,
        record_silhouettes: bool = True,
        recording_id: str | None = None,
        masks_as_png: bool = False,
        silhouette_stages: Sequence[str] = ("eq5", "shadow", "baseline", "improved", "contour"),
        compact: bool = False,
        part_frames: int = 0,
        full_cameras: Sequence[Camera] = (),
    ) -> None:
        if part_frames < 0 or (part_frames and compact):
            raise InputError(f"part_frames: expected >= 0 (and 0 with compact), got {part_frames}")
        self.path = Path(path)
        self.part_frames = int(part_frames)
        self.application_id = application_id
        self.jpeg_quality = int(jpeg_quality)
        self.frustum_mm = float(frustum_mm)
        self.series = tuple(series)
        self.estimate_name = estimate_name
        self.scalar_group = scalar_group
        self.record_images = record_images
        self.record_truth = record_truth
        self.record_silhouettes = record_silhouettes
        self.recording_id = recording_id
        self.masks_as_png = masks_as_png
        self.silhouette_stages = tuple(silhouette_stages)
        self.compact = compact
        self.full_cameras = list(full_cameras)
        self._full: list[Camera] = []
        self._blueprint: rrb.Blueprint | None = None
        self.keep_open = False
        self.rec: rr.RecordingStream | None = None
        self._recording_id = ""
        self._frames_written = 0
        self.cameras: list[Camera] = []
        self.part_radii = np.full(len(PART_NAMES), 40.0)

    def open(self, context: RunContext) -> None:
        """Start the recording (static rig and annotations); continue it if already open."""
        radii = context.info.get("part_radii")
        if radii is not None:
            self.part_radii = np.asarray(radii, dtype=np.float64)
        if self.rec is not None:
            return
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.cameras = list(context.cameras)
        sizes = {c.name: tuple(c.size) for c in self.cameras}
        self._full = [
            c for c in self.full_cameras if c.name in sizes and tuple(c.size) != sizes[c.name]
        ]
        self._blueprint = default_blueprint(
            self.cameras, self.series, self._full, silhouettes=self.record_silhouettes
        )
        self._recording_id = self.recording_id or f"{context.name}"
        self.rec = self._start_stream(self.path)

    def _start_stream(self, path: Path) -> rr.RecordingStream:
        """A recording stream saving to ``path``, with the static rig and annotations logged."""
        rec = rr.RecordingStream(self.application_id, recording_id=self._recording_id)
        rec.save(path, default_blueprint=self._blueprint)
        rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        rec.log(
            "world",
            rr.AnnotationContext(
                [(0, "background", (0, 0, 0, 0))]
                + [(i + 1, name, PART_COLORS[name]) for i, name in enumerate(PART_NAMES)]
            ),
            static=True,
        )
        for cam in self.cameras:
            entity = camera_entity(cam)
            rec.log(
                f"{entity}/image/truth",
                rr.AnnotationContext(
                    [
                        (0, "background", (0, 0, 0, 0)),
                        (1, "person", _TRUTH_COLORS[1]),
                        (2, "cast shadow", _TRUTH_COLORS[2]),
                    ]
                ),
                static=True,
            )
            rec.log(
                f"{entity}/image/silhouette",
                rr.AnnotationContext(
                    [
                        (0, "background", (0, 0, 0, 0)),
                        (1, "eq. 5 foreground", _SILHOUETTE_COLORS[1]),
                        (2, "eq. 6 shadow", _SILHOUETTE_COLORS[2]),
                        (3, "baseline silhouette", _SILHOUETTE_COLORS[3]),
                        (4, "improved silhouette", _SILHOUETTE_COLORS[4]),
                    ]
                ),
                static=True,
            )
            log_camera(rec, entity, cam, self.frustum_mm)
            frame_order = rr.EncodedImage.from_fields(draw_order=_FRAME_ORDER)
            rec.log(f"{entity}/image", frame_order, static=True)
        for cam in self._full:
            log_camera(rec, camera_entity(cam), cam, self.frustum_mm, image=full_entity(cam))
        return rec

    def write(self, packet: FramePacket) -> None:
        rec = self.rec
        if rec is None:
            raise RuntimeError("RerunSink.write before open")
        if (
            self.part_frames
            and self._frames_written
            and not (self._frames_written % self.part_frames)
        ):
            rec = self._next_part(int(packet.index))
        rec.set_time("frame", sequence=int(packet.index))
        self._frames_written += 1
        if self._frames_written % FLUSH_EVERY == 0:
            # Without a periodic flush the SDK's buffers grew with the run (peak RSS of
            # `humantrack track` +22% from 100 to 400 frames); with it memory stays flat.
            rec.flush()
        for cam in self.cameras:
            image = packet.images.get(cam.name) if self.record_images else None
            if image is not None:
                rec.log(f"{camera_entity(cam)}/image", self._frame(image))
        full_images = packet.data.get("full_images", {}) if self.record_images else {}
        for cam in self._full:
            image = full_images.get(cam.name)
            if image is not None:
                rec.log(full_entity(cam), self._frame(image))
        markers = packet.data.get("gt_markers") if self.record_truth else None
        if markers is not None:
            self.log_skeleton("world/ground_truth", markers)
        labels = packet.data.get("model_labels")
        if labels is not None:
            for cam in self.cameras:
                if cam.name in labels:
                    full = _to_full_resolution(labels[cam.name], cam)
                    rec.log(
                        f"{camera_entity(cam)}/image/model",
                        rr.SegmentationImage(full, opacity=0.5),
                    )
        masks = packet.data.get("gt_masks", {}) if self.record_truth else {}
        shadows = packet.data.get("gt_shadows", {}) if self.record_truth else {}
        for cam in self.cameras:
            if cam.name in masks or cam.name in shadows:
                truth = np.zeros((cam.height, cam.width), dtype=np.uint8)
                if cam.name in shadows:
                    truth[shadows[cam.name]] = 2
                if cam.name in masks:
                    truth[masks[cam.name]] = 1
                rec.log(f"{camera_entity(cam)}/image/truth", self._mask(truth, _TRUTH_COLORS, 0.4))
        for cam in self.cameras:
            sil = packet.data.get("silhouettes", {}).get(cam.name)
            if sil is None or not self.record_silhouettes:
                continue
            base = f"{camera_entity(cam)}/image/silhouette"
            for stage, class_id in _SILHOUETTE_CLASSES.items():
                if stage in sil and stage in self.silhouette_stages:
                    classes = sil[stage].astype(np.uint8) * class_id
                    rec.log(f"{base}/{stage}", self._mask(classes, _SILHOUETTE_COLORS, 0.5))
            if sil.get("contours") and "contour" in self.silhouette_stages:
                rec.log(
                    f"{base}/contour",
                    rr.LineStrips2D(sil["contours"], radii=0.8, colors=(255, 220, 0)),
                )
        self._log_estimate(packet)
        for name, value in packet.data.get("scalars", {}).items():
            rec.log(self._scalar_entity(name), rr.Scalars([float(value)]))
        layers = packet.data.get("layers")
        if layers:
            self._log_layers(packet.index, layers)

    def _frame(self, image: np.ndarray):
        """An RGB frame (H, W, 3) uint8, JPEG-compressed."""
        return rr.Image(image).compress(jpeg_quality=self.jpeg_quality)

    def _mask(self, classes: np.ndarray, colors: dict, opacity: float):
        """A class image (H, W) uint8 as a segmentation image or a colour PNG overlay."""
        if not self.masks_as_png:
            return rr.SegmentationImage(classes, opacity=opacity)
        rgba = np.zeros((*classes.shape, 4), dtype=np.uint8)
        for class_id, color in colors.items():
            rgba[classes == class_id] = (*color[::-1], int(255 * opacity))  # OpenCV wants BGRA
        ok, png = cv2.imencode(".png", rgba)
        if not ok:
            raise RuntimeError("cannot encode a mask as PNG")
        return rr.EncodedImage(
            contents=png.tobytes(), media_type="image/png", draw_order=_MASK_ORDER
        )

    def _scalar_entity(self, name: str) -> str:
        if self.scalar_group is None:
            return f"metrics/{name}"
        head, _, rest = name.partition("/")
        return f"metrics/{head}/{self.scalar_group}" + (f"/{rest}" if rest else "")

    def _log_estimate(self, packet: FramePacket) -> None:
        rec = self.rec
        assert rec is not None
        base = f"world/{self.estimate_name}"
        est = packet.data.get("est_markers")
        if est is not None:
            self.log_skeleton(
                f"{base}/skeleton",
                est,
                color=_EST_COLOR,
                image_name=f"{self.estimate_name}/skeleton",
            )
        parts = packet.data.get("est_parts")
        if parts is not None:
            rec.log(f"{base}/body", _capsules(parts, self.part_radii))
        for cam in self.cameras:
            labels = packet.data.get("est_labels", {}).get(cam.name)
            if labels is None:
                continue
            strips, ids = _label_outlines(labels, cam.height // labels.shape[0])
            rec.log(
                f"{camera_entity(cam)}/image/{self.estimate_name}/outline",
                rr.LineStrips2D(strips, class_ids=ids, radii=1.0),
            )

    def _log_layers(self, frame: int, layers: list) -> None:
        rec = self.rec
        assert rec is not None
        n_layers = len(layers)
        for j, snap in enumerate(layers):
            rec.set_time("layer", sequence=int(frame) * n_layers + j)
            w = np.asarray(snap.weights, dtype=np.float64)
            rel = w / max(float(w.max()), 1e-300)
            colors = np.stack([255 * rel, 80 + 0 * rel, 255 * (1 - rel)], axis=1).astype(np.uint8)
            rec.log(
                f"world/{self.estimate_name}/particles",
                rr.Points3D(snap.roots, radii=4.0 + 16.0 * np.sqrt(rel), colors=colors),
            )
            rec.log(self._scalar_entity(f"beta/layer{snap.layer}"), rr.Scalars([snap.beta]))
        rec.disable_timeline("layer")

    def log_skeleton(
        self,
        entity: str,
        markers: np.ndarray,
        project: bool = True,
        color: tuple[int, int, int] = _GT_COLOR,
        image_name: str = "ground_truth",
    ) -> None:
        """Log 15 markers (15, 3) as points and bones at ``entity`` for the current frame, and
        with ``project`` their projection into every view (the project's lens model) at
        ``world/<cam>/image/<image_name>``."""
        rec = self.rec
        if rec is None:
            raise RuntimeError("RerunSink.log_skeleton before open")
        edges = np.asarray(SKELETON_EDGES)
        rec.log(f"{entity}/markers", rr.Points3D(markers, radii=15.0, colors=color))
        rec.log(f"{entity}/bones", rr.LineStrips3D(markers[edges], radii=8.0, colors=color))
        if not project:
            return
        for cam in self.cameras:
            uv, depth = cam.project(markers, return_depth=True)
            if np.all(depth > 0):
                rec.log(
                    f"{camera_entity(cam)}/image/{image_name}",
                    rr.LineStrips2D(uv[edges], radii=1.5, colors=color),
                )

    def _next_part(self, frame: int) -> rr.RecordingStream:
        """End the current file and continue the recording in ``<stem>.part<frame>.rrd``."""
        assert self.rec is not None
        _flush(self.rec, self.path)
        self.rec.disconnect()
        path = self.path.with_name(f"{self.path.stem}.part{frame:06d}{self.path.suffix}")
        self.rec = self._start_stream(path)
        return self.rec

    def close(self) -> None:
        """Flush; end the recording unless :attr:`keep_open` (then, with ``compact``, rewrite
        the file with fewer, larger chunks: about half the size).

        Raises
        ------
        OSError
            When the recording could not be written: ``ENOSPC`` naming the file when its disk
            is full (Rerun itself only says that its file-writer thread stopped), else ``EIO``.
        """
        if self.rec is None:
            return
        _flush(self.rec, self.path)
        if self.keep_open:
            return
        rec, self.rec = self.rec, None
        rec.disconnect()
        if self.compact:
            compact_recording(self.path, self._blueprint)


#: Below this many free bytes, a stopped file writer is taken to mean a full disk.
_FULL_DISK_BYTES = 1 << 20


def _flush(rec: rr.RecordingStream, path: Path) -> None:
    """``rec.flush()``, with Rerun's error turned into an ``OSError`` that names the file and,
    when the disk is full, says so."""
    try:
        rec.flush()
    except RuntimeError as exc:
        try:
            free = shutil.disk_usage(path.parent).free
        except OSError:
            free = None
        if free is not None and free < _FULL_DISK_BYTES:
            why = f"no space left on device ({free} bytes free); the recording stopped"
            raise OSError(errno.ENOSPC, why, str(path)) from exc
        raise OSError(errno.EIO, f"the recording could not be written ({exc})", str(path)) from exc


def compact_recording(path: str | Path, blueprint: rrb.Blueprint | None = None) -> None:
    """Rewrite an ``.rrd`` with its chunks merged (fewer, larger, better compressed), keeping
    its application and recording ids; the file is replaced atomically. Loads it into memory."""
    path = Path(path)
    reader = rrc.RrdReader(path)
    entry = reader.recordings()[0]
    store = reader.stream().collect()
    tmp = path.with_name(f".{path.name}.compact")
    rec = rr.RecordingStream(entry.application_id, recording_id=entry.recording_id)
    rec.save(tmp, default_blueprint=blueprint)
    rr.send_chunks(store, recording=rec)
    rec.flush()
    rec.disconnect()
    os.replace(tmp, path)


def _capsules(parts: np.ndarray, radii: np.ndarray) -> rr.Capsules3D:
    """Capsules from (15, 2, 3) part end points: Rerun's capsule runs along its local +z."""
    start, axis = parts[:, 0], parts[:, 1] - parts[:, 0]
    length = np.linalg.norm(axis, axis=1)
    d = axis / np.maximum(length, 1e-9)[:, None]
    z = np.array([0.0, 0.0, 1.0])
    cross = np.cross(z, d)  # rotation axis * sin(angle)
    cos = d @ z
    quats = np.concatenate([cross, (1.0 + cos)[:, None]], axis=1)  # unnormalised, xyzw
    flip = cos < -1 + 1e-9  # pointing straight down: half turn about x
    quats[flip] = [1.0, 0.0, 0.0, 0.0]
    quats /= np.linalg.norm(quats, axis=1, keepdims=True)
    return rr.Capsules3D(
        lengths=length,
        radii=radii,
        translations=start,
        quaternions=quats,
        class_ids=np.arange(1, len(parts) + 1),
        fill_mode=rr.components.FillMode.MajorWireframe,
    )


def _label_outlines(labels: np.ndarray, scale: int) -> tuple[list[np.ndarray], list[int]]:
    """Outline of every part in a 1/``scale`` label image, as full-resolution pixel polylines."""
    strips, ids = [], []
    for label in np.unique(labels):
        if label == 0:
            continue
        mask = (labels == label).astype(np.uint8)
        contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        for c in contours:
            pts = c[:, 0, :].astype(np.float64)
            pts = (pts + 0.5) * scale - 0.5
            strips.append(np.vstack([pts, pts[:1]]))
            ids.append(int(label))
    return strips, ids


def _to_full_resolution(image: np.ndarray, cam: Camera) -> np.ndarray:
    """Nearest-neighbour upsampling of a 1/s-scale image to the camera's full size."""
    scale = cam.height // image.shape[0]
    full = np.zeros((cam.height, cam.width), dtype=image.dtype)
    up = np.repeat(np.repeat(image, scale, axis=0), scale, axis=1)
    full[: up.shape[0], : up.shape[1]] = up
    return full
