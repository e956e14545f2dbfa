"""Every Snakemake command that the README and the pages a newcomer reads first (installation, getting
started, troubleshooting) give works on a fresh clone: each runs here as a dry run (``-n``), so a target no
rule makes, a config key the schema refuses or an unexpanded glob fails this test instead of the reader."""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGES = ["README.md", "docs/installation.md", "docs/quickstart.md", "docs/troubleshooting.md"]
SPAN = re.compile(r"`([^`\n]*\.venv/bin/snakemake[^`\n]*)`")
FENCE = re.compile(r"```bash\n(.*?)```", re.S)
# Commands that a dry run cannot stand for, each with the reason.
NOT_DRY = {
    "--report": "needs a finished run (docs/troubleshooting.md says so)",
    "--sdm conda": "needs conda, which the reference install does not have",
}
pytestmark = pytest.mark.slow  # one workflow parse per command, ~10 s each on 2 cores


def _commands() -> list[tuple[str, str]]:
    found = []
    for page in PAGES:
        text = (ROOT / page).read_text()
        lines = [m for block in FENCE.findall(text) for m in block.splitlines()] + SPAN.findall(text)
        for line in lines:
            cmd = line.split(" #")[0].split("&&")[-1].strip()
            if ".venv/bin/snakemake" in cmd:
                found.append((page, cmd[cmd.index(".venv/bin/snakemake") :]))
    first = {}  # each command once, under the first page that gives it
    for page, cmd in found:
        first.setdefault(cmd, page)
    return sorted((page, cmd) for cmd, page in first.items())


COMMANDS = _commands()


def test_the_pages_give_commands():
    pages = {page for page, _ in COMMANDS}
    assert {"README.md", "docs/quickstart.md"} <= pages and len(COMMANDS) >= 10, COMMANDS


@pytest.mark.parametrize(("page", "command"), COMMANDS)
def test_command_dry_runs(page, command, tmp_path):
    for flag, why in NOT_DRY.items():
        if flag in command:
            pytest.skip(f"{command!r} {why}")
    argv = shlex.split(command)
    argv[0] = str(Path(sys.executable).with_name("snakemake"))
    if "-n" not in argv:
        argv.insert(1, "-n")
    env = dict(os.environ, MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"))
    res = subprocess.run(argv, cwd=ROOT, capture_output=True, text=True, timeout=600, env=env)
    assert res.returncode == 0, f"{page}: {command}\n{res.stderr[-3000:]}"
