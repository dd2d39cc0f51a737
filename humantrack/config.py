"""One TOML configuration for a tracking run: every parameter, documented defaults, checked early.

A :class:`TrackConfig` gathers the settings of a run (``[run]``), the tracker (``[tracker]`` and
``[tracker.apf]``, :class:`~humantrack.tracking.tracker.TrackerConfig`), the silhouette chain
(``[silhouette.background]``, ``[silhouette.shadow]``, ``[silhouette.levelset]``,
``[silhouette.cleanup]``, :class:`~humantrack.silhouette.config.SilhouetteConfig`) and the outputs
(``[output]``). The file is read recursively against the dataclasses themselves, so a field added
to any of them is configurable, written in the resolved config and listed with its docstring in
:func:`default_toml` without touching this module.

Checks happen before any long work: a key that does not exist, a value of the wrong type and a
value out of range each raise one :class:`ConfigError` naming the key (``tracker.apf.particles``)
and what was expected. Precedence: defaults, then the file, then ``--set KEY=VALUE`` and the
dedicated command-line options.
"""

from __future__ import annotations

import dataclasses
import math
import re
import tomllib
import types
import typing
from dataclasses import dataclass, field, fields, is_dataclass, replace
from pathlib import Path
from typing import Any

from humantrack.body.shape import STATURE_RANGE_MM, SubjectMeasurements
from humantrack.errors import InputError
from humantrack.io import toml_write
from humantrack.silhouette.config import SilhouetteConfig
from humantrack.tracking.body_model import default_sigma
from humantrack.tracking.tracker import TrackerConfig

__all__ = [
    "METHOD_NAMES",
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

#: ``--method`` names -> (silhouettes, fusion): the three methods of the paper's experiment.
METHOD_NAMES: dict[str, tuple[str, str]] = {
    "baseline+equal": ("baseline", "equal"),
    "improved+equal": ("improved", "equal"),
    "improved+adaptive": ("improved", "adaptive"),
}


class ConfigError(InputError):
    """A configuration key that does not exist, or a value of the wrong type or out of range."""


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
    """

    seed: int = 0
    silhouettes: str = "improved"
    max_frames: int = 0
    calibrate_baseline_delta: bool = True
    start: str = "truth"


@dataclass(frozen=True)
class OutputSettings:
    """What a run writes beside ``joints.csv``, ``poses.csv``, ``views.csv`` and the ``.trc``.

    Attributes
    ----------
    record : bool
        Write the Rerun recording ``track.rrd``.
    record_images : bool
        Record the camera frames (JPEG-compressed) in the recording.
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
    """

    record: bool = True
    record_images: bool = True
    record_silhouettes: bool = True
    record_particles: bool = True
    silhouette_stages: tuple[str, ...] = ("shadow", "improved", "baseline")
    jpeg_quality: int = 75
    outline_scale: int = 2
    checkpoint_every: int = 1
    recording_part_frames: int = 200
    log_level: str = "info"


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
    """

    run: RunSettings = field(default_factory=RunSettings)
    tracker: TrackerConfig = field(default_factory=TrackerConfig)
    silhouette: SilhouetteConfig = field(default_factory=SilhouetteConfig)
    output: OutputSettings = field(default_factory=OutputSettings)
    subject: SubjectMeasurements = field(default_factory=SubjectMeasurements)

    @property
    def method(self) -> str:
        """The ``--method`` name of (silhouettes, fusion), e.g. ``"improved+equal"``."""
        return f"{self.run.silhouettes}+{self.tracker.fusion}"


# Ranges of fields whose own dataclass does not check them: key -> (low, high) inclusive
# (None: unbounded), or a tuple of allowed strings.
_LIMITS: dict[str, tuple[float | None, float | None] | tuple[str, ...]] = {
    "run.seed": (0, None),
    "run.silhouettes": ("improved", "baseline"),
    "run.max_frames": (0, None),
    "run.start": ("truth", "joints", "auto"),
    "output.jpeg_quality": (1, 100),
    "output.silhouette_stages": ("eq5", "shadow", "improved", "baseline", "contour"),
    "output.outline_scale": ("1", "2", "4"),
    "output.checkpoint_every": (1, None),
    "output.recording_part_frames": (0, None),
    "output.log_level": ("debug", "info", "warning"),
    "tracker.sigma": (0.0, None),
    "subject.height_mm": (0.0, STATURE_RANGE_MM[1]),
    "silhouette.background.components": (1, None),
    "silhouette.background.min_variance": (0.0, None),
    "silhouette.background.median_frames": (1, None),
    "silhouette.shadow.omega": (0.0, 1.0),
    "silhouette.shadow.epsilon": (0.0, 1.0),
    "silhouette.shadow.tau_h": (0.0, 90.0),
    "silhouette.levelset.iterations": (0, None),
    "silhouette.levelset.radius": (1, None),
    "silhouette.levelset.alpha": (0.0, None),
    "silhouette.levelset.energy": ("chan_vese", "mean_separation"),
    "silhouette.levelset.band": (0.5, None),
    "silhouette.levelset.margin": (0, None),
    "silhouette.levelset.feature": ("grey", "difference", "chroma"),
    "silhouette.cleanup.min_area": (0, None),
    "silhouette.cleanup.fill_holes_under": (0, None),
}


def _describe(hint: Any) -> str:
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if hint is bool:
        return "true or false"
    if hint is int:
        return "an integer"
    if hint is float:
        return "a number"
    if hint is str:
        return "a string"
    if origin is tuple:
        return f"a list of {_describe(args[0]).replace('a ', '', 1).replace('an ', '', 1)}s"
    if origin in (typing.Union, types.UnionType):
        return " or ".join(_describe(a) for a in args if a is not type(None))
    return str(hint)


def _convert(value: Any, hint: Any) -> Any:
    """``value`` as type ``hint``; raises TypeError when it is not one."""
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if hint is bool:
        if isinstance(value, bool):
            return value
    elif hint is int:
        if isinstance(value, int) and not isinstance(value, bool):
            return value
    elif hint is float:
        if isinstance(value, int | float) and not isinstance(value, bool):
            return float(value)
    elif hint is str:
        if isinstance(value, str):
            return value
    elif origin is tuple:
        if isinstance(value, list | tuple):
            return tuple(_convert(v, args[0]) for v in value)
    elif origin in (typing.Union, types.UnionType):
        for arg in args:
            if arg is type(None):
                continue
            try:
                return _convert(value, arg)
            except TypeError:
                pass
    raise TypeError(_describe(hint))


def _check_limit(key: str, value: Any, path: Path | None) -> None:
    limit = _LIMITS.get(key)
    if limit is None:
        return
    values = value if isinstance(value, tuple) else (value,)
    for v in values:
        if limit and isinstance(limit[0], str):
            if str(v) not in limit:
                raise ConfigError(
                    f"expected one of {', '.join(map(str, limit))}, found {v!r}",
                    path=path,
                    field=key,
                )
            continue
        lo, hi = limit  # type: ignore[misc]
        ok = math.isfinite(v) and (lo is None or v >= lo) and (hi is None or v <= hi)
        if not ok:
            want = f">= {lo}" if hi is None else f"<= {hi}" if lo is None else f"in [{lo}, {hi}]"
            raise ConfigError(f"expected a value {want}, found {v!r}", path=path, field=key)


def _build(cls: type, data: Any, prefix: str, path: Path | None, base: Any) -> Any:
    """A ``cls`` instance from ``base`` with the entries of the (partial) table ``data``."""
    if not isinstance(data, dict):
        raise ConfigError(f"expected a table [{prefix}], found {data!r}", path=path, field=prefix)
    hints = typing.get_type_hints(cls)
    known = {f.name: f for f in fields(cls)}
    for key in data:
        if key not in known:
            where = f"{prefix}.{key}" if prefix else key
            raise ConfigError(
                f"unknown setting; expected one of {', '.join(known)}"
                + (f" in [{prefix}]" if prefix else ""),
                path=path,
                field=where,
            )
    changes = {}
    for name, value in data.items():
        key = f"{prefix}.{name}" if prefix else name
        current = getattr(base, name)
        if is_dataclass(current):
            changes[name] = _build(type(current), value, key, path, current)
            continue
        try:
            converted = _convert(value, hints[name])
        except TypeError as exc:
            raise ConfigError(f"expected {exc}, found {value!r}", path=path, field=key) from None
        _check_limit(key, converted, path)
        changes[name] = converted
    try:
        return replace(base, **changes)
    except (InputError, ValueError) as exc:
        sub = getattr(exc, "field", None)
        message = getattr(exc, "message", str(exc))
        named = re.match(r"^(\w+): (.*)$", message, re.S)
        if sub is None and named and named.group(1) in known:
            sub, message = named.groups()
        key = f"{prefix}.{sub}" if sub else prefix
        raise ConfigError(message, path=path, field=key or None) from None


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
    return _build(TrackConfig, data, "", path, config)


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
        path = Path(path)
        if not path.is_file():
            raise ConfigError("config file not found", path=path)
        try:
            data = tomllib.loads(path.read_text(encoding="utf-8"))
        except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
            raise ConfigError(f"cannot parse as TOML: {exc}", path=path) from None
        config = _build(TrackConfig, data, "", path, config)
    if overrides:
        config = apply_overrides(config, list(overrides))
    return resolve(config)


def resolve(config: TrackConfig) -> TrackConfig:
    """Make implicit defaults explicit (the diffusion sigma), so the written config is what ran."""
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


def _plain(value: Any) -> Any:
    if isinstance(value, tuple):
        return [_plain(v) for v in value]
    return value


def config_to_dict(config: Any) -> dict[str, Any]:
    """Nested plain dict of a (nested) config dataclass; None values are left out."""
    out: dict[str, Any] = {}
    for f in fields(config):
        value = getattr(config, f.name)
        if is_dataclass(value):
            out[f.name] = config_to_dict(value)
        elif value is not None:
            out[f.name] = _plain(value)
    return out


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
            plain.append(toml_write.dumps({f.name: _plain(value)}).strip())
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
