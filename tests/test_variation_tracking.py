"""Methods 3 and 4 across studio variations: a tiny run, its resume, and the ratio table."""

from __future__ import annotations

import pandas as pd
import pytest

from humantrack.errors import InputError
from humantrack.jobs.variation_tracking import TABLE, ratio_table, track_variations
from humantrack.tracking.apf import APFConfig


def test_ratio_table_divides_by_the_default_studio_of_the_same_method():
    rows = pd.DataFrame(
        {
            "variation": ["default", "default", "rig-3", "rig-3", "rig-3"],
            "method": ["method3", "method4", "method3", "method4", "method4"],
            "mean_mm": [60.0, 30.0, 90.0, 33.0, 39.0],
            "swap_share": [0.1, 0.0, 0.2, 0.0, 0.02],
        }
    )
    table = ratio_table(rows).set_index(["variation", "method"])
    assert table.loc[("rig-3", "method3"), "ratio_to_default"] == pytest.approx(1.5)
    assert table.loc[("rig-3", "method4"), "mean_mm"] == pytest.approx(36.0)
    assert table.loc[("rig-3", "method4"), "ratio_to_default"] == pytest.approx(1.2)
    assert table.loc[("rig-3", "method4"), "swap_share"] == pytest.approx(0.01)
    assert table.loc[("default", "method4"), "ratio_to_default"] == pytest.approx(1.0)


@pytest.mark.slow
def test_a_tiny_run_writes_a_row_per_method_and_resumes(tmp_path):
    """Renders 2 walk frames and tracks them twice (about 30 s idle): in the slow set."""
    apf = APFConfig(layers=2, particles=20)
    lines: list[str] = []
    rows = track_variations(tmp_path, ["default"], frames=2, apf=apf, log=lines.append)
    assert list(rows["method"]) == ["method3", "method4"]
    assert (rows["frames"] == 2).all() and (rows["cameras"] == 4).all()
    assert rows["mean_mm"].between(0.0, 500.0).all()
    assert {"pelvis_mm", "ankle_r_mm", "swap_share"} <= set(rows.columns)
    assert len(lines) == 2 and (tmp_path / TABLE).is_file()
    again = track_variations(tmp_path, ["default"], frames=2, apf=apf, log=lines.append)
    assert len(lines) == 2  # nothing run again
    pd.testing.assert_frame_equal(
        again.reset_index(drop=True), rows, check_dtype=False, check_exact=False, atol=1e-3
    )


def test_unknown_names_fail_before_any_rendering(tmp_path):
    with pytest.raises(InputError):
        track_variations(tmp_path, ["no-such-studio"], frames=2)
    with pytest.raises(InputError, match="methods"):
        track_variations(tmp_path, ["default"], frames=2, methods=["method9"])
    assert not any(tmp_path.iterdir())


def test_method4_fixed_is_method4_without_the_growing_steps():
    from dataclasses import replace

    from humantrack.config import METHOD4_SEARCH
    from humantrack.jobs.variation_tracking import SEARCHES

    assert SEARCHES["method4"] == METHOD4_SEARCH and METHOD4_SEARCH.refine_expand_moved
    fixed = SEARCHES["method4-fixed"]
    assert fixed.refine_expand == 1.0 and not fixed.refine_expand_moved
    assert replace(fixed, refine_expand=2.0, refine_expand_moved=True) == METHOD4_SEARCH
