"""The paper's experiment (section III) on the studio's S2-like clips.

Three methods, in the paper's configuration (5 layers, 200 particles, 4 views, initialised at the
first frame's ground-truth state), and humantrack's method 4:

1. baseline silhouettes, equal fusion (eq. 7): the HumanEva baseline;
2. improved silhouettes, equal fusion;
3. improved silhouettes, view adaptive fusion (eqs. 8-9);
4. as 3, with the search of :data:`humantrack.config.METHOD4_SEARCH` (beyond the paper), whose
   motion prior is learned from the bundled clips other than the tracked one
   (:func:`subject_prior`).

Silhouettes are extracted once per clip (they do not depend on the seed) and compared at the
tracker's resolution. The 3-D error is the HumanEva mean marker distance (mm) per frame.

Two settings go beyond the paper's text and are the same for all three methods:

* Sigma (the diffusion of eq. 2) is the default of
  :data:`~humantrack.tracking.body_model.SIGMA_DEFAULTS`, estimated from the motion capture of
  the same subject's three clips (the tracked clip among them, as a tracker trained on a
  subject's motions would be). ``sigma="subject"`` leaves the tracked clip out instead
  (:func:`subject_sigma`): the jog is then tracked with Sigma from the walk and the balance.
* The body's radii are fitted to each method's own first-frame silhouettes at the starting
  pose (``TrackerConfig.fit_shape``, :mod:`humantrack.tracking.shape_fit`).
Outputs: ``errors.csv`` (every frame of every run), ``summary.csv`` (mean and standard deviation
over seeds of each run's mean error), one error-curve PNG per clip like the paper's Fig. 3, and
an ``.rrd`` with the estimated skeletons and error curves of the first seed.
"""

from __future__ import annotations

import io
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import cv2
import numpy as np
import pandas as pd

from humantrack.body.kinematics import markers
from humantrack.config import METHODS as ALL_METHODS
from humantrack.config import PAPER_METHODS, Method
from humantrack.datasets import CMU_CLIPS, cmu_clip_paths
from humantrack.errors import InputError, SequenceError
from humantrack.fileio import atomic_write_bytes, atomic_write_text
from humantrack.io.acclaim import load_cmu_clip
from humantrack.io.retarget import retarget
from humantrack.io.sequence import Sequence as SequenceFolder
from humantrack.jobs.motion_prior import bundled_motion_prior
from humantrack.jobs.studio import synthesize_default
from humantrack.metrics import pose_error_3d
from humantrack.pipeline.executor import Cell, CellOutcome, Executor, SerialExecutor
from humantrack.pipeline.runner import FramePacket, RunContext
from humantrack.pipeline.stages import calibrated_backgrounds
from humantrack.record.rerun_sink import RerunSink
from humantrack.render.rasterize import block_downsample
from humantrack.silhouette.chain import baseline_silhouette
from humantrack.silhouette.config import SilhouetteConfig
from humantrack.silhouette.delta import calibrate_baseline_delta
from humantrack.silhouette.floor_shadow import floor_shadow_test, improved_silhouettes
from humantrack.tracking.apf import APFConfig
from humantrack.tracking.body_model import sigma_from_states
from humantrack.tracking.motion_prior import MotionPrior
from humantrack.tracking.search import SearchConfig
from humantrack.tracking.tracker import TRACKER_RING_POINTS, BodyTracker, TrackerConfig

__all__ = [
    "METHODS",
    "subject_sigma",
    "subject_prior",
    "true_silhouettes",
    "ExperimentResult",
    "clip_silhouettes",
    "error_figure",
    "track_clip",
    "paper_silhouette_config",
    "silhouette_cell",
    "track_cell",
    "paper_experiment",
]


def paper_silhouette_config() -> SilhouetteConfig:
    """The silhouette settings of the experiment: the paper's chains as the paper defines them,
    with its fixed parameters (no estimation from the sequence) and without the exposure step,
    which the paper does not have. The studio has no exposure changes to correct."""
    config = SilhouetteConfig().fixed()
    return replace(config, background=replace(config.background, normalise_exposure=False))


#: method label -> (silhouette kind, fusion), from :data:`humantrack.config.PAPER_METHODS`.
METHODS: dict[str, tuple[str, str]] = {m.label: (m.silhouettes, m.fusion) for m in PAPER_METHODS}
_COLORS = [(40, 40, 220), (40, 160, 40), (200, 90, 20), (150, 40, 150)]  # BGR for the figure
_RGB = {1: (220, 40, 40), 2: (40, 160, 40), 3: (20, 90, 200), 4: (150, 40, 150)}  # by number


@dataclass(frozen=True)
class ExperimentResult:
    """Per-frame errors of every run, and the summary table."""

    errors: pd.DataFrame
    summary: pd.DataFrame


def clip_silhouettes(
    seq: SequenceFolder, config: SilhouetteConfig, scale: int, stop: int | None = None
) -> dict[str, list[list[np.ndarray]]]:
    """Baseline and improved silhouettes of every frame and view at 1/``scale``.

    Keys ``"baseline"`` and ``"improved"`` hold (T, K) masks at 1/``scale``;
    ``"baseline_first"`` and ``"improved_first"`` hold frame 0 at full size (one frame), for
    the radius fit. The baseline's delta is tuned from the true shadows (the HumanEva
    baseline's). Where ``config.calibration`` asks for the sequence's own parameters, they are
    estimated (:func:`~humantrack.pipeline.stages.calibrated_backgrounds`), and the floor test
    of shadows runs when ``config.floor`` enables it, as in ``humantrack track``; the paper's
    fixed settings (:func:`paper_silhouette_config`) use neither.
    """
    backgrounds = calibrated_backgrounds(seq, config)
    deltas = calibrate_baseline_delta(seq, backgrounds)
    floor_test = floor_shadow_test(seq.cameras, config)
    names = seq.camera_names
    out: dict[str, list[list[np.ndarray]]] = {"baseline": [], "improved": []}
    first: dict[str, list[np.ndarray]] = {"baseline": [], "improved": []}
    for t, frame in enumerate(seq.frames(0, stop)):
        base, imp = [], []
        improved = improved_silhouettes(
            [frame.images[c] for c in names], [backgrounds[c] for c in names], config, floor_test
        )
        for k, cam in enumerate(names):
            image, bg = frame.images[cam], backgrounds[cam]
            b = baseline_silhouette(image, bg, config, k, log10_delta=deltas[k]).silhouette
            i = improved[k].silhouette
            base.append(block_downsample(b, scale))
            imp.append(block_downsample(i, scale))
            if t == 0:
                first["baseline"].append(b)
                first["improved"].append(i)
        out["baseline"].append(base)
        out["improved"].append(imp)
    for kind, masks in first.items():
        out[f"{kind}_first"] = [masks]
    return out


def subject_sigma(clip: str, gain: float = 2.0) -> np.ndarray:
    """Sigma (D,) from the retargeted motion capture of the bundled clips other than ``clip``.

    Leave-one-clip-out, so a clip is never tracked with statistics of its own motion; see
    :func:`~humantrack.tracking.body_model.sigma_from_states` for the estimate.
    """
    if clip not in CMU_CLIPS:
        raise InputError(f"unknown {clip!r}; expected one of {list(CMU_CLIPS)}", field="clip")
    others = [c for c in CMU_CLIPS if c != clip]
    states = [retarget(load_cmu_clip(*cmu_clip_paths(c))).states for c in others]
    return sigma_from_states(states, gain=gain)


def subject_prior(clip: str, gain: float = 2.0) -> MotionPrior:
    """Motion prior learned from the retargeted motion capture of the bundled clips other than
    ``clip`` (:func:`~humantrack.tracking.motion_prior.learn_motion_prior`), leave-one-clip-out
    as :func:`subject_sigma`."""
    if clip not in CMU_CLIPS:
        raise InputError(f"unknown {clip!r}; expected one of {list(CMU_CLIPS)}", field="clip")
    return bundled_motion_prior((clip,), gain)


def true_silhouettes(
    seq: SequenceFolder, scale: int, stop: int | None = None
) -> tuple[list[list[np.ndarray]], list[np.ndarray]]:
    """The studio's true person masks of every frame and view at 1/``scale`` (T, K), and frame
    0's at full size (K), in the layout of :func:`clip_silhouettes` (to measure the search
    without silhouette errors)."""
    n = seq.n_frames if stop is None else min(stop, seq.n_frames)
    out, first = [], []
    for t in range(n):
        views = []
        for cam in seq.camera_names:
            mask = seq.ground_truth_mask(cam, t)
            if mask is None:
                raise SequenceError("no true person mask", path=seq.root, camera=cam, frame=t)
            views.append(block_downsample(mask, scale))
            if t == 0:
                first.append(mask)
        out.append(views)
    return out, first


def track_clip(
    seq: SequenceFolder,
    silhouettes: list[list[np.ndarray]],
    fusion: str,
    seed: int,
    apf: APFConfig,
    scale: int,
    sigma: np.ndarray | None = None,
    first_silhouettes: list[np.ndarray] | None = None,
    fit_shape: bool = True,
    ring_points: int = TRACKER_RING_POINTS,
    search: SearchConfig | None = None,
    prior: MotionPrior | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Track a clip from its first ground-truth state; returns states (T, D) and 3-D errors (T,).

    ``first_silhouettes`` (K full-size masks of frame 0), when given, are what the radius fit
    uses instead of ``silhouettes[0]`` (finer than the tracker's resolution). ``search`` and
    ``prior`` configure method 4's search (default: the paper's filter).
    """
    shape = seq.ground_truth_shape()
    truth_states = seq.ground_truth_states()
    truth_joints = seq.ground_truth_joints()
    if shape is None or truth_states is None or truth_joints is None:
        raise SequenceError(
            "the experiment needs ground-truth shape, states and joints", path=seq.root
        )
    config = TrackerConfig(
        apf=apf,
        scale=scale,
        fusion=fusion,
        sigma=None if sigma is None else tuple(float(v) for v in sigma),
        fit_shape=fit_shape,
        ring_points=ring_points,
        search=SearchConfig() if search is None else search,
    )
    tracker = BodyTracker(shape, seq.cameras, config, np.random.default_rng(seed), prior)
    tracker.initialise(truth_states[1][0])
    states = []
    for t, frame in enumerate(silhouettes):
        use = first_silhouettes if t == 0 and first_silhouettes is not None else frame
        states.append(tracker.step(use).state)
    states = np.stack(states)
    errors = pose_error_3d(markers(states, shape), truth_joints[1][: len(states)])
    return states, errors


def error_figure(errors: pd.DataFrame, clip: str, path: Path) -> None:
    """Error per frame (mean over seeds) of each method, drawn with OpenCV."""
    w, h, pad = 900, 420, 60
    img = np.full((h, w, 3), 255, np.uint8)
    sub = errors[errors["clip"] == clip]
    curves = {m: g.groupby("frame").error_mm.mean() for m, g in sub.groupby("method")}
    top = max(float(c.max()) for c in curves.values()) * 1.1 or 1.0
    n = max(len(c) for c in curves.values())
    cv2.rectangle(img, (pad, pad // 2), (w - pad // 2, h - pad), (0, 0, 0), 1)
    for v in np.linspace(0, top, 5):
        y = int(h - pad - (h - 1.5 * pad) * v / top)
        cv2.putText(img, f"{v:.0f}", (5, y + 4), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (0, 0, 0), 1)
    for k, (method, curve) in enumerate(sorted(curves.items())):
        color = _COLORS[(int(method.split()[0]) - 1) % 4]  # labels start with the number
        xs = pad + (w - 1.5 * pad) * np.arange(len(curve)) / max(n - 1, 1)
        ys = h - pad - (h - 1.5 * pad) * curve.to_numpy() / top
        pts = np.stack([xs, ys], axis=1).astype(np.int32)
        cv2.polylines(img, [pts], False, color, 2, cv2.LINE_AA)
        cv2.putText(
            img, f"{method}: {curve.mean():.1f} mm", (pad + 10, pad // 2 + 20 + 18 * k),
            cv2.FONT_HERSHEY_SIMPLEX, 0.5, color, 1, cv2.LINE_AA,
        )  # fmt: skip
    cv2.putText(img, f"{clip}: 3-D error (mm) per frame", (pad, h - 20),
                cv2.FONT_HERSHEY_SIMPLEX, 0.55, (0, 0, 0), 1, cv2.LINE_AA)  # fmt: skip
    ok, png = cv2.imencode(".png", img)
    if not ok:
        raise OSError(f"cannot encode {path}")
    atomic_write_bytes(path, png.tobytes())


def silhouette_cell(folder: str | Path, scale: int, path: str | Path) -> Path:
    """Experiment cell: a clip's silhouettes (:func:`clip_silhouettes`,
    :func:`paper_silhouette_config`)
    written to ``path`` (``.npz``: ``baseline`` and ``improved`` (T, K, H, W) at 1/``scale``,
    ``baseline_first`` and ``improved_first`` (1, K, H, W) at full size); returns ``path``."""
    sils = clip_silhouettes(SequenceFolder(folder), paper_silhouette_config(), scale)
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **{k: np.asarray(v, dtype=bool) for k, v in sils.items()})
    atomic_write_bytes(Path(path), buffer.getvalue())
    return Path(path)


def _read_silhouettes(path: Path) -> dict[str, list[list[np.ndarray]]]:
    with np.load(path, allow_pickle=False) as data:
        return {k: [list(frame) for frame in data[k]] for k in data.files}


def track_cell(
    folder: str | Path,
    silhouettes: str | Path,
    kind: str,
    fusion: str,
    seed: int,
    apf: APFConfig,
    scale: int,
    sigma: np.ndarray | None,
    fit_shape: bool,
    ring_points: int,
    search: SearchConfig | None = None,
    prior: MotionPrior | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Experiment cell: one (clip, method, seed) tracked from the silhouettes that
    :func:`silhouette_cell` wrote; returns :func:`track_clip`'s states and errors."""
    sils = _read_silhouettes(Path(silhouettes))
    seq = SequenceFolder(folder)
    return track_clip(
        seq, sils[kind], fusion, seed, apf, scale, sigma, sils[f"{kind}_first"][0], fit_shape,
        ring_points, search, prior,
    )  # fmt: skip


def paper_experiment(
    out_dir: str | Path,
    clips: Sequence[str] = ("jog", "balance", "walk"),
    seeds: Sequence[int] = (0, 1, 2, 3, 4),
    max_frames: int | None = None,
    apf: APFConfig | None = None,
    scale: int = 4,
    studio_seed: int = 0,
    cache_root: str | Path | None = None,
    log: Callable[[str], None] = print,
    sigma: str = "default",
    fit_shape: bool = True,
    ring_points: int = TRACKER_RING_POINTS,
    executor: Executor | None = None,
    progress: Callable[[str, int, int], None] | None = None,
    methods: Sequence[int] = (1, 2, 3, 4),
) -> ExperimentResult:
    """Run the methods on the clips for every seed; write the outputs (module notes).

    ``methods`` are the numbers of :data:`humantrack.config.METHODS` to run (default all four).

    ``sigma="default"`` uses :func:`~humantrack.tracking.body_model.default_sigma` (estimated
    from all three clips of the subject, the tracked one included); ``"subject"`` estimates
    Sigma leaving the tracked clip out (:func:`subject_sigma`). ``fit_shape``
    turns the first-frame radius fit on or off (for ablations); ``ring_points`` sets the
    model polygons' samples per end ring (:class:`~humantrack.tracking.tracker.TrackerConfig`).

    The work is cells (:mod:`humantrack.pipeline.executor`): one :func:`silhouette_cell` per
    clip (written to ``out_dir/silhouettes/``), then one :func:`track_cell` per clip, method
    and seed, run by ``executor`` (default: serially in this process). The results do not
    depend on the executor. ``errors.csv`` is rewritten after every finished cell, so an
    interrupted experiment keeps what it computed.
    """
    if sigma not in ("subject", "default"):
        raise InputError(f"expected 'subject' or 'default', got {sigma!r}", field="sigma")
    out_dir = Path(out_dir)
    chosen = [m for m in ALL_METHODS if m.number in methods]
    if len(chosen) != len(set(methods)):
        numbers = [m.number for m in ALL_METHODS]
        raise InputError(f"expected method numbers among {numbers}, found {list(methods)}")
    apf = APFConfig() if apf is None else apf
    executor = SerialExecutor() if executor is None else executor
    unknown = [c for c in clips if c not in CMU_CLIPS]
    if unknown:
        raise InputError(f"unknown {unknown}; expected some of {list(CMU_CLIPS)}", field="clips")
    folders = synthesize_default(
        cache_root, clips=clips, seed=studio_seed, max_frames=max_frames, record=False
    )
    (out_dir / "silhouettes").mkdir(parents=True, exist_ok=True)
    sil_cells = [
        Cell(clip, silhouette_cell, (str(folder), scale, out_dir / "silhouettes" / f"{clip}.npz"))
        for clip, folder in zip(clips, folders, strict=True)
    ]
    _run_all(executor, sil_cells, "silhouettes", log, progress)
    cells, where = [], {}
    for clip, folder in zip(clips, folders, strict=True):
        clip_sigma = subject_sigma(clip) if sigma == "subject" else None
        prior = subject_prior(clip) if any(m.search.prior == "mocap" for m in chosen) else None
        for method in chosen:
            for seed in seeds:
                key = f"{clip}/{method.slug}/seed {seed}"
                args = (
                    str(folder), out_dir / "silhouettes" / f"{clip}.npz", method.silhouettes,
                    method.fusion, seed, apf, scale, clip_sigma, fit_shape, ring_points,
                    method.search, prior if method.search.prior == "mocap" else None,
                )  # fmt: skip
                cells.append(Cell(key, track_cell, args))
                where[key] = (clip, method, seed)
    finished: dict[str, tuple[np.ndarray, np.ndarray]] = {}

    def keep(outcome: CellOutcome) -> None:
        finished[outcome.key] = outcome.value
        frame_errors = _error_rows(cells, where, finished)
        atomic_write_text(out_dir / "errors.csv", frame_errors.to_csv(index=False))
        clip, method, seed = where[outcome.key]
        errors = outcome.value[1]
        log(f"{clip} {method.label} seed {seed}: mean 3-D error {errors.mean():.1f} mm")

    _run_all(executor, cells, "runs", log, progress, keep)
    errors = _error_rows(cells, where, finished)
    sink = RerunSink(out_dir / "experiment.rrd", application_id="humantrack-experiment")
    for clip, folder in zip(clips, folders, strict=True):
        error_figure(errors, clip, out_dir / f"error_{clip}.png")
        for method in chosen:
            states, clip_errors = finished[f"{clip}/{method.slug}/seed {seeds[0]}"]
            _record(sink, SequenceFolder(folder), clip, method, states, clip_errors)
    sink.close()
    per_run = errors.groupby(["clip", "method", "seed"]).error_mm.mean().reset_index()
    summary = (
        per_run.groupby(["clip", "method"])
        .error_mm.agg(["mean", "std", "count"])
        .rename(columns={"mean": "mean_mm", "std": "std_over_seeds_mm", "count": "seeds"})
        .reset_index()
    )
    atomic_write_text(out_dir / "summary.csv", summary.to_csv(index=False, float_format="%.2f"))
    return ExperimentResult(errors, summary)


def _run_all(executor, cells, label, log, progress, keep=None) -> None:
    """Run ``cells``; stop with the first failure's message once all have run."""
    done = 0
    failures: list[str] = []

    def on_done(outcome: CellOutcome) -> None:
        nonlocal done
        done += 1
        if outcome.ok:
            if keep is not None:
                keep(outcome)
        else:
            failures.append(f"{outcome.key}: {outcome.error}")
            log(f"{outcome.key} failed: {outcome.error}")
        if progress is not None:
            progress(label, done, len(cells))

    executor.run(cells, on_done)
    if failures:
        raise SequenceError(f"{len(failures)} of {len(cells)} cells failed; first: {failures[0]}")


def _error_rows(cells, where, finished) -> pd.DataFrame:
    """Every frame's error of the finished cells, in the cells' order."""
    rows = []
    for cell in cells:
        if cell.key in finished:
            clip, method, seed = where[cell.key]
            rows += [
                {"clip": clip, "method": method.label, "seed": seed, "frame": t, "error_mm": e}
                for t, e in enumerate(finished[cell.key][1])
            ]
    return pd.DataFrame(rows, columns=["clip", "method", "seed", "frame", "error_mm"])


def _record(sink: RerunSink, seq, clip: str, method: Method, states, errors) -> None:
    """Log one run's estimated markers and errors (first seed) under ``<clip>/<method>``."""
    if sink.rec is None:
        sink.open(RunContext("experiment", seq.cameras, seq.info.fps, seq.n_frames))
    rec = sink.rec
    assert rec is not None
    shape = seq.ground_truth_shape()
    est = markers(states, shape)
    for t in range(len(states)):
        packet = FramePacket(t, data={"scalars": {f"error_mm/{clip}/{method.slug}": errors[t]}})
        sink.write(packet)
        sink.log_skeleton(
            f"world/estimate/{clip}/{method.slug}", est[t], project=False, color=_RGB[method.number]
        )
