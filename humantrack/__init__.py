"""humantrack: markerless multi-view articulated human motion capture.

An annealed particle filter over a 15-part truncated-cone body model, scored by a
bi-directional silhouette likelihood in every calibrated camera (Liu, Ng, Chan and Song,
"A New Multi-View Articulated Human Motion Tracking Algorithm With Improved Silhouette
Extraction and View Adaptive Fusion").

Conventions, stated once: the world is in millimetres with z up; camera frames follow OpenCV
(x right, y down, z forward); images are indexed ``[row, col]`` with pixel centres at integer
coordinates.
"""

import os

# Idle OpenMP threads of Numba's parallel kernels sleep instead of spinning: on a machine whose
# cores are shared (2 cores here, other jobs running), spinning threads made the level set about
# 20 times slower. Set before Numba starts its threads; a value the user set is kept.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

__version__ = "0.1.0"
