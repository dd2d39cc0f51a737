"""Track a sequence folder into a run folder; same options as ``humantrack track``.

python pipelines/track.py SEQUENCE_DIR --out out/track/walk
python pipelines/track.py SEQUENCE_DIR --out out/track/walk --config my.toml --seed 1
python pipelines/track.py SEQUENCE_DIR --out out/track/walk --resume
"""

import sys

from humantrack.cli import main

if __name__ == "__main__":
    raise SystemExit(main(["track", *sys.argv[1:]]))
