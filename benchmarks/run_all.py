"""Run every benchmark in this folder, one after the other (`make bench`).

Each prints its own table with the peer measured in the same run. Extra arguments
after `--only NAME ...` pick some of them: ekf, plan, field, datasets, sweep, grid,
rosbag, backends, ekf_forms.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ORDER = ["ekf", "ekf_forms", "field", "plan", "datasets", "sweep", "grid", "rosbag",
         "backends"]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="+", choices=ORDER, default=ORDER)
    args = ap.parse_args()
    failed = []
    for name in args.only:
        print(f"\n=== benchmarks/bench_{name}.py ===", flush=True)
        rc = subprocess.call([sys.executable, str(HERE / f"bench_{name}.py")])
        if rc:
            failed.append(name)
    if failed:
        print(f"failed: {', '.join(failed)}", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
