"""Command line: ``python -m afa.pvr list`` (the zoo table: the Table I renderer of the registry) and ``python -m afa.pvr fetch NAME ...``."""

from __future__ import annotations

import argparse
import logging
import sys


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m afa.pvr", description=__doc__)
    p.add_argument("--weights-dir", default="resources/weights")
    sub = p.add_subparsers(dest="cmd", required=True)
    sub.add_parser("list", help="print the PVR zoo and each weight file's lock state (locked, unlocked, absent)")
    f = sub.add_parser("fetch", help="download, verify and lock weight files (needs internet)")
    f.add_argument("names", nargs="+")
    args = p.parse_args(argv)
    if args.cmd == "list":
        from afa.pvr.registry import zoo_table_markdown

        print(zoo_table_markdown(args.weights_dir), end="")
        return 0
    from afa.pvr import fetch_weights

    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(message)s")
    for name in args.names:
        print(fetch_weights(name, args.weights_dir))
    return 0


if __name__ == "__main__":
    sys.exit(main())
