"""The default layout (Rerun blueprint) of a recording, and the entity paths it points at.

``world/<cam>`` holds a camera's pose, ``world/<cam>/image`` its pinhole and working-size
frames with the 2-D overlays below it, ``world/<cam>/full`` the full-size pinhole and frames
when they are recorded (:class:`humantrack.record.rerun_sink.RerunSink`).
"""

from __future__ import annotations

from collections.abc import Sequence

import rerun.blueprint as rrb

from humantrack.camera import Camera

__all__ = ["TRACK_SERIES", "camera_entity", "full_entity", "default_blueprint"]


def camera_entity(cam: Camera) -> str:
    """The entity of a camera's pose: ``world/<cam>`` (its pinhole and frames at
    ``world/<cam>/image``)."""
    return f"world/{cam.name}"


#: Time-series panels of a tracking recording: (panel name, entity origin).
TRACK_SERIES: tuple[tuple[str, str], ...] = (
    ("3-D error (mm)", "metrics/error_3d_mm"),
    ("2-D error (px)", "metrics/error_2d_px"),
    ("view weights theta", "metrics/theta"),
    ("confidence: cost, explained share", "metrics/confidence"),
)


def full_entity(cam: Camera) -> str:
    """The entity of a camera's full-size pinhole and frames: ``world/<cam>/full``."""
    return f"world/{cam.name}/full"


def default_blueprint(
    cameras: Sequence[Camera],
    series: Sequence[tuple[str, str]] = (("metrics", "metrics"),),
    full_cameras: Sequence[Camera] = (),
    silhouettes: bool = True,
) -> rrb.Blueprint:
    """A 3-D view of the rig, body and particles above time-series panels, beside a grid of the
    camera views: each camera's frame (with the projected model, both skeletons and the true
    masks drawn on it) and, with ``silhouettes``, beside it its silhouette stages on their own.

    Parameters
    ----------
    cameras : sequence of Camera
    series : sequence of (str, str)
        One time-series panel per (name, origin entity), e.g. :data:`TRACK_SERIES`.
    full_cameras : sequence of Camera
        Cameras whose frames are also recorded at the files' own size (``world/<cam>/full``):
        they get a second tab, one view per camera at that size, and are left out of the 3-D
        view (their frustum is the working-size one's).
    silhouettes : bool
        Give every camera a view of its silhouette stages beside its frame.
    """
    views = []
    for c in cameras:
        origin = f"{camera_entity(c)}/image"
        if not silhouettes:
            views.append(rrb.Spatial2DView(origin=origin, name=c.name))
            continue
        frame = rrb.Spatial2DView(
            origin=origin, contents=["+ $origin/**", "- $origin/silhouette/**"], name=c.name
        )
        masks = rrb.Spatial2DView(
            origin=origin, contents="+ $origin/silhouette/**", name=f"{c.name} silhouettes"
        )
        views.append(rrb.Horizontal(frame, masks))
    panels = [rrb.TimeSeriesView(origin=origin, name=name) for name, origin in series]
    cams: rrb.Container = rrb.Grid(*views, name="frames and silhouettes")
    if full_cameras:
        full = [
            rrb.Spatial2DView(origin=full_entity(c), name=f"{c.name} {c.width} x {c.height}")
            for c in full_cameras
        ]
        cams = rrb.Tabs(cams, rrb.Grid(*full, name="full-size frames"), active_tab=0)
    rig = rrb.Spatial3DView(
        origin="world",
        contents=["+ $origin/**", *(f"- {full_entity(c)}/**" for c in full_cameras)],
        name="rig, body and particles",
    )
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(rig, *panels, row_shares=[3] + [1] * len(panels)),
            cams,
            column_shares=[2, 3],
        ),
        collapse_panels=True,
    )
