"""The commands' work, one module per command: each job is one library call that the command
line and the ``pipelines/`` scripts make.

``track`` (track and evaluate a sequence), ``demo`` (the main job on the bundled data),
``experiment`` (the paper's three-method experiment), ``studio`` (film and record the synthetic
studio), ``silhouettes`` and ``silhouette_scores`` (silhouettes of a sequence or a video, scored
against ground truth), ``check`` (a sequence's calibration against its frames).

The jobs sit above :mod:`humantrack.pipeline`, which sits above the algorithms.
"""
