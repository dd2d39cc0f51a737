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

# Idle OpenMP threads of Numba's parallel kernels spin for a bounded while (GNU OpenMP's
# GOMP_SPINCOUNT iterations, well under a millisecond) before they sleep. The tracker calls its
# threaded likelihood once per annealing layer, about a millisecond apart: with threads that
# slept at once (OMP_WAIT_POLICY=PASSIVE, the setting here until the level set, which called
# threaded kernels thousands of times per frame, became serial) it ran at 34-39 frames/s at 1/2,
# with this spin at 48-49, the same as spinning without end (pipelines/benchmark.py --only
# tracker, 2 runs each). Set before Numba starts its threads; values the user set are kept.
os.environ.setdefault("GOMP_SPINCOUNT", "300000")

__version__ = "0.1.0"
