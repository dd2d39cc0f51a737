"""humantrack: markerless multi-view articulated human motion capture.

An annealed particle filter over a 15-part truncated-cone body model, scored by a
bi-directional silhouette likelihood in every calibrated camera (Liu, Ng, Chan and Song,
"A New Multi-View Articulated Human Motion Tracking Algorithm With Improved Silhouette
Extraction and View Adaptive Fusion").

Conventions, stated once: the world is in millimetres with z up; camera frames follow OpenCV
(x right, y down, z forward); images are indexed ``[row, col]`` with pixel centres at integer
coordinates.
"""

__version__ = "0.1.0"
