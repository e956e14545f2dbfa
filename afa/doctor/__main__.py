"""``python -m afa.doctor``: the preflight of a run, before its first job (exit 1 when a check fails).

python -m afa.doctor --configfile config/paper.yaml --profile workflow/profiles/slurm
python -m afa.doctor --configfile tests/config/tiny.yaml --device cpu      # what CI runs
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

import yaml

from afa.core.config import validate_config
from afa.doctor.checks import ROOT, run_checks


def merged_config(paths: list[str]) -> dict:
    """The config files merged as Snakemake merges --configfile (later keys win, dicts merged), validated."""
    out: dict = {}

    def merge(a: dict, b: dict) -> None:
        for k, v in b.items():
            if isinstance(v, dict) and isinstance(a.get(k), dict):
                merge(a[k], v)
            else:
                a[k] = v

    for p in paths or [str(ROOT / "config.yaml")]:
        merge(out, yaml.safe_load(Path(p).read_text()) or {})
    return validate_config(out)


def profile_requests(paths: list[str], profile: str, workdir: str) -> dict[str, int]:
    """Each rule's largest mem_mb request, from a dry run of the run through the profile."""
    files = [a for p in paths for a in ("--configfile", str(Path(p).resolve()))]
    res = subprocess.run(
        [sys.executable, "-m", "snakemake", "--snakefile", str(ROOT / "Snakefile"), "-n", "--forceall", "--nolock",
         "--profile", str(Path(profile).resolve()), *files, "--directory", workdir],
        capture_output=True, text=True, timeout=600, cwd=ROOT,
    )  # fmt: skip
    if res.returncode != 0:
        raise RuntimeError(f"the dry run through {profile} failed: {(res.stdout + res.stderr)[-1500:]}")
    out: dict[str, int] = {}
    rule = None
    for line in res.stdout.splitlines():
        if m := re.match(r"^(?:local)?rule (\w+):", line):
            rule = m.group(1)
        elif rule and (m := re.search(r"\bmem_mb=(\d+)", line)):
            out[rule] = max(out.get(rule, 0), int(m.group(1)))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m afa.doctor", description=__doc__.split("\n")[0])
    ap.add_argument("--configfile", action="append", default=[], help="the run's config file(s), in order")
    ap.add_argument("--profile", help="the Snakemake profile the run uses: check its memory requests")
    ap.add_argument("--device", choices=["auto", "cpu", "cuda"], default="auto",
                    help="auto: CUDA is needed where the config's stages ask for it")  # fmt: skip
    ap.add_argument("--directory", default=".", help="the run folder (free disk is checked there)")
    ap.add_argument("--no-render", action="store_true", help="skip the rendered frame")
    ap.add_argument("--out", help="also write the report to this file (atomically)")
    args = ap.parse_args(argv)
    cfg = merged_config(args.configfile)
    if args.device == "cpu":
        cfg = {**cfg, **{s: {**cfg[s], "device": "cpu"} for s in ("features", "train", "evaluate")}}
    requests = profile_requests(args.configfile, args.profile, args.directory) if args.profile else None
    checks = run_checks(cfg, args.device, Path(args.directory), requests, render=not args.no_render)
    failed = [c for c in checks if not c.ok]
    text = "\n".join(c.line() for c in checks)
    text += f"\n{len(checks) - len(failed)} of {len(checks)} checks passed" + (
        f"; fix the {len(failed)} failure(s) above before the run" if failed else "") + "\n"  # fmt: skip
    print(text, end="")
    if args.out:
        out = Path(args.out)
        out.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=out.parent, prefix=out.name + ".tmp")
        with os.fdopen(fd, "w") as f:
            f.write(text)
        os.replace(tmp, out)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
