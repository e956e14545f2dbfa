"""The results pages' and the README's numbers, made from the snapshots' own files (tools/gen_docs.py writes
them between ``<!-- generated: NAME -->`` markers), so a re-made snapshot updates every page that quotes it.

Reads only CSVs (no torch, no afa): a docs-only install can run it. Every value is written as the snapshots'
Markdown tables write it: success in % with one decimal, intervals in brackets, † where the snapshot flags
the interval (too few seeds, or degenerate), "(no CI)" where it withdrew one.
"""

from __future__ import annotations

import csv
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
POLICY = {"global": "PVR", "tl": "PVR+TL", "ss": "PVR+SS", "afa": "PVR+AFA"}
DOMAIN = {"id": "in domain", "ood": "out of domain", "all_ood": "all OOD"}


def rows(folder: str, name: str) -> list[dict[str, str]]:
    path = DOCS / folder / name
    if not path.is_file():
        raise FileNotFoundError(f"{path} is missing: re-make the snapshot docs/{folder}/ (its README says how)")
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


def pct(value: str | float, sign: bool = False) -> str:
    """A fraction as the tables write it in %: one decimal (0.8125 -> 81.2); a leading + when sign."""
    x = 100 * float(value) + 0.0  # + 0.0: no "-0.0"
    return f"{x:+.1f}" if sign else f"{x:.1f}"


def interval(row: dict[str, str], low: str = "ci_low", high: str = "ci_high", scale: float = 1.0) -> str:
    """' [lo, hi]' with the snapshot's flag (†), or ' (no CI)' where it has no interval."""
    if not row.get(low):
        return " (no CI)"
    lo, hi = (pct(float(row[k]) * scale) for k in (low, high))
    flagged = row.get("flag", "") and not row["flag"].startswith("interval withdrawn")
    return f" [{lo}, {hi}]" + ("†" if flagged else "")


def _find(table: list[dict[str, str]], **key: str) -> dict[str, str]:
    found = [r for r in table if all(r.get(k) == v for k, v in key.items())]
    if len(found) != 1:
        raise ValueError(f"{len(found)} rows match {key} (expected one): the snapshot's table changed its layout")
    return found[0]


def _pvrs(table: list[dict[str, str]]) -> list[tuple[str, str]]:
    """(name, label) of each PVR in the table's order."""
    return list(dict.fromkeys((r["pvr"], r["label"]) for r in table))


def _random_init(table: list[dict[str, str]], pvr: str) -> bool:
    return any(r["pvr"] == pvr and r["random_init"] == "True" for r in table)


def paired_table(folder: str) -> str:
    """AFA minus PVR (ID, OOD), minus SS and minus TL (OOD), per PVR, from table_success_paired.csv."""
    table = rows(folder, "table_success_paired.csv")
    cols = [("global", "id"), ("global", "ood"), ("ss", "ood"), ("tl", "ood")]
    head = "| PVR | " + " | ".join(f"AFA - {POLICY[b].removeprefix('PVR+')}, {d.upper()}" for b, d in cols) + " |"
    out = [head, "|---" * (len(cols) + 1) + "|"]
    for pvr, label in _pvrs(table):
        cells = []
        for baseline, domain in cols:
            r = _find(table, pvr=pvr, domain=domain, treated="afa", baseline=baseline)
            cells.append(pct(r["diff"], sign=True) + interval(r))
        out.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(out) + "\n"


def runs_line(folder: str) -> str:
    """How many seeds and tasks the snapshot's success table rests on."""
    table = rows(folder, "table_success.csv")
    seeds = sorted({int(r["n_runs"]) for r in table})  # n_runs: the runs (seeds) of each task
    tasks = sorted({int(r["n_tasks"]) for r in table})
    word = "task" if tasks == [1] else "tasks"
    return f"{'-'.join(map(str, seeds))} seeds per task, {'-'.join(map(str, tasks))} {word}"


def success(folder: str, pvr: str, pooling: str, domain: str) -> str:
    r = _find(rows(folder, "table_success.csv"), pvr=pvr, pooling=pooling, domain=domain)
    return pct(r["iqm"]) + interval(r)


def default_run_summary(folder: str = "default-run") -> str:
    """The default run in a few lines: success of each pre-trained PVR's policies, then the paired table."""
    table = rows(folder, "table_success.csv")
    lines = [f"Success in % (the paper's IQM per task, 95% interval over seeds; {runs_line(folder)}):", ""]
    for pvr, label in _pvrs(table):
        kind = " (a control)" if _random_init(table, pvr) else ""
        cells = "; ".join(
            f"{DOMAIN[d]}: " + ", ".join(f"{POLICY[p]} {success(folder, pvr, p, d)}" for p in POLICY)
            for d in ("id", "ood")
        )
        lines.append(f"- **{label}**{kind}: {cells}.")
    lines += ["", "Paired differences (points; the mean over seeds of the per-seed difference):", "", paired_table(folder)]
    return "\n".join(lines)


def twin_table(folder: str = "twin-run") -> str:
    """Table II's counterpart: mean score in % per method, in and out of domain, beside the paper's."""
    table = rows(folder, "table_real_world.csv")
    out = ["| method | ID | OOD | paper ID | paper OOD | n |", "|---|---|---|---|---|---|"]
    for pvr in dict.fromkeys(r["pvr"] for r in table):
        for pooling in ("global", "afa"):
            cells = []
            for domain in ("id", "ood"):
                r = _find(table, pvr=pvr, pooling=pooling, domain=domain)
                r = dict(r, flag="one seed" if r["n_seeds"] == "1" else "")
                cells.append(pct(float(r["score"]) / 100) + interval(r, scale=0.01))
            paper = [_find(table, pvr=pvr, pooling=pooling, domain=d)["paper"] for d in ("id", "ood")]
            n = _find(table, pvr=pvr, pooling=pooling, domain="id")["n_rollouts"]
            name = "PVR" if pooling == "global" else "PVR+AFA"
            out.append(f"| {name} | {cells[0]} | {cells[1]} | {paper[0]} | {paper[1]} | {n} rollouts |")
    return "\n".join(out) + "\n"


def hero(folder: str = "default-run") -> str:
    """The README's figure and the line that says what a newcomer's run should show."""
    table = rows(folder, "table_success.csv")
    pretrained = [(p, label) for p, label in _pvrs(table) if not _random_init(table, p)]
    ids = sorted({float(r["iqm"]) for r in table if r["domain"] == "id"})
    in_domain = f"{pct(ids[0])}" if len(ids) == 1 else f"{pct(ids[0])}-{pct(ids[-1])}"
    parts = []
    for pvr, label in pretrained:
        ood = ", ".join(f"{POLICY[p]} {pct(_find(table, pvr=pvr, pooling=p, domain='ood')['iqm'])}" for p in POLICY)
        parts.append(f"{label} out of domain {ood}")
    return (
        f"![Success in domain and out of domain per PVR and pooling: the default run](docs/img/fig_results.png)\n\n"
        f"*The default run's results figure (the paper's Fig. 4), from the snapshot `docs/default-run/`. Your run of "
        f"the first command should give the same bars: every policy at {in_domain}% in domain; "
        f"{'; '.join(parts)} ({runs_line(folder)}: a smoke test, not evidence).*\n"
    )


def _ood_diffs(folder: str) -> str:
    """AFA minus PVR out of domain, per PVR (the mean over pre-trained PVRs last, where the table has it)."""
    table = [r for r in rows(folder, "table_success_paired.csv")
             if r["domain"] == "ood" and r["treated"] == "afa" and r["baseline"] == "global"]  # fmt: skip
    return ", ".join(f"{r['label']} {pct(r['diff'], sign=True)}{interval(r)}" for r in table)


def _seeds(n: str) -> str:
    return "one seed" if int(n) == 1 else f"{int(n)} seeds"


def readme_results() -> str:
    """The README's results: one line per snapshot, each number from its files."""
    twin = rows("twin-run", "table_real_world.csv")

    def cell(pooling: str, domain: str, key: str = "score") -> str:
        return [r[key] for r in twin if r["pooling"] == pooling and r["domain"] == domain][0]

    twin_line = "; ".join(
        f"{name} {pct(float(cell(p, 'id')) / 100)} in domain and {pct(float(cell(p, 'ood')) / 100)} out of domain "
        f"(the paper: {cell(p, 'id', 'paper')} and {cell(p, 'ood', 'paper')})"
        for p, name in (("global", "PVR"), ("afa", "PVR+AFA"))
    )
    return (
        f"- **The default run** (`config.yaml`, {runs_line('default-run')}): AFA minus the raw feature, out of "
        f"domain, in points: {_ood_diffs('default-run')}.\n"
        f"- **The CPU study** (the first design of `config/cpu-study.yaml`, {runs_line('cpu-study')}): the same difference "
        f"{_ood_diffs('cpu-study')}.\n"
        f"- **The SO-101 twin** (Table II in closed loop, `config/so101-twin.yaml`, {_seeds(cell('afa', 'id', 'n_seeds'))}, "
        f"{cell('afa', 'id', 'n_rollouts')} rollouts a cell): {twin_line}.\n"
    )


def cpu_study_paired() -> str:
    return paired_table("cpu-study")
