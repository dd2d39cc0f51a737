"""The paper's three methods are one table; every spelling of a method round-trips through it and
is what the outputs have always said."""

from __future__ import annotations

from dataclasses import replace

import pandas as pd
import pytest

from humantrack.config import (
    ALL_METHOD_NAMES,
    METHOD4,
    METHOD_NAMES,
    PAPER_METHODS,
    TrackConfig,
    find_method,
    load_config,
)
from humantrack.config import METHODS as ALL_METHODS
from humantrack.errors import InputError
from humantrack.jobs.demo import summary_table
from humantrack.jobs.experiment import METHODS

# What CSV files, folders, recordings and --method have always spelled.
NAMES = ["baseline+equal", "improved+equal", "improved+adaptive"]
LABELS = ["1 baseline + equal", "2 improved + equal", "3 improved + adaptive"]
SLUGS = ["method1", "method2", "method3"]


def test_the_spellings_are_unchanged():
    assert [m.number for m in PAPER_METHODS] == [1, 2, 3]
    assert [m.name for m in PAPER_METHODS] == NAMES
    assert [m.label for m in PAPER_METHODS] == LABELS
    assert [m.slug for m in PAPER_METHODS] == SLUGS
    assert list(METHOD_NAMES) == NAMES and list(METHODS) == LABELS
    for method in PAPER_METHODS:
        pair = (method.silhouettes, method.fusion)
        assert METHOD_NAMES[method.name] == pair and METHODS[method.label] == pair


def test_method4_is_the_default_and_beyond_the_papers_table():
    assert ALL_METHODS == (*PAPER_METHODS, METHOD4)
    assert METHOD4.name == "improved+adaptive+search" and METHOD4.slug == "method4"
    assert METHOD4.label == "4 improved + adaptive + search" and METHOD4.search.active
    assert all(not m.search.active for m in PAPER_METHODS)
    assert list(ALL_METHOD_NAMES) == [*NAMES, METHOD4.name]
    assert find_method(TrackConfig().method) is METHOD4
    assert find_method(load_config(None, []).method) is METHOD4


@pytest.mark.parametrize("method", ALL_METHODS, ids=[*SLUGS, "method4"])
def test_every_spelling_round_trips(method):
    for spelling in (method.name, method.label, method.slug):
        assert find_method(spelling) is method
    config = TrackConfig()
    config = replace(
        config,
        run=replace(config.run, silhouettes=method.silhouettes),
        tracker=replace(config.tracker, fusion=method.fusion, search=method.search),
    )
    assert config.method == method.name and find_method(config.method) is method
    loaded = load_config(None, [method.overrides()])
    assert find_method(loaded.method) is method
    assert loaded.tracker.search == method.search


def test_a_pair_outside_the_table_is_still_a_method_name_but_not_a_paper_method():
    config = load_config(None, [PAPER_METHODS[0].overrides()])
    config = replace(config, tracker=replace(config.tracker, fusion="adaptive"))
    assert config.method == "baseline+adaptive"
    with pytest.raises(InputError, match="baseline\\+adaptive") as info:
        find_method(config.method)
    assert info.value.field == "method"


def test_the_demo_table_is_headed_by_the_labels():
    labels = [m.label for m in ALL_METHODS]
    rows = [
        {"clip": "jog", "method": label, "mean_mm": 50.0 + k, "std_mm": 1.0, "frames": 20}
        for k, label in enumerate(labels)
    ]
    lines = summary_table(pd.DataFrame(rows)).splitlines()
    assert lines[0] == (
        "clip     frames      1 baseline + equal      2 improved + equal   3 improved + adaptive"
        "  4 improved + adaptive + search"
    )
    assert lines[1].split() == ("jog 20 50.0 +- 1.0 51.0 +- 1.0 52.0 +- 1.0 53.0 +- 1.0".split())
