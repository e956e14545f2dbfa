"""No interval from <= 3 seeds in a committed study table or in the text that quotes them goes without its flag.

Scans the success tables of the MetaWorld snapshots (Markdown and CSV), the page that states their
statistics (docs/statistics.md, the CPU-study text), the README's CPU-study paragraph and the results pages
that quote the snapshots (:data:`QUOTING_PAGES`). Every snapshot here rests on <= 3 seeds per task, so every
interval in them must carry the flag mark. (The SO-101 twin's intervals are over the rollouts of one seed, a
different statement; its page is not scanned here.)
"""

from __future__ import annotations

import re
from pathlib import Path

import pandas as pd
import pytest

from afa.core.stats import FEW_SEEDS
from afa.report.common import FLAG_MARK

ROOT = Path(__file__).resolve().parents[2]
SNAPSHOTS = ("docs/cpu-study", "docs/default-run")
#: an interval: "12.3 [4.5, 67.8]", "+11.1 [2.8, 19.4]", "1.26 [1.05, 1.51]", with what follows it
INTERVAL = re.compile(r"[-+]?\d+(?:\.\d+)? \[[-+]?\d+(?:\.\d+)?, [-+]?\d+(?:\.\d+)?\](\**)(\S?)")


def unflagged(text: str) -> list[str]:
    """The intervals of ``text`` that no flag mark follows (bold markers ``**`` may sit between)."""
    return [m[0] for m in INTERVAL.finditer(text) if m[2] != FLAG_MARK]


def _seeds(md: str) -> int:
    m = re.search(r"Runs \(seeds\) per task: ([\d, ]+);", md)
    assert m, "a success table states its seeds per task"
    return max(int(v) for v in m[1].split(","))


def test_the_scan_sees_flags_and_their_absence():
    assert unflagged("| 5.6 [0.0, 16.7]† | **+11.1 [2.8, 19.4]**† | 1.26 [1.05, 1.51] |") == ["1.26 [1.05, 1.51]"]
    assert unflagged("**+11.1 [2.8, 19.4]**") == ["+11.1 [2.8, 19.4]**"]


@pytest.mark.parametrize("snapshot", SNAPSHOTS)
def test_snapshot_tables_flag_every_few_seed_interval(snapshot):
    folder = ROOT / snapshot
    md = (folder / "table_success.md").read_text()
    assert _seeds(md) <= FEW_SEEDS  # otherwise this test would have to read the seeds per row
    assert INTERVAL.search(md) and unflagged(md) == [], snapshot
    for name, lo in (("table_success.csv", "ci_low"), ("table_success_paired.csv", "ci_low"),
                     ("table_success_averages.csv", "ci_low")):  # fmt: skip
        df = pd.read_csv(folder / name, keep_default_na=False, na_values=[""])
        few = (df["n_runs"] <= FEW_SEEDS) & df[lo].notna()  # a withdrawn interval (NaN) prints no interval
        assert (df.loc[few, "flag"] != "").all(), (snapshot, name, df.loc[few & (df["flag"] == "")].index.tolist())


def _readme_cpu_study() -> str:
    text = (ROOT / "README.md").read_text()
    start = text.find("**The CPU study**")  # its line of the README's generated results (tools/gen_docs.py)
    assert start >= 0, "the README has a CPU-study line"
    section = text[start : text.index("\n", start)]
    assert INTERVAL.search(section), "the CPU-study line quotes its intervals"
    return section


def test_statistics_page_flags_every_cpu_study_interval():
    page = (ROOT / "docs" / "statistics.md").read_text()
    assert unflagged(page) == []  # its CPU-study numbers moved to docs/results/cpu-study.md (generated)


def test_readme_cpu_study_flags_every_interval():
    assert unflagged(_readme_cpu_study()) == []


#: The documentation pages that quote the MetaWorld snapshots' numbers (all from <= 3 seeds per task).
QUOTING_PAGES = ("docs/results/cpu-study.md", "docs/results/default-run.md")


@pytest.mark.parametrize("page", QUOTING_PAGES)
def test_results_pages_flag_every_interval(page):
    path = ROOT / page
    if not path.is_file():
        pytest.skip(f"{page} is not in this checkout")
    assert unflagged(path.read_text()) == [], page
