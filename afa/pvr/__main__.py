"""Command line: ``python -m afa.pvr list`` (the zoo table) and ``python -m afa.pvr fetch NAME ...``."""

from __future__ import annotations

import argparse
import logging
import sys


def _table(weights_dir: str) -> str:
    from afa.pvr import get_spec, list_pvrs, weights_present

    cols = ["name", "in paper", "architecture", "objective", "data", "source", "licence", "weights"]
    rows = []
    for name in list_pvrs():
        s = get_spec(name)
        present = weights_present(name, weights_dir)
        rows.append([name, s.in_paper, s.arch, s.objective, s.data, s.source, s.licence,
                     "random init" if present is None else "present" if present else "missing"])
    widths = [max(len(c), *(len(r[i]) for r in rows)) for i, c in enumerate(cols)]
    fmt = "  ".join(f"{{:<{w}}}" for w in widths)
    return "\n".join([fmt.format(*cols), fmt.format(*("-" * w for w in widths))] + [fmt.format(*r) for r in rows])


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m afa.pvr", description=__doc__)
    p.add_argument("--weights-dir", default="resources/weights")
    sub = p.add_subparsers(dest="cmd", required=True)
    sub.add_parser("list", help="print the PVR zoo and whether each weight file is present")
    f = sub.add_parser("fetch", help="download and verify weight files (needs internet)")
    f.add_argument("names", nargs="+")
    args = p.parse_args(argv)
    if args.cmd == "list":
        print(_table(args.weights_dir))
        return 0
    from afa.pvr import fetch_weights

    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(message)s")
    for name in args.names:
        print(fetch_weights(name, args.weights_dir))
    return 0


if __name__ == "__main__":
    sys.exit(main())
