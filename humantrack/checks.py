"""Checks of the arguments a caller passes: one message per kind of mistake, always InputError.

Each function returns the value in the form the caller computes with (a contiguous array, an
``int``, a ``float``) or raises :class:`~humantrack.errors.InputError` naming the argument
(``field``) and, where given, the camera or frame, with what was expected and what was found.
Settings dataclasses are checked by :func:`humantrack.settings.check` instead.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from numbers import Integral, Real
from typing import Any

import numpy as np

from humantrack.errors import InputError

__all__ = ["alternatives", "bool_mask", "integer", "number", "one_of", "rgb_image"]


def alternatives(choices: Sequence[Any]) -> str:
    """``"1, 2 or 4"``, ``"'grey' or 'chroma'"``: the choices for a message (strings quoted)."""
    words = [repr(c) if isinstance(c, str) else str(c) for c in choices]
    return words[0] if len(words) == 1 else f"{', '.join(words[:-1])} or {words[-1]}"


def rgb_image(
    image: object,
    field: str,
    size: tuple[int, int] | None = None,
    *,
    like: str = "",
    camera: str | None = None,
) -> np.ndarray:
    """``image`` as a contiguous (H, W, 3) uint8 array.

    Parameters
    ----------
    image : (H, W, 3) uint8 array_like
    field : str
        The argument's name, for the message (``"image"``, ``"plates[3]"``).
    size : (int, int), optional
        The (H, W) it must have.
    like : str, optional
        What ``size`` comes from, for the message (``"the background model"``).
    camera : str, optional
        The camera it belongs to.

    Returns
    -------
    (H, W, 3) uint8 ndarray
    """
    arr = np.asarray(image)
    if arr.ndim != 3 or arr.shape[2] != 3:
        raise InputError(
            f"expected an RGB image of shape (H, W, 3), got shape {arr.shape}",
            field=field,
            camera=camera,
        )
    if arr.dtype != np.uint8:
        raise InputError(f"expected dtype uint8, got {arr.dtype}", field=field, camera=camera)
    if size is not None and arr.shape[:2] != tuple(size):
        source = f" (as {like})" if like else ""
        raise InputError(
            f"expected size (H, W) = {tuple(size)}{source}, got {arr.shape[:2]}",
            field=field,
            camera=camera,
        )
    return np.ascontiguousarray(arr)


def bool_mask(
    mask: object,
    field: str,
    shape: tuple[int, int] | None = None,
    *,
    like: str = "",
    camera: str | None = None,
) -> np.ndarray:
    """``mask`` as a contiguous (H, W) bool array.

    Parameters
    ----------
    mask : (H, W) bool array_like
        Other dtypes are refused, so that label or 0/255 images are not misread.
    field : str
        The argument's name, for the message.
    shape : (int, int), optional
        The (H, W) it must have.
    like : str, optional
        What ``shape`` comes from, for the message (``"the image"``).
    camera : str, optional
        The camera it belongs to.

    Returns
    -------
    (H, W) bool ndarray
    """
    arr = np.asarray(mask)
    if arr.ndim != 2:
        raise InputError(
            f"expected a mask of shape (H, W), got shape {arr.shape}", field=field, camera=camera
        )
    if arr.dtype != np.bool_:
        raise InputError(f"expected dtype bool, got {arr.dtype}", field=field, camera=camera)
    if shape is not None and arr.shape != tuple(shape):
        source = f" (as {like})" if like else ""
        raise InputError(
            f"expected shape {tuple(shape)}{source}, got {arr.shape}", field=field, camera=camera
        )
    return np.ascontiguousarray(arr)


def integer(value: object, field: str, low: int | None = None) -> int:
    """``value`` as an ``int`` (Python or NumPy integers; not bool), at least ``low`` if given."""
    if (
        isinstance(value, bool | np.bool_)
        or not isinstance(value, Integral)
        or (low is not None and value < low)
    ):
        bound = "" if low is None else f" >= {low}"
        raise InputError(f"expected an integer{bound}, got {value!r}", field=field)
    return int(value)


def number(value: object, field: str, low: float | None = None) -> float:
    """``value`` as a finite ``float`` (any real number; not bool), at least ``low`` if given."""
    ok = (
        not isinstance(value, bool | np.bool_)
        and isinstance(value, Real)
        and math.isfinite(value)
        and (low is None or value >= low)
    )
    if not ok:
        bound = "" if low is None else f" >= {low}"
        raise InputError(f"expected a finite number{bound}, got {value!r}", field=field)
    return float(value)  # type: ignore[arg-type]


def one_of(value: Any, field: str, choices: Sequence[Any]) -> Any:
    """``value`` if it is one of ``choices``."""
    if isinstance(value, bool | np.bool_) or value not in tuple(choices):
        raise InputError(f"expected {alternatives(choices)}, got {value!r}", field=field)
    return value
