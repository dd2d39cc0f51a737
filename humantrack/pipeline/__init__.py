"""The frame-by-frame dataflow: the runner, its stages, the run's tables and its checkpoint.

``runner`` moves one frame at a time through the stages and into the sinks; ``stages`` adapts the
reader, the silhouette chain, the tracker and the errors to it; ``tables`` writes the run's CSV
and TRC files row by row; ``checkpoint`` saves and restores what a resumed run needs.
"""
