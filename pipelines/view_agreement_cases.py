"""How much of a second person the cross-view agreement removes, on the default studio rig.

    python pipelines/view_agreement_cases.py

A standing body is drawn with the tracker's own cone model in the four views of
:func:`humantrack.camera.humaneva_like_rig`; a second standing body, 1.0 or 1.4 m away, is
added to two of the views only (every pair). The script prints, per pair and offset, the
share of the second person's pixels each of the two views keeps after
:func:`humantrack.silhouette.view_agreement.agreeing_silhouettes` (default settings, switched
on), and the share of the tracked body kept. Synthetic masks, no noise: it measures the
geometry of the test, not a tracker.
"""

from __future__ import annotations

import itertools

import numpy as np

from humantrack.body.kinematics import markers
from humantrack.body.layout import N_DOF, dof_index
from humantrack.body.shape import BodyShape
from humantrack.camera import humaneva_like_rig
from humantrack.render.rasterize import render_masks
from humantrack.silhouette.view_agreement import ViewAgreementConfig, agreeing_silhouettes


def _standing(dx: float = 0.0, dy: float = 0.0) -> np.ndarray:
    x = np.zeros(N_DOF)
    x[dof_index("root_tz")] = 950.0
    x[dof_index("root_tx")], x[dof_index("root_ty")] = dx, dy
    for side in ("l", "r"):
        x[dof_index(f"shoulder_{side}_abduction")] = np.deg2rad(30)
    return x


def main() -> None:
    shape, cams = BodyShape(), humaneva_like_rig()
    x = _standing()
    body = [render_masks(x, shape, c)[0] for c in cams]
    centre = markers(x[None], shape)[0].mean(axis=0)
    config = ViewAgreementConfig(enabled=True)
    print(f"{'views':<8} {'offset mm':<14} second person kept   body kept")
    for pair in itertools.combinations(range(len(cams)), 2):
        for dx, dy in ((1000, 0), (-1000, 0), (0, 1000), (1400, 0), (0, 1400)):
            other = [
                render_masks(_standing(dx, dy), shape, c)[0] & ~b
                for c, b in zip(cams, body, strict=True)
            ]
            shown = [
                b | o if k in pair else b for k, (b, o) in enumerate(zip(body, other, strict=True))
            ]
            res = agreeing_silhouettes(shown, cams, centre, config)
            kept = [np.count_nonzero(res.masks[k] & other[k]) / other[k].sum() for k in pair]
            whole = min(np.count_nonzero(res.masks[k] & body[k]) / body[k].sum() for k in range(4))
            names = "+".join(cams[k].name for k in pair)
            print(f"{names:<8} {f'({dx}, {dy})':<14} {kept[0]:.2f} {kept[1]:.2f}{'':12}{whole:.3f}")


if __name__ == "__main__":
    main()
