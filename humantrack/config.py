"""One TOML configuration for a tracking run: every parameter, documented defaults, checked early.

A :class:`TrackConfig` gathers the settings of a run (``[run]``), the tracker (``[tracker]`` and
``[tracker.apf]``, :class:`~humantrack.tracking.tracker.TrackerConfig`), the silhouette chain
(``[silhouette.background]``, ``[silhouette.shadow]``, ``[silhouette.levelset]``,
``[silhouette.cleanup]``, :class:`~humantrack.silhouette.config.SilhouetteConfig`) and the outputs
(``[output]``). The file is read recursively against the dataclasses themselves
(:func:`humantrack.settings.build`), so a field added to any of them is configurable, written in
the resolved config and listed with its docstring in :func:`default_toml` without touching this
module; each field's limits are declared beside it.

Checks happen before any long work: a key that does not exist, a value of the wrong type and a
value out of range each raise one :class:`ConfigError` naming the file and the key
(``tracker.apf.particles``) and what was expected. Precedence: defaults, then the file, then
``--set KEY=VALUE`` and the dedicated command-line options.

The paper's three methods (section III) are one table, :data:`PAPER_METHODS`; :data:`METHODS`
adds method 4, humantrack's default (the improved silhouettes, view adaptive fusion and the
search of :data:`METHOD4_SEARCH`, beyond the paper). Every spelling of a method (``--method``
name, label, folder name) comes from these tables.
"""

from __future__ import annotations

import dataclasses
import tomllib
from dataclasses import dataclass, field, fields, is_dataclass, replace
from pathlib import Path
from typing import Any

from humantrack import settings
from humantrack.body.shape import SubjectMeasurements
from humantrack.errors import ConfigError, InputError
from humantrack.io import toml_write
from humantrack.settings import setting
from humantrack.settings import to_dict as config_to_dict
from humantrack.silhouette.config import SilhouetteConfig
from humantrack.silhouette.person_region import PersonRegionConfig
from humantrack.tracking.body_model import default_sigma
from humantrack.tracking.search import SearchConfig
from humantrack.tracking.tracker import TrackerConfig

__all__ = [
    "Method",
    "PAPER_METHODS",
    "METHOD4",
    "METHOD4_SEARCH",
    "METHODS",
    "METHOD_NAMES",
    "ALL_METHOD_NAMES",
    "find_method",
    "ConfigError",
    "RunSettings",
    "OutputSettings",
    "TrackConfig",
    "load_config",
    "parse_override",
    "apply_overrides",
    "config_to_dict",
    "config_to_toml",
    "default_toml",
]

#: Values of ``run.silhouettes``.
SILHOUETTES = ("improved", "baseline")
#: Values of ``output.silhouette_stages``.
RECORDED_STAGES = ("eq5", "shadow", "improved", "baseline", "contour")


def _method_name(silhouettes: str, fusion: str, search: SearchConfig | None = None) -> str:
    name = f"{silhouettes}+{fusion}"
    return f"{name}+search" if search is not None and search.active else name


@dataclass(frozen=True)
class Method:
    """One of the methods: the paper's three (section III) and humantrack's method 4.

    Attributes
    ----------
    number : int
        1, 2 or 3, as the paper numbers them; 4 for the search beyond the paper.
    silhouettes : str
        ``run.silhouettes``: ``"baseline"`` or ``"improved"``.
    fusion : str
        ``tracker.fusion``: ``"equal"`` (eq. 7) or ``"adaptive"`` (eqs. 8-9).
    search : SearchConfig
        ``tracker.search``: everything off for the paper's methods.
    """

    number: int
    silhouettes: str
    fusion: str
    search: SearchConfig = field(default_factory=SearchConfig)

    @property
    def name(self) -> str:
        """The ``--method`` name and :attr:`TrackConfig.method`: ``"improved+adaptive"``
        (``"improved+adaptive+search"`` for method 4)."""
        return _method_name(self.silhouettes, self.fusion, self.search)

    def overrides(self) -> dict[str, Any]:
        """The settings that select this method, as a nested dict for :func:`apply_overrides`."""
        return {
            "run": {"silhouettes": self.silhouettes},
            "tracker": {"fusion": self.fusion, "search": config_to_dict(self.search)},
        }

    @property
    def label(self) -> str:
        """The label of tables, figures and logs: ``"3 improved + adaptive"`` (``"4 improved +
        adaptive + search"`` for method 4)."""
        label = f"{self.number} {self.silhouettes} + {self.fusion}"
        return f"{label} + search" if self.search.active else label

    @property
    def slug(self) -> str:
        """The name of run folders and recording entities: ``"method3"``."""
        return f"method{self.number}"


#: The paper's three methods: baseline silhouettes with equal fusion (the HumanEva baseline),
#: improved silhouettes with equal fusion, improved silhouettes with view adaptive fusion.
PAPER_METHODS: tuple[Method, ...] = (
    Method(1, "baseline", "equal"),
    Method(2, "improved", "equal"),
    Method(3, "improved", "adaptive"),
)
#: Method 4's search (:mod:`humantrack.tracking.search`), chosen by the ablation of
#: docs/results.md: the motion prior learned from motion capture as the diffusion, and 20 rounds
#: of local refinement after the last layer whose steps double on the entries a successful round
#: moved (2026-12-24: better on all three clips over 5 seeds). Partitioned annealing and swap
#: moves are available but left off (they did not help on top of these).
METHOD4_SEARCH = SearchConfig(
    prior="mocap", refine_iterations=20, refine_expand=2.0, refine_expand_moved=True
)
#: Humantrack's default: the improved silhouettes, view adaptive fusion and method 4's search.
METHOD4 = Method(4, "improved", "adaptive", METHOD4_SEARCH)
#: Every method: the paper's three, then method 4.
METHODS: tuple[Method, ...] = (*PAPER_METHODS, METHOD4)
#: ``--method`` names -> (silhouettes, fusion), from :data:`PAPER_METHODS`.
METHOD_NAMES: dict[str, tuple[str, str]] = {
    m.name: (m.silhouettes, m.fusion) for m in PAPER_METHODS
}
#: ``--method`` names of :data:`METHODS` -> the method.
ALL_METHOD_NAMES: dict[str, Method] = {m.name: m for m in METHODS}


def find_method(spelling: str) -> Method:
    """The method of :data:`METHODS` spelled ``spelling``: its name, label or slug.

    Raises
    ------
    InputError
        If no method is spelled so.
    """
    for method in METHODS:
        if spelling in (method.name, method.label, method.slug):
            return method
    names = ", ".join(m.name for m in METHODS)
    raise InputError(
        f"expected one of {names} (or a label or slug), found {spelling!r}", field="method"
    )


@dataclass(frozen=True)
class RunSettings:
    """What to run.

    Attributes
    ----------
    seed : int
        Seed of the tracker's random generator: the same seed gives bit-identical results.
    silhouettes : str
        Which silhouettes the tracker fits: ``"improved"`` (HSV shadow removal and level set,
        paper section 2.2) or ``"baseline"`` (the HumanEva toolbox's).
    max_frames : int
        Track only the first N frames (0: every frame of the sequence).
    working_size : int
        Longest side, pixels, of the frames the tracker works on: larger frames (a lab's
        1080 x 1920 video) are reduced once, when read, and the intrinsics scaled to match
        (:func:`humantrack.camera.working_size`); smaller frames, such as the 656 x 490 studio
        and HumanEva-II views, are kept as they are. 0 keeps every frame at full size.
    calibrate_baseline_delta : bool
        When the sequence has ground-truth cast-shadow masks, choose the baseline's delta per
        camera so that it removes 90% of the true shadow on the first 10 frames (as the paper's
        experiment does); otherwise, or when false, use
        ``silhouette.background.log10_delta_baseline``.
    start : str
        Where the tracker starts: ``"truth"`` (the first frame's state in
        ``groundtruth/states.csv``), ``"joints"`` (the state, and without
        ``groundtruth/shape.toml`` the segment lengths, fitted to the 15 markers of
        ``init_joints.csv`` within the joint limits: HumanEva's start) or ``"auto"`` (found from
        frame 0's silhouettes by :func:`humantrack.tracking.auto_start.auto_start`:
        visual-hull position, then a search over yaw and standard poses refined with the same
        likelihood). With ``"truth"``, a sequence without ``groundtruth/states.csv`` starts
        from ``init_joints.csv`` when it has one, else automatically
        (:mod:`humantrack.jobs.start`).
    overlap : bool
        Overlap the work of consecutive frames: decode and extract the silhouettes of the next
        frames in a worker thread while the current one is tracked, and write the recording in
        another (:mod:`humantrack.pipeline.prefetch`). The results are bit-identical either way;
        false runs every step of a frame in one thread, one frame after the other.
    """

    seed: int = setting(0, low=0)
    silhouettes: str = setting("improved", choices=SILHOUETTES)
    max_frames: int = setting(0, low=0)
    working_size: int = setting(720, low=0, high=16384)
    calibrate_baseline_delta: bool = True
    start: str = setting("truth", choices=("truth", "joints", "auto"))
    overlap: bool = True


@dataclass(frozen=True)
class OutputSettings:
    """What a run writes beside ``joints.csv``, ``poses.csv``, ``views.csv`` and the ``.trc``.

    Attributes
    ----------
    record : bool
        Write the Rerun recording ``track.rrd``.
    record_images : bool
        Record the camera frames (JPEG-compressed) in the recording.
    record_full_frames : bool
        With ``record_images``, also record, for every camera whose frames are larger than
        ``run.working_size``, the frames at their own size (``world/<cam>/full``, under a
        pinhole of the full-size camera, in a second tab of the recording's layout). Each
        frame is still decoded once (the working-size frame is reduced from it); the tracking
        is the same either way. Off by default: it makes the recording larger
        (docs/performance.md).
    record_silhouettes : bool
        Record the silhouette stages of every view.
    silhouette_stages : tuple of str
        Which stages: any of ``"eq5"`` (eq. 5 foreground, person and shadow; noisy, the largest
        in the file), ``"shadow"`` (eq. 6), ``"improved"``, ``"baseline"`` and ``"contour"``
        (the level set's final contour).
    record_particles : bool
        Record the particles of every annealing layer (their root positions, weights as radii)
        on the ``layer`` timeline.
    jpeg_quality : int
        JPEG quality of the recorded frames, 1-100.
    outline_scale : int
        Resolution divisor at which the estimated body is rendered for its outline in every
        view (1, 2 or 4).
    checkpoint_every : int
        Save the filter state every N frames (results are appended every frame; a resumed run
        recomputes at most N - 1 frames).
    recording_part_frames : int
        Start a new recording file every N frames (``track.part<frame>.rrd``; open them
        together with ``rerun track*.rrd``), which keeps memory bounded on long runs; 0 writes
        one file.
    log_level : str
        ``"debug"``, ``"info"`` or ``"warning"``; the log file ``track.log`` always gets
        ``"debug"``.
    trc_axes : str
        Axes of ``joints.trc`` (mm either way): ``"y_up"``, OpenSim's convention as Pose2Sim
        writes it, TRC (X, Y, Z) = world (y, z, x); or ``"z_up"``, the world's axes.
    """

    record: bool = True
    record_images: bool = True
    record_full_frames: bool = False
    record_silhouettes: bool = True
    record_particles: bool = True
    silhouette_stages: tuple[str, ...] = setting(
        ("shadow", "improved", "baseline"), choices=RECORDED_STAGES
    )
    jpeg_quality: int = setting(75, low=1, high=100)
    outline_scale: int = setting(2, choices=(1, 2, 4))
    checkpoint_every: int = setting(1, low=1)
    recording_part_frames: int = setting(200, low=0)
    log_level: str = setting("info", choices=("debug", "info", "warning"))
    trc_axes: str = setting("y_up", choices=("y_up", "z_up"))


@dataclass(frozen=True)
class TrackConfig:
    """Every setting of ``humantrack track``.

    Attributes
    ----------
    run : RunSettings
    tracker : TrackerConfig
    silhouette : SilhouetteConfig
    output : OutputSettings
    subject : SubjectMeasurements
        What is known of the subject's size (``[subject]``, used without
        ``groundtruth/shape.toml``).
    region : PersonRegionConfig
        Where the silhouettes that reach the tracker are kept: the tracked person's region
        (:mod:`humantrack.silhouette.person_region`), so that other people and clutter do not
        pull the track.
    """

    run: RunSettings = field(default_factory=RunSettings)
    tracker: TrackerConfig = field(default_factory=lambda: _method4_tracker())
    silhouette: SilhouetteConfig = field(default_factory=SilhouetteConfig)
    output: OutputSettings = field(default_factory=OutputSettings)
    subject: SubjectMeasurements = field(default_factory=SubjectMeasurements)
    region: PersonRegionConfig = field(default_factory=PersonRegionConfig)

    @property
    def method(self) -> str:
        """The ``--method`` name of (silhouettes, fusion, search), e.g. ``"improved+equal"``
        or ``"improved+adaptive+search"`` (any combination, not only those of
        :data:`METHODS`)."""
        return _method_name(self.run.silhouettes, self.tracker.fusion, self.tracker.search)


def _method4_tracker() -> TrackerConfig:
    """The tracker settings of :data:`METHOD4`, the default of ``humantrack track``."""
    return TrackerConfig(fusion=METHOD4.fusion, search=METHOD4.search)


def _merge(into: dict[str, Any], data: dict[str, Any]) -> dict[str, Any]:
    for key, value in data.items():
        if isinstance(value, dict) and isinstance(into.get(key), dict):
            _merge(into[key], value)
        else:
            into[key] = value
    return into


def parse_override(text: str) -> dict[str, Any]:
    """``"tracker.apf.particles=100"`` as a nested dict; the value is read as TOML (strings
    may be bare words)."""
    if "=" not in text:
        raise ConfigError(f"expected KEY=VALUE, found {text!r}", field=text)
    key, raw = (s.strip() for s in text.split("=", 1))
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw
    out: dict[str, Any] = {}
    node = out
    parts = key.split(".")
    for part in parts[:-1]:
        node = node.setdefault(part, {})
    node[parts[-1]] = value
    return out


def apply_overrides(
    config: TrackConfig, overrides: list[dict[str, Any]], path: Path | None = None
) -> TrackConfig:
    """``config`` with nested-dict overrides applied in order (checked as a file would be)."""
    data: dict[str, Any] = {}
    for item in overrides:
        _merge(data, item)
    return settings.build(TrackConfig, data, path=path, base=config)


def load_config(
    path: str | Path | None = None, overrides: list[dict[str, Any]] = ()
) -> TrackConfig:
    """The defaults, then the TOML file ``path``, then ``overrides`` (see :func:`parse_override`).

    Raises
    ------
    ConfigError
        The file cannot be parsed, or a key is unknown, or a value has the wrong type or range.
    """
    config = TrackConfig()
    if path is not None:
        config = settings.read(TrackConfig, path)
    if overrides:
        config = apply_overrides(config, list(overrides))
    return resolve(config)


#: Upper limits of the counts whose dataclasses declare none (a value beyond one would exhaust
#: memory or overflow before the first frame); every other integer setting is at most
#: :data:`MAX_COUNT`.
COUNT_LIMITS: dict[str, int] = {
    "tracker.apf.particles": 100_000,
    "tracker.apf.layers": 100,
    "tracker.apf.max_redraws": 10_000,
    "tracker.ring_points": 256,
    "tracker.lost_frames": 1_000_000,
    "run.max_frames": 100_000_000,
    "run.seed": 2**63 - 1,
    "silhouette.background.components": 16,
    "silhouette.background.median_frames": 100_000,
    "silhouette.levelset.iterations": 100_000,
    "silhouette.levelset.radius": 10_000,
}
#: The upper limit of any other integer setting.
MAX_COUNT = 2**31 - 1


def _check_counts(node: Any, prefix: str = "") -> None:
    """Refuse an integer setting above its limit (:data:`COUNT_LIMITS`, :data:`MAX_COUNT`)."""
    for f in fields(node):
        value, key = getattr(node, f.name), f"{prefix}{f.name}"
        if is_dataclass(value):
            _check_counts(value, key + ".")
        elif isinstance(value, int) and not isinstance(value, bool):
            high = COUNT_LIMITS.get(key, MAX_COUNT)
            if value > high:
                raise ConfigError(f"expected at most {high}, found {value}", field=key)


def resolve(config: TrackConfig) -> TrackConfig:
    """Make implicit defaults explicit (the diffusion sigma), so the written config is what ran;
    refuse a count above its upper limit (:data:`COUNT_LIMITS`)."""
    _check_counts(config)
    if config.tracker.sigma is None:
        sigma = tuple(float(s) for s in default_sigma())
        config = replace(config, tracker=replace(config.tracker, sigma=sigma))
    n = len(default_sigma())
    if len(config.tracker.sigma) != n:
        raise ConfigError(
            f"expected {n} values (one per state entry), found {len(config.tracker.sigma)}",
            field="tracker.sigma",
        )
    return config


def _field_docs(cls: type) -> dict[str, str]:
    """Descriptions of the fields in a numpydoc ``Attributes`` or ``Parameters`` section."""
    doc = (cls.__doc__ or "").splitlines()
    out: dict[str, str] = {}
    names: list[str] = []
    in_section = False
    for line in doc:
        stripped = line.strip()
        if stripped in ("Attributes", "Parameters"):
            in_section = True
            continue
        if not in_section or set(stripped) <= {"-"}:
            continue
        indent = len(line) - len(line.lstrip())
        if stripped and indent <= 4 and " : " in stripped:
            names = [n.strip() for n in stripped.split(" : ")[0].split(",")]
            for n in names:
                out[n] = ""
        elif stripped and indent > 4 and names:
            for n in names:
                out[n] = f"{out[n]} {stripped}".strip()
        elif stripped and indent <= 4:
            in_section = False  # another section begins
    return out


def _wrap(text: str, width: int = 96) -> list[str]:
    import textwrap

    return textwrap.wrap(text, width) or [""]


def _toml_lines(config: Any, prefix: str, comments: bool) -> list[str]:
    docs = _field_docs(type(config)) if comments else {}
    plain, tables = [], []
    for f in fields(config):
        value = getattr(config, f.name)
        if is_dataclass(value):
            tables.append((f.name, value))
            continue
        if comments:
            plain += [f"# {line}" for line in _wrap(docs.get(f.name, "(undocumented)"))]
        if value is None:
            plain.append(f"# {f.name} = (computed default)")
        else:
            plain.append(toml_write.dumps({f.name: settings.plain(value)}).strip())
    lines = []
    if plain:
        if prefix:
            lines.append(f"[{prefix}]")
        lines += plain
        lines.append("")
    for name, value in tables:
        lines += _toml_lines(value, f"{prefix}.{name}" if prefix else name, comments)
    return lines


def config_to_toml(config: TrackConfig, comments: bool = False, header: str = "") -> str:
    """TOML text of a config; ``comments`` adds each field's description above it."""
    lines = [f"# {line}" for line in header.splitlines()] + ([""] if header else [])
    return "\n".join(lines + _toml_lines(config, "", comments)).rstrip() + "\n"


def default_toml() -> str:
    """The documented defaults: every key with its description, generated from the dataclasses."""
    header = (
        "humantrack track: every setting with its default (humantrack config > my.toml).\n"
        "Keep only the keys you change; command-line options override this file."
    )
    return config_to_toml(resolve(TrackConfig()), comments=True, header=header)


def undocumented_fields(config: Any = None, prefix: str = "") -> list[str]:
    """Keys whose dataclass docstring does not describe them (a test keeps this empty)."""
    config = resolve(TrackConfig()) if config is None else config
    docs = _field_docs(type(config))
    out = []
    for f in dataclasses.fields(config):
        key = f"{prefix}.{f.name}" if prefix else f.name
        value = getattr(config, f.name)
        if is_dataclass(value):
            out += undocumented_fields(value, key)
        elif not docs.get(f.name):
            out.append(key)
    return out
