"""``python -m afa.report rerender SNAPSHOT``: a snapshot's success tables and Fig. 4 from its raw per-run results.

Needs no simulator and no model: ``SNAPSHOT/runs.csv`` (written by rule ``report`` as ``reports/runs.csv``)
holds every rollout. ``--from-tables`` re-renders a snapshot without raw results from its committed CSVs
(``afa.report.legacy``). ``--out`` writes elsewhere than the snapshot itself.
"""

from __future__ import annotations

import argparse
import sys


def main(argv: list[str] | None = None) -> int:
    from afa.report.snapshot import rerender, rerender_from_tables

    ap = argparse.ArgumentParser(prog="python -m afa.report", description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("rerender", help="re-render a snapshot's success tables and Fig. 4")
    r.add_argument("snapshot", help="a snapshot folder, e.g. docs/cpu-study")
    r.add_argument("--out", default=None, help="write there instead of into the snapshot")
    r.add_argument("--reps", type=int, default=None, help="bootstrap replicates (default: the snapshot's own)")
    r.add_argument("--from-tables", action="store_true",
                   help="no runs.csv: re-render the Markdown from the committed CSVs (averages' intervals withdrawn)")
    args = ap.parse_args(argv)
    try:
        files = rerender_from_tables(args.snapshot, args.out) if args.from_tables else \
            rerender(args.snapshot, args.out, args.reps)  # fmt: skip
    except (FileNotFoundError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    for f in files:
        print(f)
    return 0


if __name__ == "__main__":
    sys.exit(main())
