"""Small files in the layouts of HumanEva and of peers (anipose, Pose2Sim, EasyMocap), built in a
temporary folder: 64 x 48 MJPG videos of a few frames, a 3-camera rig about 3 m from the origin,
and synthetic Plug-in Gait mocap of an upright subject (segment frames aligned with the world).
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from humantrack.camera import Camera, look_at, write_calibration_toml, write_humaneva_cal

SIZE = (64, 48)
FOCAL = 60.0

# Segment origins of the standing subject (mm, world z up, facing +x, left = +y).
ORIGINS = {
    "PELO": (0.0, 0.0, 1000.0),
    "TRXO": (0.0, 0.0, 1500.0),
    "HEDO": (0.0, 0.0, 1600.0),
    "LFEP": (0.0, 100.0, 950.0),
    "LFEO": (0.0, 100.0, 500.0),
    "LTIO": (0.0, 100.0, 80.0),
    "RFEP": (0.0, -100.0, 950.0),
    "RFEO": (0.0, -100.0, 500.0),
    "RTIO": (0.0, -100.0, 80.0),
    "LCLO": (0.0, 180.0, 1450.0),
    "LHUO": (0.0, 200.0, 1150.0),
    "LRAO": (0.0, 200.0, 900.0),
    "RCLO": (0.0, -180.0, 1450.0),
    "RHUO": (0.0, -200.0, 1150.0),
    "RRAO": (0.0, -200.0, 900.0),
    "LSHO": (0.0, 207.0, 1460.0),
    "RSHO": (0.0, -207.0, 1460.0),
}
SEGMENTS = ("PEL", "HED", "LFE", "LTI", "RFE", "RTI", "LHU", "LRA", "RHU", "RRA")
SHOULDER_OFFSET = 40.0
STEP_MM = 10.0  # the subject walks +x this far per mocap frame


def rig(names=("C1", "C2", "C3"), size=SIZE, scale_mm: float = 1.0) -> list[Camera]:
    """Cameras about 3 m out, 2.4 m high, aimed at (0, 0, 900)."""
    cams = []
    for i, name in enumerate(names):
        a = 2 * np.pi * i / len(names) + 0.3
        pos = np.array([3000 * np.cos(a), 3000 * np.sin(a), 2400.0])
        cam = look_at(name, pos, (0, 0, 900), size=size, focal=FOCAL)
        if scale_mm != 1.0:
            cam = Camera(cam.name, cam.size, cam.K, cam.dist, cam.R, cam.t * scale_mm)
        cams.append(cam)
    return cams


def frame_image(i: int, size=SIZE, person: bool = True) -> np.ndarray:
    """RGB frame: grey background and, with ``person``, a bright block moving right."""
    w, h = size
    img = np.full((h, w, 3), 60, np.uint8)
    img[h - 10 :, :] = 90
    if person:
        x = 10 + 6 * i
        img[10:40, x : x + 10] = (230, 200, 40)
    return img


def write_video(path: Path, n: int, size=SIZE, person: bool = True, fps: float = 60.0) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), fps, size)
    assert writer.isOpened()
    for i in range(n):
        writer.write(frame_image(i, size, person)[:, :, ::-1])
    writer.release()
    return path


def write_images(folder: Path, n: int, size=SIZE) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    for i in range(n):
        cv2.imwrite(str(folder / f"{i:06d}.png"), frame_image(i, size)[:, :, ::-1])
    return folder


def mocap_positions(n: int) -> tuple[list[str], np.ndarray]:
    """Labels and (n, M, 3) positions: origins plus P (up), A (+x), L (+y) axis points."""
    labels = list(ORIGINS)
    rows = [np.array(p, dtype=float) for p in ORIGINS.values()]
    for seg in SEGMENTS:
        o = np.array(ORIGINS[seg + "O"])
        for suffix, axis in (("P", (0, 0, 100)), ("A", (100, 0, 0)), ("L", (0, 100, 0))):
            if seg + suffix in labels:  # LFEP, RFEP: the femur's P point is the hip centre
                continue
            labels.append(seg + suffix)
            rows.append(o + np.array(axis, dtype=float))
    base = np.array(rows)
    steps = np.arange(n)[:, None, None] * np.array([STEP_MM, 0.0, 0.0])
    return labels, base[None] + steps


def write_mocap_mat(path: Path, labels: list[str], positions: np.ndarray) -> Path:
    """A .mat as HumanEva's: ``Markers`` and ``ParameterGroup(POINT).Parameter(LABELS)``."""
    from scipy.io import savemat

    def struct(**fields):
        out = np.zeros((1, 1), dtype=[(k, object) for k in fields])
        for k, v in fields.items():
            out[0, 0][k] = v
        return out

    cell = np.empty((1, len(labels)), dtype=object)
    cell[0, :] = labels
    point = struct(
        name=np.array(["POINT"], dtype=object),
        Parameter=struct(name=np.array(["LABELS"], dtype=object), data=cell),
    )
    trial = struct(
        name=np.array(["TRIAL"], dtype=object),
        Parameter=struct(name=np.array(["RATE"], dtype=object), data=np.array([[120.0]])),
    )
    groups = np.concatenate([trial, point], axis=1)
    path.parent.mkdir(parents=True, exist_ok=True)
    savemat(str(path), {"Markers": positions, "ParameterGroup": groups})
    return path


def write_humaneva_subject(
    root: Path,
    subject: str = "S2",
    trial: str = "Combo_1",
    cameras=("C1", "C2", "C3"),
    n_video: int = 5,
    *,
    ofs: dict[str, tuple[float, float, float]] | None = None,
    video_frames: dict[str, int] | None = None,
    mocap_frames: int | None = None,
    background: bool = True,
    mocap: bool = True,
) -> Path:
    """A HumanEva subject folder with one trial; returns the subject folder."""
    sub = root / subject
    cams = rig(cameras)
    for cam in cams:
        n = (video_frames or {}).get(cam.name, n_video)
        write_video(sub / "Image_Data" / f"{trial}_({cam.name}).avi", n)
        write_humaneva_cal(sub / "Calibration_Data" / f"{cam.name}.cal", cam)
        if background:
            write_video(sub / "Background" / f"Background_1_({cam.name}).avi", 3, person=False)
        if ofs is not None:
            (sub / "Sync_Data").mkdir(parents=True, exist_ok=True)
            values = ofs[cam.name]
            (sub / "Sync_Data" / f"{trial}_({cam.name}).ofs").write_text(
                "".join(f"{v}\n" for v in values)
            )
    if mocap:
        labels, pos = mocap_positions(mocap_frames or 2 * n_video + 4)
        write_mocap_mat(sub / "Mocap_Data" / f"{trial}.mat", labels, pos)
        (sub / "Mocap_Data" / f"{subject}.mp").write_text(
            f"$LShoulderOffset = {SHOULDER_OFFSET}\n$RShoulderOffset = {SHOULDER_OFFSET}\n"
            "$LKneeWidth = 100\n"
        )
    return sub


def write_anipose_folder(root: Path, cameras=("A", "B", "C"), n: int = 4, unit_mm: float = 1.0):
    """anipose: calibration/calibration.toml and videos-raw/vid-cam<X>.avi."""
    cams = rig(cameras)
    write_calibration_toml(root / "calibration" / "calibration.toml", cams, length_unit_mm=unit_mm)
    for cam in cams:
        write_video(root / "videos-raw" / f"vid-cam{cam.name}.avi", n)
    return cams


def write_easymocap_folder(root: Path, cameras=("01", "02"), n: int = 4, images: bool = False):
    """EasyMocap: intri.yml, extri.yml (metres) and videos/<cam>.avi or images/<cam>/."""
    cams = rig(cameras)
    root.mkdir(parents=True, exist_ok=True)
    intri = cv2.FileStorage(str(root / "intri.yml"), cv2.FILE_STORAGE_WRITE)
    extri = cv2.FileStorage(str(root / "extri.yml"), cv2.FILE_STORAGE_WRITE)
    intri.startWriteStruct("names", cv2.FileNode_SEQ)
    for cam in cams:
        intri.write("", cam.name)
    intri.endWriteStruct()
    extri.startWriteStruct("names", cv2.FileNode_SEQ)
    for cam in cams:
        extri.write("", cam.name)
    extri.endWriteStruct()
    for cam in cams:
        intri.write(f"K_{cam.name}", cam.K)
        intri.write(f"dist_{cam.name}", cam.dist.reshape(1, 5))
        extri.write(f"R_{cam.name}", cam.rvec.reshape(3, 1))
        extri.write(f"Rot_{cam.name}", cam.R)
        extri.write(f"T_{cam.name}", (cam.t / 1000.0).reshape(3, 1))
    intri.release()
    extri.release()
    for cam in cams:
        if images:
            write_images(root / "images" / cam.name, n)
        else:
            write_video(root / "videos" / f"{cam.name}.avi", n)
    return cams


def write_qca(path: Path, cams: list[Camera]) -> Path:
    """A Qualisys .qca.txt of ``cams`` (no lens distortion): intrinsics in 1/64 pixel, centres
    in mm, rotations in Qualisys's camera frame (y and z opposite to OpenCV's)."""
    rows = []
    for cam in cams:
        w, h = cam.size
        m = np.diag([1.0, -1.0, -1.0]) @ cam.R
        rot = " ".join(f'r{i + 1}{j + 1}="{float(m[i, j])!r}"' for i in range(3) for j in range(3))
        x, y, z = (float(v) for v in cam.center)
        fu, fv, cu, cv = (
            64 * float(v) for v in (cam.K[0, 0], cam.K[1, 1], cam.K[0, 2], cam.K[1, 2])
        )
        rows.append(
            f'<camera active="1" serial="{cam.name}" viewrotation="0">'
            f'<fov_video left="0" top="0" right="{w - 1}" bottom="{h - 1}"/>'
            f'<transform x="{x!r}" y="{y!r}" z="{z!r}" {rot}/>'
            f'<intrinsic focalLengthU="{fu!r}" focalLengthV="{fv!r}" '
            f'centerPointU="{cu!r}" centerPointV="{cv!r}" '
            'radialDistortion1="0" radialDistortion2="0" radialDistortion3="0" '
            'tangentalDistortion1="0" tangentalDistortion2="0"/></camera>'
        )
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(
        "<?xml version='1.0' encoding='ASCII'?>\n<calibration><cameras>\n"
        + "\n".join(rows)
        + "\n</cameras></calibration>\n"
    )
    return path


def write_pose2sim_session(
    root: Path,
    cameras=("cam_01", "cam_02", "cam_03"),
    videos=("cam01.avi", "cam02.avi", "cam03.avi"),
    trial: str = "balancing",
    n: int = 3,
    sizes: dict[str, tuple[int, int]] | None = None,
    qca: bool = False,
) -> list[Camera]:
    """A Pose2Sim session: ``calibration/Calib.toml`` (metres) or ``calibration/Calib.qca.txt``
    and ``<trial>/videos/<video>``; ``sizes`` overrides a video's (width, height)."""
    cams = rig(cameras)
    if qca:
        write_qca(root / "calibration" / "Calib.qca.txt", cams)
    else:
        write_calibration_toml(root / "calibration" / "Calib.toml", cams, length_unit_mm=1000.0)
    for video in videos:
        size = (sizes or {}).get(video, SIZE)
        write_video(root / trial / "videos" / video, n, size=size)
    return cams
