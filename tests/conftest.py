"""Shared fixtures: the bundled data folder and retargeted clips (computed once per session)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

DATA = Path(__file__).resolve().parents[1] / "data"
CLIPS = {"walk": "02_01", "jog": "02_03", "balance": "02_04"}


@pytest.fixture(scope="session", autouse=True)
def _private_cache(tmp_path_factory):
    """Keep every test's rendered sequences out of the user's cache. The compiled kernels stay
    in the user's Numba cache (found before the override), so a second session reuses them."""
    import os

    from humantrack._jit import numba_cache_dir

    numba_cache_dir()

    old = os.environ.get("HUMANTRACK_CACHE")
    os.environ["HUMANTRACK_CACHE"] = str(tmp_path_factory.mktemp("cache"))
    yield
    if old is None:
        os.environ.pop("HUMANTRACK_CACHE", None)
    else:
        os.environ["HUMANTRACK_CACHE"] = old


@pytest.fixture(scope="session")
def data_dir() -> Path:
    return DATA


@pytest.fixture(scope="session")
def retargeted():
    """Retargeted bundled clips at 60 Hz, keyed by clip name."""
    from humantrack.io.acclaim import load_cmu_clip
    from humantrack.io.retarget import retarget

    out = {}
    for name, stem in CLIPS.items():
        mocap = load_cmu_clip(DATA / "cmu-mocap" / "02.asf", DATA / "cmu-mocap" / f"{stem}.amc")
        out[name] = retarget(mocap)
    return out


@pytest.fixture()
def rng() -> np.random.Generator:
    return np.random.default_rng(20261213)
