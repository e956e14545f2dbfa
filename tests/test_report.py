"""afa.report: tables from synthetic rollout tables, checked against rliable and hand computation."""

from __future__ import annotations

import csv
import json
import subprocess

import numpy as np
import pandas as pd
import pytest

from afa import report, stats
from afa.io import display_label
from afa.io.rollouts import COLUMNS as ROLLOUT_COLUMNS

TASKS = ["button-press-wall-v3", "drawer-open-v3", "box-close-v3"]
SEEDS = [0, 1, 2]
POOLINGS = ["global", "ss", "tl", "afa"]
N_ROLL = 4


def _success_prob(pvr: str, pooling: str, task: str, domain: str) -> float:
    base = {"global": 0.5, "tl": 0.3, "ss": 0.6, "afa": 0.7}[pooling] - (0.3 if pvr == "random_vit_t16" else 0.0)
    drop = {"id": 0.0, "lighting": 0.25, "texture": 0.15}[domain] * (0.4 if pooling == "afa" else 1.0)
    return float(np.clip(base - drop + 0.05 * TASKS.index(task), 0.0, 1.0))


@pytest.fixture(scope="module")
def rollout_csvs(tmp_path_factory):
    root = tmp_path_factory.mktemp("eval")
    rng = np.random.default_rng(0)
    paths = []
    for pvr, rand in (("efficientnet_lite0", 0), ("random_vit_t16", 1)):
        for pooling in POOLINGS:
            for task in TASKS:
                for seed in SEEDS:
                    path = root / pvr / pooling / task / f"seed{seed}" / "rollouts.csv"
                    path.parent.mkdir(parents=True)
                    with open(path, "w", newline="") as f:
                        w = csv.DictWriter(f, fieldnames=list(ROLLOUT_COLUMNS))
                        w.writeheader()
                        for domain in ("id", "lighting", "texture"):
                            for i in range(N_ROLL):
                                ok = rng.random() < _success_prob(pvr, pooling, task, domain)
                                err = "" if (i or domain != "texture" or seed) else "FatalError: mj_step nan"
                                w.writerow(dict(pvr=pvr, pooling=pooling, task=task, seed=seed, domain=domain,
                                                rollout=i, success=int(ok and not err), steps=50, error=err,
                                                scene=json.dumps({"domain": domain, "index": i}),
                                                random_init=rand))  # fmt: skip
                    paths.append(path)
    return paths


@pytest.fixture(scope="module")
def tables(rollout_csvs, tmp_path_factory):
    out = tmp_path_factory.mktemp("reports")
    table = report.aggregate(
        rollout_csvs, out / "t.csv", out / "t.md", out / "pt.csv", out / "pt.md", bootstrap_reps=2000, seed=0
    )
    return out, table


def _expected_matrix(rollout_csvs, pvr, pooling, domains):
    df = pd.concat([pd.read_csv(p, keep_default_na=False) for p in rollout_csvs])
    df = df[(df.pvr == pvr) & (df.pooling == pooling) & df.domain.isin(domains)]
    m = np.zeros((len(SEEDS), len(TASKS)))
    for a, s in enumerate(SEEDS):
        for b, t in enumerate(sorted(TASKS)):
            m[a, b] = df[(df.seed == s) & (df.task == t)].success.mean()
    return m


def test_table_columns_and_values(tables, rollout_csvs):
    out, table = tables
    disk = pd.read_csv(out / "t.csv")
    assert list(disk.columns) == list(report.TABLE_COLUMNS)
    assert len(disk) == 2 * 4 * 4  # pvrs x poolings x domains
    assert set(disk.domain) == {"id", "ood", "lighting", "texture"}
    assert (disk.n_runs == 3).all() and (disk.n_tasks == 3).all()
    assert disk[disk.pvr == "random_vit_t16"].random_init.all()
    assert not disk[disk.pvr == "efficientnet_lite0"].random_init.any()
    for _, r in disk.iterrows():
        domains = report.AGG_DOMAINS[r.domain]
        m = _expected_matrix(rollout_csvs, r.pvr, r.pooling, domains)
        # IQM of the (seeds x tasks) matrix, computed independently with scipy via rliable
        from rliable import metrics

        assert r.iqm == pytest.approx(metrics.aggregate_iqm(m))
        assert r.ci_low <= r.iqm + 1e-9 and r.iqm <= r.ci_high + 1e-9


def test_ood_pools_lighting_and_texture(tables, rollout_csvs):
    _, table = tables
    m_l = _expected_matrix(rollout_csvs, "efficientnet_lite0", "afa", ["lighting"])
    m_t = _expected_matrix(rollout_csvs, "efficientnet_lite0", "afa", ["texture"])
    row = table[(table.pvr == "efficientnet_lite0") & (table.pooling == "afa") & (table.domain == "ood")].iloc[0]
    assert row.iqm == pytest.approx(stats.iqm((m_l + m_t) / 2))  # equal rollouts per domain


def test_intervals_match_rliable(tables, rollout_csvs):
    from rliable import library as rly
    from rliable import metrics

    _, table = tables
    row = table[(table.pvr == "efficientnet_lite0") & (table.pooling == "ss") & (table.domain == "id")].iloc[0]
    m = _expected_matrix(rollout_csvs, "efficientnet_lite0", "ss", ["id"])
    np.random.seed(0)  # rliable's bootstrap ignores random_state for the draws: seed the global state
    _, ci = rly.get_interval_estimates({"m": m}, lambda x: np.array([metrics.aggregate_iqm(x)]), reps=8000)
    assert row.ci_low == pytest.approx(ci["m"][0, 0], abs=0.03)
    assert row.ci_high == pytest.approx(ci["m"][1, 0], abs=0.03)


def test_aggregate_reproducible(rollout_csvs, tables, tmp_path):
    out, _ = tables
    again = report.aggregate(
        rollout_csvs, tmp_path / "t.csv", tmp_path / "t.md", tmp_path / "pt.csv", tmp_path / "pt.md", bootstrap_reps=2000, seed=0
    )
    assert (tmp_path / "t.csv").read_text() == (out / "t.csv").read_text()
    assert (tmp_path / "pt.csv").read_text() == (out / "pt.csv").read_text()
    assert len(again) == 32


def test_per_task_and_markdown(tables, rollout_csvs):
    out, _ = tables
    pt = pd.read_csv(out / "pt.csv")
    assert list(pt.columns) == list(report.PER_TASK_COLUMNS)
    r = pt[(pt.pvr == "efficientnet_lite0") & (pt.pooling == "tl") & (pt.domain == "id") & (pt.task == TASKS[0])]
    m = _expected_matrix(rollout_csvs, "efficientnet_lite0", "tl", ["id"])
    assert r["mean"].item() == pytest.approx(m[:, sorted(TASKS).index(TASKS[0])].mean())
    assert r["n_seeds"].item() == 3 and r["n_rollouts"].item() == 3 * N_ROLL
    md = (out / "t.md").read_text()
    assert "(random init)" in md and "PVR+AFA" in md and "OOD" in md
    assert "## ID" in (out / "pt.md").read_text()


def test_missing_run_is_refused(rollout_csvs, tmp_path):
    with pytest.raises(ValueError, match="missing"):
        report.aggregate(rollout_csvs[1:], *(tmp_path / n for n in ("a.csv", "a.md", "b.csv", "b.md")), bootstrap_reps=10)
    with pytest.raises(ValueError, match="duplicated"):
        report.aggregate(rollout_csvs + rollout_csvs[:1], *(tmp_path / n for n in ("a.csv", "a.md", "b.csv", "b.md")))


def test_plot_results_is_vector_pdf(tables, tmp_path):
    out, _ = tables
    pdf = tmp_path / "fig_results.pdf"
    report.plot_results(out / "t.csv", pdf)
    data = pdf.read_bytes()
    assert data.startswith(b"%PDF")
    assert b"/Subtype /Image" not in data  # vector only: no raster images inside
    assert b"/FontFile2" in data  # text kept as embedded TrueType text (pdf.fonttype 42), not outlines
    try:  # the text must be extractable (real fonts, not outlines)
        txt = subprocess.run(["pdftotext", str(pdf), "-"], capture_output=True, text=True, check=True).stdout
    except (FileNotFoundError, subprocess.CalledProcessError):
        pytest.skip("pdftotext not available")
    assert "random init" in txt and "PVR+AFA" in txt


def test_write_pvr_table(tmp_path):
    from afa.pvr import list_pvrs

    out = tmp_path / "table_pvrs.md"
    report.write_pvr_table(out, weights_dir=tmp_path)
    lines = [ln for ln in out.read_text().splitlines() if ln.startswith("| ")]
    assert len(lines) == 1 + len(list_pvrs())  # header + one row per registered PVR
    row = next(ln for ln in lines if "`random_vit_t16`" in ln)
    assert row.startswith("| ViT-Ti/16 (random init) |") and row.endswith("| random init |")
    assert "EfficientNet-Lite0" in out.read_text()


def test_labels_marked_once():
    assert report.pvr_label("random_vit_t16").count("random init") == 1
    assert display_label(report.pvr_label("random_vit_t16"), True).count("random init") == 1
    assert display_label("DINO ViT-B/16", True) == "DINO ViT-B/16 (random init)"
    assert display_label("DINO ViT-B/16", False) == "DINO ViT-B/16"


def test_pooling_labels_and_paper_order(tables):
    assert [report.pooling_label(p) for p in ("global", "tl", "ss", "afa")] == ["PVR", "PVR+TL", "PVR+SS", "PVR+AFA"]
    _, table = tables
    # the table lists each PVR's policies in the paper's order, whatever the order of the inputs
    order = list(dict.fromkeys(table[table.pvr == "efficientnet_lite0"].pooling))
    assert order == ["global", "tl", "ss", "afa"]
    md = (tables[0] / "t.md").read_text()
    rows = [ln for ln in md.splitlines() if ln.startswith("| EfficientNet")]
    assert [ln.split(" | ")[1] for ln in rows] == ["PVR", "PVR+TL", "PVR+SS", "PVR+AFA"]
