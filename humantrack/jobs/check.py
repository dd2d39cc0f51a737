"""Check a sequence folder's calibration against its frames: ``humantrack check``.

Per camera: the frames' size against the calibrated size, the frame count, where the
capture-volume centre (the point nearest to every optical axis, least squares) and a floor grid
(z = 0, 500 mm squares, 4 m x 4 m around the centre's foot point) project, and, when the
sequence has background plates, whether the camera sees anyone. Per pair of cameras: distance
between centres and angle between optical axes. Units: a rig whose cameras are on median less
than 100 mm apart (metres read as millimetres) or more than 1 km apart fails; outside 1-20 m it
is a warning (typical rigs are 2-10 m across). Last, when nothing failed, the folder is opened as
``humantrack track`` opens it and every frame and background plate is decoded: what ``track``
would refuse (two frame sources for one camera, plates of another size, a damaged frame in the
middle of a video) fails too.

"Sees no person": on up to ``foreground_frames`` frames spread over the sequence, the share of
pixels differing from the median background plate by more than 40 (of 255, any channel, after a
5 x 5 blur). A camera whose largest share stays under 0.1 % sees no one: it fails. Over 60 %
warns that the plates do not match the camera (moved camera, other lighting).

The module is pure: it reads files and returns a :class:`CheckReport` (with overlay images);
:func:`write_overlays` writes the PNGs and the command line prints :func:`format_report`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from itertools import combinations
from pathlib import Path

import cv2
import numpy as np

from humantrack.camera import Camera, capture_centre, floor_grid, read_calibration_toml
from humantrack.errors import HumantrackError, SequenceError
from humantrack.fileio import atomic_write_bytes
from humantrack.io.sequence import VIDEO_EXTENSIONS, FrameSource, Sequence, SequenceInfo

__all__ = [
    "Finding",
    "CameraCheck",
    "CheckReport",
    "check_sequence",
    "geometry_findings",
    "format_report",
    "write_overlays",
    "MIN_SPREAD_MM",
    "MAX_SPREAD_MM",
]

MIN_SPREAD_MM = 100.0
MAX_SPREAD_MM = 1e6
TYPICAL_SPREAD_MM = (1000.0, 20000.0)
FOREGROUND_THRESHOLD = 40
NO_PERSON_SHARE = 0.001
PLATES_MISMATCH_SHARE = 0.6


@dataclass
class Finding:
    """One check's outcome: ``level`` is "ok", "warn" or "fail"."""

    level: str
    message: str
    camera: str | None = None

    def __str__(self) -> str:
        where = f"camera {self.camera}: " if self.camera else ""
        return f"[{self.level}] {where}{self.message}"


@dataclass
class CameraCheck:
    """What was measured for one camera."""

    name: str
    calibrated_size: tuple[int, int]
    frame_size: tuple[int, int] | None = None
    n_frames: int | None = None
    source: Path | None = None
    centre_px: tuple[float, float] | None = None
    floor_px: tuple[float, float] | None = None
    height_mm: float = 0.0
    foreground_share: float | None = None
    overlay: np.ndarray | None = field(default=None, repr=False)


@dataclass
class CheckReport:
    """Everything :func:`check_sequence` found."""

    root: Path
    centre: np.ndarray
    cameras: list[CameraCheck]
    pairs: list[tuple[str, str, float, float]]
    findings: list[Finding]
    calibration: list[Camera] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        """No check failed."""
        return not any(f.level == "fail" for f in self.findings)


def _find_source(root: Path, name: str, video: str, images: str) -> Path | None:
    for ext in VIDEO_EXTENSIONS:
        if (root / video / f"{name}{ext}").is_file():
            return root / video / f"{name}{ext}"
    folder = root / images / name
    return folder if folder.is_dir() else None


def _sample(src: FrameSource, indices: list[int]) -> list[np.ndarray]:
    out = []
    for i in indices:
        for _, img in src.frames(i, i + 1):
            out.append(img)
    return out


def _spread(n: int, k: int) -> list[int]:
    return sorted({int(round(x)) for x in np.linspace(0, n - 1, min(k, n))}) if n > 0 else []


def _foreground_share(frames: list[np.ndarray], plates: list[np.ndarray]) -> float:
    bg = np.median(np.stack(plates), axis=0).astype(np.float32)
    bg = cv2.GaussianBlur(bg, (5, 5), 0)
    shares = []
    for img in frames:
        diff = np.abs(cv2.GaussianBlur(img.astype(np.float32), (5, 5), 0) - bg).max(axis=2)
        shares.append(float(np.mean(diff > FOREGROUND_THRESHOLD)))
    return max(shares) if shares else 0.0


def _draw(image: np.ndarray, cam: Camera, centre: np.ndarray, grid: np.ndarray) -> np.ndarray:
    canvas = np.ascontiguousarray(image[:, :, ::-1]).copy()
    scale = max(1, round(max(cam.size) / 640))

    def poly(points: np.ndarray, colour: tuple[int, int, int]) -> None:
        uv, z = cam.project(points, return_depth=True)
        good = (z > 1.0) & np.all(np.isfinite(uv), axis=1) & np.all(np.abs(uv) < 1e5, axis=1)
        for a, b, ga, gb in zip(uv[:-1], uv[1:], good[:-1], good[1:], strict=True):
            if ga and gb:
                p, q = tuple(int(round(v)) for v in a), tuple(int(round(v)) for v in b)
                cv2.line(canvas, p, q, colour, scale, cv2.LINE_AA)

    for line in grid:
        poly(line, (0, 200, 255))
    for axis, colour in ((0, (0, 0, 255)), (1, (0, 255, 0)), (2, (255, 0, 0))):
        end = np.zeros(3)
        end[axis] = 500.0
        poly(np.linspace(np.zeros(3), end, 8), colour)
    uv, z = cam.project(centre[None], return_depth=True)
    if z[0] > 0 and np.all(np.isfinite(uv)):
        u, v = (int(round(x)) for x in uv[0])
        cv2.drawMarker(canvas, (u, v), (0, 0, 255), cv2.MARKER_CROSS, 12 * scale, 2 * scale)
    cv2.putText(
        canvas,
        cam.name,
        (4, 14 * scale),
        cv2.FONT_HERSHEY_SIMPLEX,
        0.45 * scale,
        (255, 255, 255),
        scale,
        cv2.LINE_AA,
    )
    return canvas[:, :, ::-1].copy()


def _projection(cam: Camera, point: np.ndarray) -> tuple[tuple[float, float] | None, bool]:
    uv, z = cam.project(point[None], return_depth=True)
    if not (z[0] > 0 and np.all(np.isfinite(uv))):
        return None, False
    return (float(uv[0, 0]), float(uv[0, 1])), bool(cam.in_image(uv)[0])


def _check_view(cam: Camera, chk: CameraCheck, centre: np.ndarray, findings: list[Finding]) -> None:
    """Where the capture-volume centre ``centre`` (3,) mm and the floor below it project in
    ``cam``, and the camera's height: fills ``chk.centre_px`` and ``chk.floor_px``."""
    foot = np.array([centre[0], centre[1], 0.0])
    chk.centre_px, centre_in = _projection(cam, centre)
    chk.floor_px, floor_in = _projection(cam, foot)
    if chk.centre_px is None:
        findings.append(Finding("fail", "the capture-volume centre is behind the camera", cam.name))
    elif not centre_in:
        u, v = chk.centre_px
        findings.append(
            Finding(
                "fail",
                f"the capture-volume centre projects outside the image, at ({u:.0f}, "
                f"{v:.0f}) in {cam.width}x{cam.height}",
                cam.name,
            )
        )
    if not floor_in:
        findings.append(
            Finding(
                "warn",
                "the floor below the capture-volume centre is not "
                "in view (is the world z axis up?)",
                cam.name,
            )
        )
    if chk.height_mm < 0:
        findings.append(
            Finding(
                "warn",
                f"the camera is {-chk.height_mm:.0f} mm below the "
                "floor z = 0 (is the world z axis up?)",
                cam.name,
            )
        )


def _open_frames(
    root: Path, cam: Camera, chk: CameraCheck, findings: list[Finding]
) -> tuple[Path, FrameSource, list[np.ndarray]] | None:
    """Find and open the camera's video or image folder and read its first frame: the path
    found, the source and ``[first frame]``. Fills ``chk.source``, ``chk.n_frames`` and
    ``chk.frame_size``; None (and a failed finding) when there are no frames or they cannot be
    read."""
    where = _find_source(root, cam.name, "video", "images")
    if where is None:
        findings.append(
            Finding(
                "fail",
                f"no frames: expected video/{cam.name}.avi or images/{cam.name}/",
                cam.name,
            )
        )
        return None
    try:
        src = FrameSource(where, cam.name)
        chk.source, chk.n_frames, chk.frame_size = src.path, src.n_frames, src.size()
        src.check_readable()
        first = _sample(src, [0])
    except Exception as exc:  # noqa: BLE001 - any unreadable source is a failed check
        findings.append(Finding("fail", f"cannot read {where}: {exc}", cam.name))
        return None
    return where, src, first


def _check_frames(
    cam: Camera, chk: CameraCheck, n_frames: int, where: Path, findings: list[Finding]
) -> None:
    """The frames' size against the calibrated size and their count against ``n_frames`` (from
    ``sequence.toml``); ``where`` is the video or folder they were read from."""
    if chk.frame_size != tuple(cam.size):
        fw, fh = chk.frame_size
        findings.append(
            Finding(
                "fail",
                f"frames are {fw}x{fh} but the calibration says {cam.width}x{cam.height} ({where})",
                cam.name,
            )
        )
    else:
        findings.append(Finding("ok", f"frames {cam.width}x{cam.height} as calibrated", cam.name))
    if chk.n_frames != n_frames:
        findings.append(
            Finding(
                "fail",
                f"{chk.n_frames} frames, sequence.toml says n_frames = {n_frames}",
                cam.name,
            )
        )


def _check_foreground(
    root: Path,
    cam: Camera,
    chk: CameraCheck,
    src: FrameSource,
    foreground_frames: int,
    findings: list[Finding],
) -> None:
    """Whether the camera sees anyone, against its background plates (when it has plates of its
    frames' shape): fills ``chk.foreground_share`` (see the module notes)."""
    plates_at = _find_source(root, cam.name, "background", "background")
    if plates_at is None or not chk.n_frames:
        return
    plates = FrameSource(plates_at, cam.name)
    plate_images = _sample(plates, _spread(plates.n_frames, 10))
    frames = _sample(src, _spread(chk.n_frames, foreground_frames))
    if not (plate_images and frames and plate_images[0].shape == frames[0].shape):
        return
    chk.foreground_share = _foreground_share(frames, plate_images)
    if chk.foreground_share < NO_PERSON_SHARE:
        findings.append(
            Finding(
                "fail",
                f"sees no person: at most {100 * chk.foreground_share:.2f} % of "
                f"the pixels differ from the background plates on {len(frames)} frames "
                f"(expected at least {100 * NO_PERSON_SHARE:.1f} %)",
                cam.name,
            )
        )
    elif chk.foreground_share > PLATES_MISMATCH_SHARE:
        findings.append(
            Finding(
                "warn",
                f"{100 * chk.foreground_share:.0f} % of the pixels differ from "
                "the background plates: moved camera or other lighting?",
                cam.name,
            )
        )


def _camera_pairs(cams: list[Camera]) -> list[tuple[str, str, float, float]]:
    """``(name a, name b, distance between centres mm, angle between optical axes deg)`` for
    every pair of cameras."""
    pairs = []
    for a, b in combinations(cams, 2):
        dist = float(np.linalg.norm(a.center - b.center))
        cosang = float(np.clip(a.optical_axis @ b.optical_axis, -1.0, 1.0))
        pairs.append((a.name, b.name, dist, float(np.degrees(np.arccos(cosang)))))
    return pairs


def _spread_finding(median: float) -> Finding:
    """Judge the median distance between camera centres, mm: metres read as millimetres, mm read
    as metres, an unusual rig or a typical one."""
    if median < MIN_SPREAD_MM:
        return Finding(
            "fail",
            f"cameras are {median:.3g} mm apart (median): millimetres apart, so the "
            "calibration's translations are probably in metres (convert with "
            "--length-unit m)",
        )
    if median > MAX_SPREAD_MM:
        return Finding(
            "fail",
            f"cameras are {median / 1e6:.3g} km apart (median): translations in mm "
            "read as metres? (convert with --length-unit mm)",
        )
    if not TYPICAL_SPREAD_MM[0] <= median <= TYPICAL_SPREAD_MM[1]:
        return Finding(
            "warn",
            f"cameras are {median / 1000:.3g} m apart (median); typical rigs are 2-10 m across",
        )
    return Finding("ok", f"cameras are {median / 1000:.3g} m apart (median)")


def geometry_findings(cams: list[Camera]) -> list[Finding]:
    """The unit and visibility checks of the calibration alone (no frames read): where the
    capture-volume centre and the floor below it project in every camera, and the rig's spread
    (metres read as millimetres). ``humantrack track`` refuses a sequence with a failed one.

    Parameters
    ----------
    cams : list of Camera
        At least one camera.

    Returns
    -------
    list of Finding
    """
    findings: list[Finding] = []
    centre = capture_centre(cams)
    for cam in cams:
        chk = CameraCheck(cam.name, tuple(cam.size), height_mm=float(cam.center[2]))
        _check_view(cam, chk, centre, findings)
    pairs = _camera_pairs(cams)
    if pairs:
        findings.append(_spread_finding(float(np.median([p[2] for p in pairs]))))
    return findings


def check_sequence(
    root: str | Path, *, foreground_frames: int = 5, overlays: bool = True
) -> CheckReport:
    """Run every check on the sequence folder ``root`` (see the module notes).

    Raises
    ------
    InputError
        ``sequence.toml`` or ``calibration.toml`` cannot be read at all (nothing to check).
    """
    root = Path(root)
    info = SequenceInfo.read(root / "sequence.toml")
    calib = root / "calibration.toml"
    if not calib.is_file():
        raise SequenceError(
            "calibration.toml is missing: expected one table per camera (docs/sequence-format.md)",
            path=calib,
        )
    by_name = {c.name: c for c in read_calibration_toml(calib)}
    findings: list[Finding] = []
    cams = []
    for name in info.cameras:
        if name in by_name:
            cams.append(by_name[name])
        else:
            findings.append(
                Finding("fail", f"no table in calibration.toml (it has {', '.join(by_name)})", name)
            )
    if not cams:
        return CheckReport(root, np.zeros(3), [], [], findings)
    centre = capture_centre(cams)
    grid = floor_grid(centre)
    checks = []
    for cam in cams:
        chk = CameraCheck(cam.name, tuple(cam.size), height_mm=float(cam.center[2]))
        checks.append(chk)
        _check_view(cam, chk, centre, findings)
        opened = _open_frames(root, cam, chk, findings)
        if opened is None:
            continue
        where, src, first = opened
        _check_frames(cam, chk, info.n_frames, where, findings)
        if overlays and first:
            chk.overlay = _draw(first[0], cam, centre, grid)
        try:
            _check_foreground(root, cam, chk, src, foreground_frames, findings)
        except HumantrackError as exc:  # a damaged frame or plate: a failed check, not a stop
            findings.append(Finding("fail", str(exc), cam.name))
    pairs = _camera_pairs(cams)
    if pairs:
        findings.append(_spread_finding(float(np.median([p[2] for p in pairs]))))
    if not any(f.level == "fail" for f in findings):
        _check_as_track(root, findings)
    return CheckReport(root, centre, checks, pairs, findings, cams)


def _check_as_track(root: Path, findings: list[Finding]) -> None:
    """Open the folder as ``humantrack track`` does and decode every frame and plate: whatever
    it would refuse (two frame sources for a camera, plates of another size, a frame that cannot
    be decoded anywhere in a video) is a failed check."""
    try:
        seq = Sequence(root)
        for name in seq.camera_names:
            plates = seq.background(name)
            for src in (seq.sources[name], plates):
                for _ in () if src is None else src.frames():
                    pass
    except HumantrackError as exc:
        camera = getattr(exc, "camera", None)
        findings.append(Finding("fail", f"track would refuse it: {exc}", camera))


def format_report(report: CheckReport) -> str:
    """The report as text: a camera table, a pair table and every finding."""
    lines = [
        f"calibration check of {report.root}",
        f"capture-volume centre (nearest to every optical axis): "
        f"({report.centre[0]:.0f}, {report.centre[1]:.0f}, {report.centre[2]:.0f}) mm",
        "",
        f"{'camera':<10} {'calibrated':>11} {'frames':>11} {'count':>6} {'height mm':>9} "
        f"{'centre px':>14} {'floor px':>14} {'fg share':>8}",
    ]

    def px(p: tuple[float, float] | None) -> str:
        return "behind" if p is None else f"({p[0]:.0f}, {p[1]:.0f})"

    for c in report.cameras:
        size = "-" if c.frame_size is None else f"{c.frame_size[0]}x{c.frame_size[1]}"
        fg = "-" if c.foreground_share is None else f"{100 * c.foreground_share:.1f}%"
        cal = f"{c.calibrated_size[0]}x{c.calibrated_size[1]}"
        count = "-" if c.n_frames is None else str(c.n_frames)
        lines.append(
            f"{c.name:<10} {cal:>11} {size:>11} {count:>6} {c.height_mm:>9.0f} "
            f"{px(c.centre_px):>14} {px(c.floor_px):>14} {fg:>8}"
        )
    if report.pairs:
        lines += ["", f"{'pair':<16} {'distance mm':>12} {'axis angle deg':>15}"]
        for a, b, d, ang in report.pairs:
            lines.append(f"{a + ' - ' + b:<16} {d:>12.0f} {ang:>15.1f}")
    lines += [
        "",
        *(str(f) for f in report.findings),
        "",
        "result: " + ("ok" if report.ok else "FAILED"),
    ]
    return "\n".join(lines)


def write_overlays(report: CheckReport, out: str | Path) -> list[Path]:
    """Write ``<camera>_check.png`` per camera with an overlay; returns the paths."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for c in report.cameras:
        if c.overlay is not None:
            path = out / f"{c.name}_check.png"
            ok, data = cv2.imencode(".png", c.overlay[:, :, ::-1])
            if ok:
                atomic_write_bytes(path, data.tobytes())
                paths.append(path)
    return paths
