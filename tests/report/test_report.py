"""afa.report.tables: tables from synthetic rollout tables, checked against rliable and hand computation."""

from __future__ import annotations

import csv
import json
import subprocess

import numpy as np
import pandas as pd
import pytest
from scipy import stats as sps

from afa.core import stats
from afa.io import display_label
from afa.io.rollouts import COLUMNS as ROLLOUT_COLUMNS
from afa.report import figures as report_figures
from afa.report import tables as report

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
        # the headline: IQM per task (scipy's trimmed mean over seeds), averaged across tasks (the paper's)
        from rliable import metrics

        assert r.iqm == approx6(np.mean([sps.trim_mean(m[:, j], 0.25) for j in range(m.shape[1])]))
        assert r.ci_low <= r.iqm + 1e-9 and r.iqm <= r.ci_high + 1e-9
        # beside it, labelled: rliable's pooled IQM of the (seeds x tasks) matrix, and the mean
        assert r.iqm_pooled == approx6(metrics.aggregate_iqm(m))
        assert r["mean"] == approx6(m.mean())


def test_ood_pools_lighting_and_texture(tables, rollout_csvs):
    _, table = tables
    m_l = _expected_matrix(rollout_csvs, "efficientnet_lite0", "afa", ["lighting"])
    m_t = _expected_matrix(rollout_csvs, "efficientnet_lite0", "afa", ["texture"])
    row = table[(table.pvr == "efficientnet_lite0") & (table.pooling == "afa") & (table.domain == "ood")].iloc[0]
    assert row.iqm == pytest.approx(stats.task_iqm((m_l + m_t) / 2))  # equal rollouts per domain
    assert row.iqm_pooled == pytest.approx(stats.iqm((m_l + m_t) / 2))


def test_intervals_match_rliable(tables, rollout_csvs):
    from rliable import library as rly
    from rliable import metrics

    _, table = tables
    row = table[(table.pvr == "efficientnet_lite0") & (table.pooling == "ss") & (table.domain == "id")].iloc[0]
    m = _expected_matrix(rollout_csvs, "efficientnet_lite0", "ss", ["id"])
    np.random.seed(0)  # rliable's bootstrap ignores random_state for the draws: seed the global state
    _, ci = rly.get_interval_estimates({"m": m}, lambda x: np.array([metrics.aggregate_iqm(x)]), reps=8000)
    assert row.pooled_low == pytest.approx(ci["m"][0, 0], abs=0.03)
    assert row.pooled_high == pytest.approx(ci["m"][1, 0], abs=0.03)
    # the paper's statistic through rliable's bootstrap: per-task trimmed means averaged across tasks
    np.random.seed(0)
    _, ci = rly.get_interval_estimates({"m": m}, lambda x: np.array([sps.trim_mean(x, 0.25, axis=0).mean()]), reps=8000)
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
    report_figures.plot_results(out / "t.csv", pdf)
    data = pdf.read_bytes()
    assert data.startswith(b"%PDF")
    assert b"/Subtype /Image" not in data  # vector only: no raster images inside
    assert b"/FontFile2" in data  # text kept as embedded TrueType text (pdf.fonttype 42), not outlines
    try:  # the text must be extractable (real fonts, not outlines)
        txt = subprocess.run(["pdftotext", str(pdf), "-"], capture_output=True, text=True, check=True).stdout
    except (FileNotFoundError, subprocess.CalledProcessError):
        pytest.skip("pdftotext not available")
    assert "random init" in txt and "PVR+AFA" in txt


def test_plot_results_note_stays_on_the_page(tables, tmp_path):
    """The note under the panels is wrapped to the figure's width: every word lies inside the page and the
    whole note is there (a one-line note ran past both edges of a one- or two-panel figure)."""
    import re

    out, _ = tables
    pdf = tmp_path / "fig_results.pdf"
    report_figures.plot_results(out / "t.csv", pdf)
    try:
        html = subprocess.run(["pdftotext", "-bbox", str(pdf), "-"], capture_output=True, text=True,
                              check=True).stdout  # fmt: skip
    except (FileNotFoundError, subprocess.CalledProcessError):
        pytest.skip("pdftotext not available")
    width = float(re.search(r'<page width="([\d.]+)"', html)[1])
    words = re.findall(r'<word xMin="([-\d.]+)" yMin="[-\d.]+" xMax="([-\d.]+)" yMax="[-\d.]+">([^<]*)</word>', html)
    assert words and all(float(a) >= 0 and float(b) <= width for a, b, _ in words), width
    text = " ".join(w for _, _, w in words)
    assert "IQM per task over" in text and "(stratified bootstrap)." in text and "textures" in text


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
    md = (tables[0] / "t.md").read_text().split("\n## ")[0]  # the success table, before the paired tables
    rows = [ln for ln in md.splitlines() if ln.startswith("| EfficientNet")]
    assert [ln.split(" | ")[1] for ln in rows] == ["PVR", "PVR+TL", "PVR+SS", "PVR+AFA"]


# --------------------------------------------------------------------------------------------------
# every domain family, the paired difference AFA - raw PVR and the averages over PVRs
# --------------------------------------------------------------------------------------------------
def approx6(v):
    """The CSVs keep 6 significant digits."""
    return pytest.approx(v, rel=1e-5, abs=1e-6)


ALL_DOMAINS = ("id", "lighting", "texture", "distractors", "camera", "combined")
WIDE_PVRS = (("efficientnet_lite0", 0), ("efficientnet_lite1", 0), ("random_vit_t16", 1))
WIDE_SEEDS = [0, 1, 2, 3]


@pytest.fixture(scope="module")
def wide(tmp_path_factory):
    """Rollouts of 3 PVRs (one random init) x global/afa x 2 tasks x 4 seeds over all six domains.

    A run's skill is shared by both poolings of a (pvr, task, seed) (the pairing the table must exploit),
    and AFA adds a fixed number of successes on top.
    """
    root = tmp_path_factory.mktemp("wide")
    rng = np.random.default_rng(1)
    n_roll, paths = 6, []
    for pvr, rand in WIDE_PVRS:
        for task in TASKS[:2]:
            for seed in WIDE_SEEDS:
                skill = rng.integers(0, n_roll - 2)  # successes of the raw policy, per domain below
                for pooling in ("global", "afa"):
                    path = root / pvr / pooling / task / f"seed{seed}" / "rollouts.csv"
                    path.parent.mkdir(parents=True)
                    with open(path, "w", newline="") as f:
                        w = csv.DictWriter(f, fieldnames=list(ROLLOUT_COLUMNS))
                        w.writeheader()
                        for k, domain in enumerate(ALL_DOMAINS):
                            n_ok = max(skill - (k > 0), 0) + (1 + (k > 0) if pooling == "afa" else 0)
                            for i in range(n_roll):
                                w.writerow(dict(pvr=pvr, pooling=pooling, task=task, seed=seed, domain=domain,
                                                rollout=i, success=int(i < n_ok), steps=50, error="",
                                                scene="{}", random_init=rand))  # fmt: skip
                    paths.append(path)
    out = tmp_path_factory.mktemp("wide_reports")
    names = ("t.csv", "t.md", "pt.csv", "pt.md")
    report.aggregate(paths, *(out / n for n in names), bootstrap_reps=4000, seed=0,
                     out_paired_csv=out / "paired.csv", out_averages_csv=out / "avg.csv")  # fmt: skip
    return paths, out


def _runs(paths, pvr, pooling, domains):
    """(seeds x tasks) success matrix straight from the CSV files (independent of afa.report.tables)."""
    df = pd.concat([pd.read_csv(p, keep_default_na=False) for p in paths])
    df = df[(df.pvr == pvr) & (df.pooling == pooling) & df.domain.isin(domains)]
    return df.groupby(["seed", "task"]).success.mean().unstack("task").sort_index(axis=1).to_numpy()


def test_a_column_per_domain_and_all_ood(wide):
    paths, out = wide
    t = pd.read_csv(out / "t.csv")
    assert set(t.domain) == {*ALL_DOMAINS, "ood", "all_ood"}
    assert report.agg_domains(["id", "lighting", "texture"]) == {k: report.AGG_DOMAINS[k] for k in ("id", "ood", "lighting", "texture")}
    row = t[(t.pvr == "efficientnet_lite0") & (t.pooling == "afa") & (t.domain == "all_ood")].iloc[0]
    m = _runs(paths, "efficientnet_lite0", "afa", ALL_DOMAINS[1:])
    assert row.iqm_pooled == approx6(stats.iqm(m)) and row.iqm == approx6(stats.task_iqm(m))
    ood = t[(t.pvr == "efficientnet_lite0") & (t.pooling == "afa") & (t.domain == "ood")].iloc[0]
    assert ood.iqm == approx6(stats.task_iqm(_runs(paths, "efficientnet_lite0", "afa", ["lighting", "texture"])))
    md = (out / "t.md").read_text()
    header = md.splitlines()[next(i for i, ln in enumerate(md.splitlines()) if ln.startswith("| PVR"))]
    assert header == "| PVR | Policy | ID | OOD | Lighting | Texture | Distractors | Camera | Combined | All OOD |"
    assert "They cover the run-to-run variation" in md and "choice of tasks" in md
    assert "MEAN over seeds (not IQM" in (out / "pt.md").read_text()
    assert "## Distractors (mean over seeds)" in (out / "pt.md").read_text()


def test_paired_difference_against_an_independent_bootstrap(wide):
    from rliable import library as rly

    paths, out = wide
    paired = pd.read_csv(out / "paired.csv")
    assert list(paired.columns) == list(report.PAIRED_COLUMNS)
    assert set(zip(paired.treated, paired.baseline)) == {("afa", "global")} and (paired.stat == "mean").all()
    for domain, parts in (("ood", ["lighting", "texture"]), ("distractors", ["distractors"]), ("id", ["id"])):
        row = paired[(paired.pvr == "efficientnet_lite0") & (paired.domain == domain)].iloc[0]
        d = _runs(paths, "efficientnet_lite0", "afa", parts) - _runs(paths, "efficientnet_lite0", "global", parts)
        assert row["diff"] == approx6(d.mean())  # the mean of the paired differences
        assert row["treated_value"] - row["baseline_value"] == approx6(d.mean())
        # rliable's stratified bootstrap of the mean of the difference matrix
        np.random.seed(0)
        _, ci = rly.get_interval_estimates({"d": d}, lambda x: np.array([np.mean(x)]), reps=8000)
        assert row.ci_low == pytest.approx(ci["d"][0, 0], abs=0.02)
        assert row.ci_high == pytest.approx(ci["d"][1, 0], abs=0.02)
        assert row.n_runs == len(WIDE_SEEDS) and row.n_tasks == 2
    # AFA adds exactly 2 successes of 6 in every OOD rollout set: the paired interval is that, with no width,
    # whatever the run-to-run spread of the skill (an unpaired interval would be wide)
    ood = paired[(paired.pvr == "efficientnet_lite0") & (paired.domain == "lighting")].iloc[0]
    assert ood["diff"] == approx6(2 / 6) and ood.ci_low == approx6(2 / 6) and ood.ci_high == approx6(2 / 6)
    raw = _runs(paths, "efficientnet_lite0", "global", ["lighting"])
    lo, hi = stats.stratified_bootstrap_ci(raw, stat=stats.mean_score, reps=2000, seed=0)
    assert hi - lo > 0.1  # the spread the pairing removes


def test_gain_ratio_and_averages_over_pretrained_pvrs(wide):
    paths, out = wide
    paired = pd.read_csv(out / "paired.csv")
    row = paired[(paired.pvr == "efficientnet_lite1") & (paired.domain == "ood")].iloc[0]
    a = _runs(paths, "efficientnet_lite1", "afa", ["lighting", "texture"])
    b = _runs(paths, "efficientnet_lite1", "global", ["lighting", "texture"])
    assert row.ratio == approx6(a.mean() / b.mean())
    assert row.ratio_low <= row.ratio <= row.ratio_high
    # the mean over pre-trained PVRs leaves the random-init control out
    mean_row = paired[(paired.pvr == report.MEAN_PVRS) & (paired.domain == "id")].iloc[0]
    diffs = [(_runs(paths, p, "afa", ["id"]) - _runs(paths, p, "global", ["id"])).mean()
             for p in ("efficientnet_lite0", "efficientnet_lite1")]  # fmt: skip
    assert mean_row["diff"] == approx6(np.mean(diffs)) and mean_row.n_pvrs == 2
    avg = pd.read_csv(out / "avg.csv")
    assert list(avg.columns) == list(report.AVERAGE_COLUMNS)
    r = avg[(avg.pooling == "global") & (avg.domain == "id")].iloc[0]
    mats = [_runs(paths, p, "global", ["id"]) for p in ("efficientnet_lite0", "efficientnet_lite1")]
    assert r["mean"] == approx6(np.mean([m.mean() for m in mats])) and r.n_pvrs == 2 and "random_vit_t16" not in r.pvrs
    # finding 3: the paper's average over PVRs is the mean of the per-PVR IQMs, the mean of means beside it
    per_pvr_iqm = [np.mean([sps.trim_mean(m[:, j], 0.25) for j in range(m.shape[1])]) for m in mats]
    assert r["iqm"] == approx6(np.mean(per_pvr_iqm))
    assert r.ci_low <= r["iqm"] <= r.ci_high and r.ci_high > r.ci_low
    assert r.mean_low <= r["mean"] <= r.mean_high
    md = (out / "t.md").read_text()
    assert "## PVR+AFA minus PVR (points): MEAN of the paired differences" in md and "Gain ratio" in md
    assert "## Averages the paper quotes: MEAN OVER PVRs OF EACH PVR'S IQM" in md
    assert "mean over PVRs of each PVR's MEAN success (%) (not the paper's statistic)" in md


def test_paired_bootstrap_keeps_the_pairing():
    rng = np.random.default_rng(0)
    base = rng.random((5, 3))
    r = stats.paired_bootstrap([base + 0.1], [base], reps=500, seed=0)
    assert r["diff"] == approx6(0.1) and r["ci_low"] == approx6(0.1) and r["ci_high"] == approx6(0.1)
    assert r["base_high"] - r["base_low"] > 0.05
    with pytest.raises(ValueError, match="shape"):
        stats.paired_bootstrap([base], [base[:4]])


def test_plot_results_draws_all_ood(wide, tmp_path):
    _, out = wide
    pdf = tmp_path / "fig.pdf"
    report_figures.plot_results(out / "t.csv", pdf)
    try:
        txt = subprocess.run(["pdftotext", str(pdf), "-"], capture_output=True, text=True, check=True).stdout
    except (FileNotFoundError, subprocess.CalledProcessError):
        pytest.skip("pdftotext not available")
    assert "All OOD" in txt


# --------------------------------------------------------------------------------------------------
# issue 20: the paper's statistics, flagged intervals, comparisons between poolings, capacity
# --------------------------------------------------------------------------------------------------
def test_headline_is_the_per_task_iqm_not_the_pooled_one(tmp_path):
    # finding 4: two tasks that always fail, one that always succeeds: the pooled IQM trims the easy task
    # away (1/6 after trimming 8 zeros and 4 ones by 3 each); the paper's IQM per task averaged is 1/3.
    paths = []
    for task, ok in zip(TASKS, (0, 0, 1)):
        for seed in range(4):
            path = tmp_path / "efficientnet_lite0" / "afa" / task / f"seed{seed}" / "rollouts.csv"
            path.parent.mkdir(parents=True)
            pd.DataFrame([dict(pvr="efficientnet_lite0", pooling="afa", task=task, seed=seed, domain="id", rollout=i,
                               success=ok, steps=5, error="", scene="{}", random_init=0) for i in range(2)],
                         columns=list(ROLLOUT_COLUMNS)).to_csv(path, index=False)  # fmt: skip
            paths.append(path)
    t = report.aggregate(paths, *(tmp_path / n for n in ("t.csv", "t.md", "pt.csv", "pt.md")), bootstrap_reps=50)
    row = t.iloc[0]
    assert row.iqm == pytest.approx(1 / 3) and row.iqm_pooled == pytest.approx(1 / 6)
    md = (tmp_path / "t.md").read_text()
    assert md.startswith("# Success rate (%): IQM per task, averaged across tasks (the paper's)")
    assert "| EfficientNet-Lite0 | PVR+AFA | 33.3 [33.3, 33.3]\u2020 |" in md  # degenerate: every seed agrees
    assert "pooled IQM over all seeds x tasks entries (rliable's; not the paper's statistic" in md


def test_few_seed_intervals_are_flagged(tables):
    # finding 2: 3 seeds per task; each interval says so instead of reading as certainty
    out, table = tables
    assert (table["flag"].str.contains("3 seeds: too few for a bootstrap interval")).all()
    md = (out / "t.md").read_text()
    assert "\u2020: the interval is degenerate" in md and "]\u2020 |" in md


def test_comparisons_between_poolings(rollout_csvs, tmp_path):
    # finding 6: SS vs AFA and TL vs AFA get the same paired bootstrap as AFA vs raw
    names = ("t.csv", "t.md", "pt.csv", "pt.md")
    report.aggregate(rollout_csvs, *(tmp_path / n for n in names), bootstrap_reps=500, out_paired_csv=tmp_path / "p.csv")
    paired = pd.read_csv(tmp_path / "p.csv", keep_default_na=False)
    assert set(zip(paired.treated, paired.baseline)) == {("afa", "global"), ("afa", "ss"), ("afa", "tl")}
    for baseline in ("ss", "tl", "global"):
        row = paired[(paired.pvr == "efficientnet_lite0") & (paired.domain == "ood") & (paired.baseline == baseline)]
        row = row.iloc[0]
        d = (_expected_matrix(rollout_csvs, "efficientnet_lite0", "afa", ["lighting", "texture"])
             - _expected_matrix(rollout_csvs, "efficientnet_lite0", baseline, ["lighting", "texture"]))  # fmt: skip
        assert row["diff"] == approx6(d.mean()) and row.ci_low <= row["diff"] <= row.ci_high
        assert row.stat == "mean" and "3 seeds" in row.flag
    md = (tmp_path / "t.md").read_text()
    assert "## PVR+AFA minus PVR+SS (points)" in md and "## PVR+AFA minus PVR+TL (points)" in md
    assert "Gain ratio PVR+AFA / PVR: ratio of MEAN success" in md


def test_capacity_table_from_checkpoints(tmp_path):
    # finding 8: the policy's input width differs by pooling; the report says by how much
    import torch

    from afa.policy import Policy, save_policy
    from afa.policy.pooling import create_pooling
    from afa.report.capacity import write_capacity_table

    paths = []
    for pooling, kw in (("global", {}), ("ss", {"keypoints": 32}), ("tl", {"num_tokens": 8}), ("afa", {})):
        torch.manual_seed(0)
        pol = Policy(create_pooling(pooling, 64, (4, 4), **kw), hidden=(16, 16, 16))
        path = tmp_path / "r" / pooling / "t" / "seed0" / "policy.pt"
        path.parent.mkdir(parents=True)
        save_policy(path, pol, {"pvr": "efficientnet_lite0", "random_init": False})
        paths.append(path)
    rows = write_capacity_table(paths, tmp_path / "cap.md", tmp_path / "cap.csv")
    by = {r["pooling"]: r for r in rows}
    assert [r["pooling"] for r in rows] == ["global", "tl", "ss", "afa"]
    assert by["global"]["out_features"] == 64 and by["afa"]["out_features"] == 64
    assert by["ss"]["out_features"] == 64  # 2 x 32 keypoints
    assert by["tl"]["out_features"] == 8 * 64
    assert by["global"]["pooling_params"] == 0
    for r in rows:  # every parameter is counted once: pooling + MLP (in -> 16 -> 16 -> 16 -> 4)
        d = r["out_features"] + 4
        mlp = d * 16 + 16 + 2 * (16 * 16 + 16) + 16 * 4 + 4
        assert r["policy_params"] == r["pooling_params"] + mlp
    md = (tmp_path / "cap.md").read_text()
    assert "| EfficientNet-Lite0 | PVR+TL | 64 | 4x4 | 512 |" in md
    assert list(pd.read_csv(tmp_path / "cap.csv").columns) == ["pvr", "label", "random_init", "pooling", "in_features",
                                                               "grid", "out_features", "pooling_params", "policy_params"]
