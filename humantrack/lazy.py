"""Package front doors that import a name's module only when the name is first used (PEP 562).

A package lists ``{module: names}`` and gets the module-level ``__getattr__`` and ``__dir__``
from :func:`lazy_exports`, so ``import humantrack.io`` stays cheap while ``humantrack.io.X``
works for every name of its ``__all__``.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping, Sequence
from typing import Any

__all__ = ["lazy_exports"]


def lazy_exports(
    package: str, namespace: dict[str, Any], exports: Mapping[str, Sequence[str]]
) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """The ``__getattr__`` and ``__dir__`` of a package that exports ``exports`` lazily.

    Parameters
    ----------
    package : str
        The package's ``__name__``.
    namespace : dict
        The package's ``globals()``; a name is stored there on first use.
    exports : mapping of str to sequence of str
        Sub-module name -> the names it provides.

    Returns
    -------
    (callable, callable)
        ``__getattr__(name)`` and ``__dir__()`` for the package's module level.
    """

    def __getattr__(name: str) -> Any:
        for module, names in exports.items():
            if name in names:
                value = getattr(importlib.import_module(f"{package}.{module}"), name)
                namespace[name] = value
                return value
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    def __dir__() -> list[str]:
        return sorted(set(namespace) | set(namespace.get("__all__", ())))

    return __getattr__, __dir__
