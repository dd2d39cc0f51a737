"""Settings files: TOML tables read into nested frozen dataclasses, types and limits checked.

One reader for every settings file of the project (``humantrack track``'s configuration, the
silhouette chain's and the studio's). :func:`build` turns a (partial) TOML table into a
dataclass, starting from its defaults or a given instance; a key that does not exist, a value
of the wrong type and a value out of range each raise one :class:`~humantrack.errors.ConfigError`
naming the file and the dotted key (``silhouette.levelset.band``) and saying what was expected.

* Types come from the dataclass's annotations: ``bool``, ``int``, ``float`` (an integer is
  accepted), ``str``, tuples of those (a TOML array: ``tuple[float, ...]`` of any length,
  ``tuple[float, float]`` of two) and unions of them. A field holding a dataclass is a table.
* Limits are declared beside each field with :func:`setting`
  (``band: float = setting(1.2, low=1.0)``) and checked by :func:`check`, which the algorithms
  also call on the settings they are handed, so the file and the code refuse the same values.
* Checks that need code live in the dataclass's ``__post_init__`` and raise
  :class:`~humantrack.errors.InputError` with ``field=`` the field's name; the reader extends
  that name to the dotted key and adds the file.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import tomllib
import types
import typing
from dataclasses import dataclass, fields, is_dataclass, replace
from numbers import Integral, Real
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from humantrack.errors import ConfigError, InputError

__all__ = ["Limit", "setting", "check", "build", "read_toml", "read", "to_dict", "plain"]

T = TypeVar("T")

_LIMIT = "humantrack.limit"  # key of a field's Limit in its dataclass metadata


@dataclass(frozen=True)
class Limit:
    """What a setting may hold beyond its type. Numbers (and each number of a tuple) under a
    limit must be finite.

    Attributes
    ----------
    low, high : float, optional
        Inclusive bounds.
    above : float, optional
        Exclusive lower bound.
    at_most : str, optional
        Another field of the same dataclass that the value may not exceed
        (``omega <= epsilon``).
    choices : tuple, optional
        The allowed values (of each element, for a tuple).
    why : str
        Why the limit is what it is, added to the message.
    """

    low: float | None = None
    high: float | None = None
    above: float | None = None
    at_most: str | None = None
    choices: tuple[Any, ...] | None = None
    why: str = ""


def setting(
    default: Any,
    *,
    low: float | None = None,
    high: float | None = None,
    above: float | None = None,
    at_most: str | None = None,
    choices: tuple[Any, ...] | None = None,
    why: str = "",
) -> Any:
    """A dataclass field with ``default`` and a :class:`Limit` (see there for the arguments)."""
    limit = Limit(low=low, high=high, above=above, at_most=at_most, choices=choices, why=why)
    return dataclasses.field(default=default, metadata={_LIMIT: limit})


@functools.cache
def _hints(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def _join(prefix: str, name: str) -> str:
    return f"{prefix}.{name}" if prefix else name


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
        one = _describe(args[0]).replace("a ", "", 1).replace("an ", "", 1)
        if len(args) == 2 and args[1] is Ellipsis:
            return f"a list of {one}s"
        return f"a list of {len(args)} {one}s"
    if origin in (typing.Union, types.UnionType):
        return " or ".join(_describe(a) for a in args if a is not type(None))
    return str(hint)


def _items(hint: Any, n: int) -> tuple[Any, ...] | None:
    """Element types of a tuple ``hint`` for ``n`` values, or None if ``n`` is the wrong length."""
    args = typing.get_args(hint)
    if len(args) == 2 and args[1] is Ellipsis:
        return (args[0],) * n
    return args if len(args) == n else None


def _convert(value: Any, hint: Any) -> Any:
    """A TOML ``value`` as type ``hint``; raises TypeError naming the type when it is not one."""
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
        if isinstance(value, list | tuple) and (kinds := _items(hint, len(value))) is not None:
            try:
                return tuple(_convert(v, k) for v, k in zip(value, kinds, strict=True))
            except TypeError:
                pass  # named as the whole list below
    elif origin in (typing.Union, types.UnionType):
        for arg in args:
            if arg is type(None):
                if value is None:
                    return None
                continue
            try:
                return _convert(value, arg)
            except TypeError:
                pass
    raise TypeError(_describe(hint))


def _matches(value: Any, hint: Any) -> bool:
    """Whether a value handed over in code has type ``hint`` (NumPy scalars included)."""
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if hint is bool:
        return isinstance(value, bool | np.bool_)
    if hint is int:
        return isinstance(value, Integral) and not isinstance(value, bool | np.bool_)
    if hint is float:
        return isinstance(value, Real) and not isinstance(value, bool | np.bool_)
    if hint is str:
        return isinstance(value, str)
    if origin is tuple:
        kinds = _items(hint, len(value)) if isinstance(value, list | tuple) else None
        return kinds is not None and all(_matches(v, k) for v, k in zip(value, kinds, strict=True))
    if origin in (typing.Union, types.UnionType):
        return any(value is None if a is type(None) else _matches(value, a) for a in args)
    return True  # a type the readers do not convert


def _finite(value: Any) -> bool:
    return isinstance(value, Real) and not isinstance(value, bool) and math.isfinite(value)


def _within(v: float, limit: Limit, values: dict[str, Any]) -> str | None:
    """None if the number ``v`` keeps ``limit``, else what was expected, in words."""
    lo, hi, above = limit.low, limit.high, limit.above
    ok = (
        math.isfinite(v)
        and (lo is None or v >= lo)
        and (hi is None or v <= hi)
        and (above is None or v > above)
    )
    if not ok:
        if above is not None:
            return f"a value > {above}" if hi is None else f"a value in ({above}, {hi}]"
        if lo is None:
            return "a finite number" if hi is None else f"a value <= {hi}"
        return f"a value >= {lo}" if hi is None else f"a value in [{lo}, {hi}]"
    other = values[limit.at_most] if limit.at_most else None
    if _finite(other) and v > other:  # a bad other field is reported by its own check
        return f"a value <= {limit.at_most} = {other}"
    return None


def _check_values(
    cls: type, values: dict[str, Any], prefix: str, path: Path | None, names: set[str] | None
) -> None:
    """Check the types and limits of ``values`` (field -> value) of a ``cls``; not recursive."""
    hints = _hints(cls)
    for f in fields(cls):
        value = values[f.name]
        if (names is not None and f.name not in names) or is_dataclass(value):
            continue
        key = _join(prefix, f.name)
        if not _matches(value, hints[f.name]):
            message = f"expected {_describe(hints[f.name])}, found {value!r}"
            raise ConfigError(message, path=path, field=key)
        limit = f.metadata.get(_LIMIT)
        if limit is None:
            continue
        why = f" ({limit.why})" if limit.why else ""
        for v in value if isinstance(value, tuple) else (value,):
            if limit.choices is not None:
                if v not in limit.choices:
                    allowed = ", ".join(map(str, limit.choices))
                    message = f"expected one of {allowed}, found {v!r}{why}"
                    raise ConfigError(message, path=path, field=key)
            elif isinstance(v, Real) and not isinstance(v, bool):  # strings, bools: type only
                want = _within(v, limit, values)
                if want is not None:
                    message = f"expected {want}, found {v!r}{why}"
                    raise ConfigError(message, path=path, field=key)


def check(config: Any, prefix: str = "", path: str | Path | None = None) -> None:
    """Check every field of the settings dataclass ``config`` (nested ones too) against its type
    and :class:`Limit`.

    Parameters
    ----------
    config : dataclass instance
    prefix : str
        Dotted key of ``config`` itself, for the messages (``"levelset"``: ``levelset.band``).
    path : str or Path, optional
        The file it came from, for the messages.

    Raises
    ------
    ConfigError
        Naming the first field of the wrong type or out of its limits.
    """
    path = None if path is None else Path(path)
    values = {f.name: getattr(config, f.name) for f in fields(config)}
    _check_values(type(config), values, prefix, path, None)
    for name, value in values.items():
        if is_dataclass(value):
            check(value, _join(prefix, name), path)


def _affected(cls: type, changed: set[str]) -> set[str]:
    """``changed`` and the fields whose limits name one of them."""
    out = set(changed)
    for f in fields(cls):
        limit = f.metadata.get(_LIMIT)
        if limit is not None and limit.at_most in changed:
            out.add(f.name)
    return out


def build(
    cls: type[T],
    data: Any,
    *,
    path: str | Path | None = None,
    prefix: str = "",
    base: T | None = None,
) -> T:
    """A ``cls`` instance: ``base`` (default: ``cls()``) with the entries of the table ``data``.

    Parameters
    ----------
    cls : dataclass type
    data : dict
        A (partial) TOML table: a key per field, a nested table per dataclass field.
    path : str or Path, optional
        The file ``data`` was read from, for the messages.
    prefix : str
        Dotted key of the table, for the messages (``"silhouette"``).
    base : cls instance, optional
        What the keys not in ``data`` keep.

    Raises
    ------
    ConfigError
        A key that ``cls`` does not have, a value of the wrong type or out of range, or a value
        that the dataclass's own checks refuse; naming ``path`` and the dotted key.
    """
    path = None if path is None else Path(path)
    base = cls() if base is None else base
    if not isinstance(data, dict):
        raise ConfigError(f"expected a table [{prefix}], found {data!r}", path=path, field=prefix)
    known = [f.name for f in fields(cls)]
    for key in data:
        if key not in known:
            raise ConfigError(
                f"unknown setting; expected one of {', '.join(known)}"
                + (f" in [{prefix}]" if prefix else ""),
                path=path,
                field=_join(prefix, key),
            )
    hints = _hints(cls)
    changes = {}
    for name, value in data.items():
        key = _join(prefix, name)
        current = getattr(base, name)
        if is_dataclass(current):
            changes[name] = build(type(current), value, path=path, prefix=key, base=current)
            continue
        try:
            changes[name] = _convert(value, hints[name])
        except TypeError as exc:
            raise ConfigError(f"expected {exc}, found {value!r}", path=path, field=key) from None
    values = {f: getattr(base, f) for f in known} | changes
    _check_values(cls, values, prefix, path, _affected(cls, set(changes)))
    try:
        return replace(base, **changes)
    except InputError as exc:
        key = _join(prefix, exc.field) if exc.field else prefix
        raise ConfigError(exc.message, path=path, field=key or None) from None


def read_toml(path: str | Path) -> dict[str, Any]:
    """The tables of the TOML file ``path``; a missing or unparsable file is a ConfigError."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError("config file not found", path=path)
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ConfigError(f"cannot parse as TOML: {exc}", path=path) from None


def read(cls: type[T], path: str | Path) -> T:
    """A ``cls`` from its defaults and the TOML file ``path`` (see :func:`build`)."""
    return build(cls, read_toml(path), path=path)


def plain(value: Any) -> Any:
    """``value`` with tuples as lists (for TOML)."""
    if isinstance(value, tuple):
        return [plain(v) for v in value]
    return value


def to_dict(config: Any) -> dict[str, Any]:
    """Nested plain dict of a (nested) settings dataclass; None values are left out."""
    out: dict[str, Any] = {}
    for f in fields(config):
        value = getattr(config, f.name)
        if is_dataclass(value):
            out[f.name] = to_dict(value)
        elif value is not None:
            out[f.name] = plain(value)
    return out
