"""Write the bundled clips' step moments for method 4's motion prior (data/motion-prior/).

python pipelines/motion_prior_moments.py
"""

from __future__ import annotations

from humantrack.jobs.motion_prior import write_step_moments


def main() -> int:
    print(f"wrote {write_step_moments()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
