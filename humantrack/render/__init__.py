"""Rendering: the model rasteriser (:mod:`~humantrack.render.rasterize`: masks and part labels of
posed bodies, drawn with the projection and row extents of :mod:`humantrack.cones`) and the
synthetic capture studio (:mod:`humantrack.render.studio`)."""

from humantrack.render.rasterize import rasterize_poses, render_labels, render_masks

__all__ = ["rasterize_poses", "render_labels", "render_masks"]
