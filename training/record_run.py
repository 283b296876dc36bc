"""Keep a training run's records (no weights, no replay) in a folder, e.g. experiments/records/NAME.

Copies config.yaml, progress.json, episodes.csv and curve.png, and exports the run's TensorBoard
scalars as scalars.csv (env_step plus one column per tag).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from airhockey_training.records import export_record


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("run_dir", type=Path, help="the run directory (train.py --run-dir)")
    parser.add_argument("dest", type=Path, help="records folder, e.g. experiments/records/NAME")
    args = parser.parse_args(argv)
    try:
        written = export_record(args.run_dir, args.dest)
    except FileNotFoundError as exc:
        print(f"record_run.py: {exc}", file=sys.stderr)
        return 2
    print(f"{args.dest}: {', '.join(written)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
