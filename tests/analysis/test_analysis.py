"""Attention-analysis stage: metrics on cached frame features, correlations against scipy, figures, frames
from the env."""

import json

import h5py
import numpy as np
import pandas as pd
import pytest
import scipy.stats as sps

from afa.analysis.correlations import CORRELATION_COLUMNS, correlations, pvr_has_attention
from afa.analysis.figures import plot_attention, plot_correlations
from afa.analysis.masks import make_masks
from afa.analysis.metrics import attention_metrics
from afa.core import stats
from afa.io.frames import load_frames
from afa.io.metrics import COLUMNS as METRIC_COLUMNS
from afa.policy.attention import NO_ATTENTION_NOTE
from afa.pvr.features import write_features

SIZE = 112  # 14 x 8: the 14 x 14 token grid of a /16 ViT tiles it exactly
TASK = "button-press-wall-v3"
DOMAINS = ["demo", "demo", "id", "lighting", "texture", "texture"]


def write_frames(path, task=TASK, n=6):
    """A frames file in the documented layout, independent of make_analysis_frames."""
    rng = np.random.default_rng(0)
    masks = np.zeros((n, SIZE, SIZE), np.uint8)
    masks[:, 0:40, 10:50] = 1  # robot
    masks[:, 70:90, 60:100] = 2  # object
    distractors = np.zeros((n, SIZE, SIZE), bool)
    distractors[n - 1, 95:112, 0:30] = True  # the last frame shows one distractor (scene pixels)
    with h5py.File(path, "w") as f:
        f["images"] = rng.integers(0, 256, (n, SIZE, SIZE, 3), dtype=np.uint8)
        f["masks"] = masks
        f["distractors"] = distractors
        f["proprio"] = rng.normal(size=(n, 4)).astype(np.float32)
        for key, vals in (("domain", DOMAINS[:n]), ("split", ["train"] * 2 + ["eval"] * (n - 2)), ("scene", ["{}"] * n)):
            f.create_dataset(key, data=vals, dtype=h5py.string_dtype())
        f["rollout"] = np.zeros(n, np.int32)
        f["step"] = np.arange(n, dtype=np.int32)
        f["solved"] = np.zeros(n, bool)
        f["object_px"] = np.tile(np.array([[80.0, 80.0]], np.float32), (n, 1))
        f.attrs.update(task=task, camera="corner", image_size=SIZE, domains=json.dumps(sorted(set(DOMAINS))))
    return path


@pytest.fixture(scope="module")
def vit():
    from afa.pvr import create_pvr

    return create_pvr("random_vit_t16")


@pytest.fixture(scope="module")
def cnn():
    from afa.pvr import create_pvr

    return create_pvr("random_resnet50")


@pytest.fixture(scope="module")
def frames(tmp_path_factory):
    return write_frames(tmp_path_factory.mktemp("frames") / f"{TASK}.h5")


@pytest.fixture(scope="module")
def masks(frames, tmp_path_factory):
    out = tmp_path_factory.mktemp("masks") / "simulator" / f"{TASK}.h5"
    make_masks(frames, out, "simulator")
    return out


@pytest.fixture(scope="module")
def vit_features(frames, vit, tmp_path_factory):
    out = tmp_path_factory.mktemp("features") / vit.name / f"{TASK}.h5"
    return write_features(vit, frames, out, batch_size=4, progress=False, source_rule="analysis_frames")


@pytest.fixture(scope="module")
def cnn_features(frames, cnn, tmp_path_factory):
    out = tmp_path_factory.mktemp("features") / cnn.name / f"{TASK}.h5"
    return write_features(cnn, frames, out, batch_size=4, progress=False, source_rule="analysis_frames")


def _block_map(attn_tokens, grid=14, size=SIZE):
    k = size // grid
    return np.kron(attn_tokens.reshape(grid, grid), np.ones((k, k))) / (k * k)


def _save(path, policy, pvr, seed):
    from afa.policy.model import save_policy

    save_policy(path, policy, {"pvr": pvr.name, "task": TASK, "seed": seed,
                               "features_attrs": {"random_init": pvr.random_init, "weights_sha256": None}})  # fmt: skip
    return path


def test_simulator_masks_copy_the_frames_masks(frames, masks):
    from afa.io.masks import load_masks

    ms = load_masks(masks)
    fr = load_frames(frames, fields=("masks", "distractors"))
    np.testing.assert_array_equal(ms.masks, fr["masks"])
    np.testing.assert_array_equal(ms.distractors, fr["distractors"])
    assert ms.distractors.dtype == bool and ms.distractors[-1].sum() == 17 * 30
    assert ms.source == "simulator" and not ms.random_init and ms.attrs["task"] == TASK


def test_global_pooling_cls_metrics_match_a_direct_computation(tmp_path, frames, masks, vit, vit_features):
    import torch

    from afa.policy.model import Policy
    from afa.policy.pooling import create_pooling

    torch.manual_seed(0)
    pol = _save(tmp_path / "policy.pt", Policy(create_pooling("global", vit.embed_dim, vit.grid), hidden=(8,)), vit, 3)
    out = tmp_path / "m.csv"
    attention_metrics(frames, vit_features, masks, "global", pol, out)
    df = pd.read_csv(out)
    assert list(df.columns) == list(METRIC_COLUMNS)
    assert set(df["domain"]) == {"demo", "id", "lighting", "texture", "ood", "all"}
    row = df.set_index("domain").loc["all"]
    assert row["attention"] == "pvr" and row["n_frames"] == len(DOMAINS) and row["seed"] == 3
    assert row["heads"] == 3  # ViT-Ti
    assert row["mask_source"] == "simulator" and row["pooling"] == "global" and row["task"] == TASK
    # reference: attention straight from the PVR, block map by np.kron, mask sums by hand
    fr = load_frames(frames)
    with torch.inference_mode():
        # the cache holds the attention in float16: the reference is rounded the same way
        a = vit.encode(torch.from_numpy(fr["images"])).attention.half().float().numpy().mean(1)  # (N, L)
    fg = fr["masks"] > 0
    mass = [(_block_map(a[i]) * fg[i]).sum() / a[i].sum() for i in range(len(a))]
    p = a / a.sum(1, keepdims=True)
    ent = (-(p * np.log(p)).sum(1)) / np.log(196)
    assert row["mass"] == pytest.approx(np.mean(mass), rel=1e-4)
    assert row["entropy"] == pytest.approx(np.mean(ent), rel=1e-4)
    assert 0 <= row["jaccard"] <= 1
    ood = df.set_index("domain").loc["ood"]
    assert ood["n_frames"] == 3 and ood["mass"] == pytest.approx(np.mean(mass[3:]), rel=1e-4)
    # attention on the distractor pixels: only the last frame shows any, the other frames are not 0 but NaN
    dm = fr["distractors"]
    on_d = (_block_map(a[-1]) * dm[-1]).sum() / a[-1].sum()
    assert on_d > 0
    assert row["mass_distractors"] == pytest.approx(on_d, rel=1e-4)
    assert df.set_index("domain").loc["texture", "mass_distractors"] == pytest.approx(on_d, rel=1e-4)
    assert np.isnan(df.set_index("domain").loc["demo", "mass_distractors"])
    # without a policy the seed is unknown, the numbers are the same
    attention_metrics(frames, vit_features, masks, "global", None, tmp_path / "m2.csv")
    again = pd.read_csv(tmp_path / "m2.csv").set_index("domain").loc["all"]
    assert again["seed"] == -1 and again["mass"] == pytest.approx(row["mass"], rel=1e-12)


def test_cnn_global_pooling_is_skipped_with_a_note(tmp_path, frames, masks, cnn_features):
    out = tmp_path / "cnn.csv"
    attention_metrics(frames, cnn_features, masks, "global", None, out)
    df = pd.read_csv(out)
    assert list(df.columns) == list(METRIC_COLUMNS)
    assert (df["note"] == NO_ATTENTION_NOTE).all()
    assert (df["attention"] == "none").all()
    assert df[["mass", "entropy", "jaccard"]].isna().all().all()  # never zeros


def test_pooling_without_attention_gives_empty_metrics(tmp_path, frames, masks, vit_features):
    out = tmp_path / "ss.csv"
    attention_metrics(frames, vit_features, masks, "ss", None, out)
    df = pd.read_csv(out)
    assert (df["attention"] == "none").all() and df["note"].str.contains("'ss'").all()
    assert df[["mass", "entropy", "jaccard"]].isna().all().all()


def test_afa_query_attention_metrics(tmp_path, frames, masks, vit, vit_features):
    import torch

    from afa.policy.model import Policy
    from afa.policy.pooling import create_pooling

    torch.manual_seed(0)
    pol = Policy(create_pooling("afa", vit.embed_dim, vit.grid), hidden=(16, 16, 16))
    with torch.no_grad():
        pol.pooling.query.normal_(0, 3.0)  # a peaked, non-uniform attention
    path = _save(tmp_path / "policy.pt", pol, vit, 7)
    out = tmp_path / "afa.csv"
    frames_csv = tmp_path / "afa_frames.csv"
    attention_metrics(frames, vit_features, masks, "afa", path, out, out_frames_csv=frames_csv)
    df = pd.read_csv(out).set_index("domain")
    assert (df["attention"] == "query").all() and (df["seed"] == 7).all()
    assert df.loc["all", "heads"] == pol.pooling.num_heads
    fr = load_frames(frames)
    with torch.inference_mode():
        tok = vit.encode(torch.from_numpy(fr["images"])).tokens.half().float()
        a = pol.pooling.attention(tok).numpy()  # (N, heads, L)
    per_head = (-(a * np.log(a)).sum(-1) / np.log(196)).mean(0)
    np.testing.assert_allclose(json.loads(df.loc["all", "entropy_per_head"]), per_head, atol=1e-4)
    m = a.mean(1)
    ent = (-(m * np.log(m)).sum(-1) / np.log(196))
    assert df.loc["all", "entropy"] == pytest.approx(ent.mean(), rel=1e-4)
    fg = fr["masks"] > 0
    mass = [(_block_map(m[i]) * fg[i]).sum() / m[i].sum() for i in range(len(m))]
    assert df.loc["all", "mass"] == pytest.approx(np.mean(mass), rel=1e-4)
    per = pd.read_csv(frames_csv)
    assert len(per) == len(DOMAINS) and list(per["domain"]) == DOMAINS
    np.testing.assert_allclose(per["entropy"], ent, rtol=1e-4)
    with pytest.raises(ValueError, match="policy"):
        attention_metrics(frames, vit_features, masks, "afa", None, tmp_path / "x.csv")
    assert not (tmp_path / "x.csv").exists()
    with pytest.raises(ValueError, match="'afa' policy"):
        attention_metrics(frames, vit_features, masks, "global", path, tmp_path / "y.csv")


def test_policy_of_another_pvr_is_refused(tmp_path, frames, masks, cnn, vit_features):
    import torch

    from afa.policy.model import Policy
    from afa.policy.pooling import create_pooling

    torch.manual_seed(0)
    path = _save(tmp_path / "p.pt", Policy(create_pooling("global", cnn.embed_dim, cnn.grid), hidden=(8,)), cnn, 0)
    with pytest.raises(ValueError):
        attention_metrics(frames, vit_features, masks, "global", path, tmp_path / "m.csv")
    assert not (tmp_path / "m.csv").exists()


def test_features_of_other_frames_are_refused(tmp_path, masks, vit_features):
    other = write_frames(tmp_path / "other.h5", n=4)
    with pytest.raises(ValueError, match="frames"):
        attention_metrics(other, vit_features, masks, "global", None, tmp_path / "m.csv")


def _metric_rows(pvr, pooling, mass, entropy, jac, random_init=False, tasks=("t1", "t2"), cnn=False):
    source = {"global": "pvr", "afa": "query"}[pooling]
    if cnn and pooling == "global":  # a CNN's global feature has no attention: empty metrics
        source, mass, entropy, jac = "none", float("nan"), float("nan"), float("nan")
    return [{"pvr": pvr, "label": pvr.upper(), "random_init": random_init, "pooling": pooling, "task": t,
             "seed": 0, "domain": "demo", "n_frames": 4, "attention": source, "mass": mass,
             "entropy": entropy, "jaccard": jac, "note": ""} for t in tasks]


def _write_metrics(path, rows):
    pd.DataFrame(rows).reindex(columns=list(METRIC_COLUMNS)).to_csv(path, index=False)


#: The synthetic grid's PVRs: p0-p3 ViTs (CLS attention of their own), p4 and p5 CNNs (none).
CORR_VITS = {"p0": True, "p1": True, "p2": True, "p3": True, "p4": False, "p5": False, "rnd": True}


@pytest.fixture()
def corr_inputs(tmp_path):
    rng = np.random.default_rng(5)
    pvrs = [f"p{i}" for i in range(6)]
    succ = {(p, pool): float(v) for p in pvrs for pool, v in zip(("global", "afa"), rng.random(2))}
    metric_rows, success_rows = [], []
    for (p, pool), s in succ.items():
        mass = 0.2 + 0.5 * s + 0.1 * rng.random()
        # the CNNs' AFA attention tracks success in reverse: a scope that wrongly keeps them shows it
        if not CORR_VITS[p]:
            mass = 0.9 - 0.5 * s
        metric_rows += _metric_rows(p, pool, mass, 1 - mass + 0.05 * rng.random(), 0.3 * rng.random(),
                                    cnn=not CORR_VITS[p])
        success_rows.append({"pvr": p, "label": p, "random_init": False, "pooling": pool, "domain": "ood",
                             "iqm": s, "ci_low": s - 0.1, "ci_high": s + 0.1, "n_runs": 3, "n_tasks": 2})
        success_rows.append({**success_rows[-1], "domain": "id", "iqm": 0.9})
    # a random-init control with an extreme value: must stay out of the correlations
    metric_rows += _metric_rows("rnd", "afa", 0.99, 0.0, 0.9, random_init=True)
    success_rows.append({"pvr": "rnd", "label": "rnd", "random_init": True, "pooling": "afa", "domain": "ood",
                         "iqm": 0.0, "ci_low": 0, "ci_high": 0, "n_runs": 3, "n_tasks": 2})
    _write_metrics(tmp_path / "metrics.csv", metric_rows)
    pd.DataFrame(success_rows).to_csv(tmp_path / "success.csv", index=False)
    return tmp_path, succ, pd.DataFrame(metric_rows)


def test_correlations_match_scipy(corr_inputs):
    d, succ, mrows = corr_inputs
    df = correlations([d / "metrics.csv"], d / "success.csv", d / "c.csv", d / "c.md", bootstrap_reps=200, seed=0,
                      metric_domains=("demo",), has_attention=CORR_VITS)
    assert list(pd.read_csv(d / "c.csv").columns) == list(CORRELATION_COLUMNS)
    assert (d / "c.md").read_text().count("|") > 20
    assert "rnd" not in ";".join(df["pvrs"].astype(str))
    real = mrows[~mrows["random_init"]].groupby(["pvr", "pooling"])[["mass", "entropy", "jaccard"]].mean()
    # n per (scope, group): the CNNs' raw PVR has no attention; the ViT scope drops the CNNs altogether
    sizes = {("vit", "pvr"): 4, ("vit", "afa"): 4, ("vit", "pooled"): 8,
             ("all", "pvr"): 4, ("all", "afa"): 6, ("all", "pooled"): 10}  # fmt: skip
    for (scope, group), n in sizes.items():
        pools = {"pvr": ["global"], "afa": ["afa"], "pooled": ["global", "afa"]}[group]
        sub = real[real.index.get_level_values(1).isin(pools)]
        sub = sub[np.isfinite(sub["mass"])]
        if scope == "vit":
            sub = sub[[CORR_VITS[p] for p in sub.index.get_level_values(0)]]
        y = np.array([succ[k] for k in sub.index])
        for metric in ("mass", "entropy", "jaccard"):
            for method, fn in (("pearson", sps.pearsonr), ("spearman", sps.spearmanr)):
                r = df[(df.scope == scope) & (df.group == group) & (df.metric == metric) & (df.method == method)]
                r = r.iloc[0]
                ref = fn(sub[metric].to_numpy(), y)
                assert r["n"] == len(y) == n
                assert r["rho"] == pytest.approx(ref.statistic, abs=1e-10)
                # permutation p-value (exact up to 9 points; afa.core.stats checks it against scipy)
                perm = stats.permutation_test(sub[metric].to_numpy(), y, method, seed=0)
                assert r["p_method"] == perm["p_method"]
                assert r["p"] == pytest.approx(perm["p"], abs=5 * perm["p_mc_se"] + 1e-12)  # 10 points: Monte Carlo
                # the critical |rho| of the p-value's own test (Monte Carlo at 10 points: other orderings)
                mc = perm["p_method"] != "exact"
                assert r["critical"] == pytest.approx(perm["critical"], abs=0.02 if mc else 1e-12, nan_ok=True)
                if n >= 6:
                    assert r["lo"] <= r["rho"] <= r["hi"] and r["ci_method"] == stats.CORRELATION_CI_METHOD
                else:  # finding 2: no interval from 4 points
                    assert np.isnan(r["lo"]) and r["ci_method"].startswith("none: n = 4")
    # reproducible with the same seed
    again = correlations([d / "metrics.csv"], d / "success.csv", d / "c2.csv", d / "c2.md", bootstrap_reps=200,
                         seed=0, metric_domains=("demo",), has_attention=CORR_VITS)
    np.testing.assert_array_equal(again["lo"].to_numpy(), df["lo"].to_numpy())


def test_pearson_critical_is_the_permutation_tests_not_the_t_tables():
    """Issue 32: the p-values are permutation p-values, so the critical |rho| of a row is that test's. At n = 3
    the smallest exact p is 1/3: no |rho| reaches p < 0.05, where the t-table said 0.997."""
    from afa.analysis.correlations import critical_rho

    with pytest.raises(ValueError, match="depends on the data"):
        critical_rho(3, method="pearson")
    for n in (3, 4):
        r = stats.correlation(np.arange(n, dtype=float), np.arange(n, dtype=float) ** 2, "pearson")
        assert np.isnan(r["critical"]) and r["p"] >= 2 / 24


def test_few_points_are_labelled_with_the_rho_they_would_need(corr_inputs):
    d, _, _ = corr_inputs
    df = correlations([d / "metrics.csv"], d / "success.csv", d / "c.csv", d / "c.md", bootstrap_reps=50, seed=0,
                      metric_domains=("demo",), has_attention=CORR_VITS)
    defined = df[np.isfinite(df["rho"].astype(float))]
    assert (defined["n"] < 10).any() and (defined["n"] >= 10).any()
    for r in defined.itertuples():
        note = r.note if isinstance(r.note, str) else ""
        assert (f"only {r.n} points: " in note) == (r.n < 10), (r.n, note)
    md = (d / "c.md").read_text()
    assert "| pearson | 4 |" in md and "only 4 points: no |rho| reaches p < 0.05" in md  # 4! orderings: p >= 1/12
    # finding 1: Spearman at 4 points can never reach p < 0.05 (the old note gave Pearson's 0.950 for it)
    sp4 = defined[(defined.method == "spearman") & (defined.n == 4)]
    assert len(sp4) and all(n == "only 4 points: no |rho| reaches p < 0.05" for n in sp4["note"])
    assert (sp4["p"] >= 2 / 24).all()


def test_spearman_critical_is_its_own_not_pearsons():
    # finding 1: the paper's 7 ViTs; the published exact Spearman table gives 0.786, Pearson's t-test 0.754
    from afa.analysis.correlations import critical_rho

    assert critical_rho(7, method="spearman") == pytest.approx(0.786, abs=5e-4)
    assert critical_rho(7) == critical_rho(7, method="spearman")


def test_headline_rows_are_the_papers_counterparts(corr_inputs):
    d, _, _ = corr_inputs
    df = correlations([d / "metrics.csv"], d / "success.csv", d / "c.csv", d / "c.md", bootstrap_reps=50,
                      metric_domains=("demo", "id"), has_attention=CORR_VITS)
    head = df[df["headline"].fillna("") != ""]
    assert set(zip(head.scope, head.group, head.metric_domain)) == {("vit", "pooled", "demo")}
    assert set(head.metric) == {"mass", "entropy"} and len(head) == 4  # two metrics x two methods
    assert (head[head.metric == "mass"]["headline"] == "counterpart of the paper's rho = 0.81").all()
    assert "**paper** (counterpart of the paper's rho = -0.87)" in (d / "c.md").read_text()


def test_headline_correlations_exclude_the_cnns(corr_inputs):
    d, _, _ = corr_inputs
    df = correlations([d / "metrics.csv"], d / "success.csv", d / "c.csv", d / "c.md", bootstrap_reps=100,
                      metric_domains=("demo",), has_attention=CORR_VITS)
    assert df["scope"].iloc[0] == "vit"  # the paper's version comes first
    vit = df[df.scope == "vit"]
    names = ";".join(vit["pvrs"].astype(str))
    assert "p4/" not in names and "p5/" not in names and "p0/afa" in names
    assert "p4/afa" in ";".join(df[df.scope == "all"]["pvrs"].astype(str))
    # the CNNs' reversed trend pulls the all-PVR AFA correlation below the ViT-only one
    sel = (df.metric == "mass") & (df.method == "pearson") & (df.group == "afa")
    assert float(df[sel & (df.scope == "vit")]["rho"].iloc[0]) > float(df[sel & (df.scope == "all")]["rho"].iloc[0])
    md = (d / "c.md").read_text()
    assert md.index("ViT PVRs only") < md.index("All PVRs")


def test_pvr_family_comes_from_the_feature_caches(vit_features, cnn_features):
    assert pvr_has_attention([vit_features, cnn_features]) == {"random_vit_t16": True, "random_resnet50": False}


def test_a_pvr_missing_from_the_families_is_an_error(corr_inputs):
    d, _, _ = corr_inputs
    with pytest.raises(ValueError, match="p4"):
        correlations([d / "metrics.csv"], d / "success.csv", d / "c.csv", d / "c.md", bootstrap_reps=100,
                     has_attention={k: v for k, v in CORR_VITS.items() if k != "p4"})


def test_correlation_points_average_over_tasks(corr_inputs):
    from afa.analysis.correlations import correlation_points

    d, succ, mrows = corr_inputs
    pts = correlation_points([d / "metrics.csv"], d / "success.csv", "demo", "ood").set_index(["pvr", "pooling"])
    assert len(pts) == len(succ) + 1  # the control is a point; correlations() drops it
    assert pts.loc[("rnd", "afa"), "random_init"] and not pts.loc[("p0", "global"), "random_init"]
    assert (pts["n_runs"] == 2).all()
    assert pts.loc[("p1", "afa"), "success"] == pytest.approx(succ[("p1", "afa")])
    assert pts.loc[("p1", "afa"), "source"] == "query" and pts.loc[("p1", "global"), "source"] == "pvr"


def test_metric_table_with_missing_columns_is_refused(tmp_path):
    from afa.io.common import ArtifactError

    pd.DataFrame(_metric_rows("a", "global", 0.3, 0.9, 0.1)).to_csv(tmp_path / "m.csv", index=False)
    with pytest.raises(ArtifactError, match="missing columns"):
        correlations([tmp_path / "m.csv"], tmp_path / "s.csv", tmp_path / "c.csv", tmp_path / "c.md",
                     has_attention={"a": True})


def test_fewer_than_three_pvrs_give_nan_with_a_note_and_a_figure(tmp_path):
    rows = _metric_rows("a", "global", 0.3, 0.9, 0.1) + _metric_rows("a", "afa", 0.6, 0.5, 0.3)
    rows += _metric_rows("b", "global", 0.2, 0.95, 0.1) + _metric_rows("b", "afa", 0.7, 0.4, 0.4)
    _write_metrics(tmp_path / "m.csv", rows)
    pd.DataFrame([{"pvr": p, "label": p, "random_init": False, "pooling": pool, "domain": "ood", "iqm": s,
                   "ci_low": 0, "ci_high": 1, "n_runs": 1, "n_tasks": 2}
                  for p, pool, s in (("a", "global", .1), ("a", "afa", .4), ("b", "global", .2), ("b", "afa", .5))]
                 ).to_csv(tmp_path / "s.csv", index=False)
    df = correlations([tmp_path / "m.csv"], tmp_path / "s.csv", tmp_path / "c.csv", tmp_path / "c.md",
                      bootstrap_reps=50, has_attention={"a": True, "b": True})
    demo = df[(df.metric_domain == "demo") & (df.scope == "vit")]
    assert len(demo)
    assert demo[demo.group != "pooled"]["rho"].isna().all()
    assert demo[demo.group != "pooled"]["note"].str.contains("< 3").all()
    assert demo[demo.group == "pooled"]["n"].eq(4).all()  # 4 points pooled: defined
    assert demo[demo.group == "pooled"]["rho"].notna().all()
    plot_correlations(tmp_path / "c.csv", [tmp_path / "m.csv"], tmp_path / "s.csv", tmp_path / "fig.pdf",
                      has_attention={"a": True, "b": True})
    assert (tmp_path / "fig.pdf").read_bytes()[:4] == b"%PDF"


def test_plot_correlations_paper_grid(corr_inputs):
    d, _, _ = corr_inputs
    correlations([d / "metrics.csv"], d / "success.csv", d / "c.csv", d / "c.md", bootstrap_reps=50,
                 has_attention=CORR_VITS)
    plot_correlations(d / "c.csv", [d / "metrics.csv"], d / "success.csv", d / "fig.pdf", has_attention=CORR_VITS)
    assert (d / "fig.pdf").stat().st_size > 5000


def test_plot_correlations_needs_the_correlation_table(corr_inputs):
    d, _, _ = corr_inputs
    with pytest.raises(FileNotFoundError):
        plot_correlations(d / "nope.csv", [d / "metrics.csv"], d / "success.csv", d / "fig.pdf",
                          has_attention=CORR_VITS)
    assert not (d / "fig.pdf").exists()


def test_plot_attention_vit_and_cnn(tmp_path, frames, vit, vit_features, cnn_features):
    import torch

    from afa.policy.model import Policy
    from afa.policy.pooling import create_pooling

    torch.manual_seed(0)
    pol = _save(tmp_path / "afa.pt", Policy(create_pooling("afa", vit.embed_dim, vit.grid), hidden=(8,)), vit, 0)
    out = tmp_path / "att.pdf"
    plot_attention([frames], [vit_features, cnn_features], [pol], out, domains=("id", "texture"))
    assert out.read_bytes()[:4] == b"%PDF"
    # no policies: the AFA rows say so, the figure is still drawn
    out2 = tmp_path / "att2.pdf"
    plot_attention([frames], [vit_features, cnn_features], [], out2, domains=("id", "texture"))
    assert out2.read_bytes()[:4] == b"%PDF"
    with pytest.raises(ValueError, match="no frames"):
        plot_attention([frames], [vit_features], [], tmp_path / "x.pdf", task="drawer-open-v3")


def test_plot_attention_fig1_pair(tmp_path, vit):
    """The same frame without and with distractors gets its two columns of raw PVR vs AFA heatmaps."""
    import subprocess

    import torch

    from afa.analysis.figures import fig1_pair
    from afa.policy.model import Policy
    from afa.policy.pooling import create_pooling

    path = write_frames(tmp_path / f"{TASK}.h5")
    with h5py.File(path, "a") as f:  # frames 4 (id) and 5 (distractors): rollout 0, step 7
        dom = ["demo", "demo", "id", "lighting", "id", "distractors"]
        del f["domain"]
        f.create_dataset("domain", data=dom, dtype=h5py.string_dtype())
        f["step"][4:] = 7
    fr = load_frames(path)
    assert fig1_pair(fr) == (4, 5)
    assert fig1_pair({**fr, "step": np.arange(6)}) is None  # no id frame at the same step
    feats = write_features(vit, path, tmp_path / "feat.h5", batch_size=4, progress=False, source_rule="analysis_frames")
    torch.manual_seed(0)
    pol = _save(tmp_path / "afa.pt", Policy(create_pooling("afa", vit.embed_dim, vit.grid), hidden=(8,)), vit, 0)
    out = tmp_path / "att.pdf"
    plot_attention([path], [feats], [pol], out, domains=("id",))
    try:
        txt = subprocess.run(["pdftotext", str(out), "-"], capture_output=True, text=True, check=True).stdout
    except (FileNotFoundError, subprocess.CalledProcessError):
        pytest.skip("pdftotext not available")
    assert "without distractors" in txt and "with distractors" in txt and "+ AFA" in txt
    plot_attention([path], [feats], [pol], tmp_path / "no.pdf", domains=("id",), with_fig1=False)
    txt = subprocess.run(["pdftotext", str(tmp_path / "no.pdf"), "-"], capture_output=True, text=True).stdout
    assert "with distractors" not in txt


def test_make_analysis_frames_from_the_simulator(tmp_path):
    from afa.analysis.frames import make_analysis_frames
    from afa.sim.metaworld import EnvConfig

    out = tmp_path / "f.h5"
    make_analysis_frames(EnvConfig("button-press-wall-v3", image_size=64, shadows=False),
                         ["id", "lighting", "distractors"], 2, out, n_rollouts=1, max_steps=12)  # fmt: skip
    fr = load_frames(out)
    assert fr["images"].shape == (8, 64, 64, 3) and fr["masks"].shape == (8, 64, 64)
    assert list(fr["domain"]) == ["demo"] * 2 + ["id"] * 2 + ["lighting"] * 2 + ["distractors"] * 2
    # distractor pixels are stored, only where distractors are, and labelled scene in the masks
    assert fr["distractors"].dtype == bool and fr["distractors"].shape == (8, 64, 64)
    assert not fr["distractors"][:6].any() and fr["distractors"][6:].any()
    assert (fr["masks"][fr["distractors"]] == 0).all()
    # Fig. 1: the id and distractors frames of a rollout share layout and step; they differ on distractors
    from afa.analysis.figures import fig1_pair

    i, j = fig1_pair(fr)
    assert (fr["domain"][i], fr["domain"][j]) == ("id", "distractors") and fr["step"][i] == fr["step"][j]
    same = (fr["images"][i] == fr["images"][j]).all(-1)
    assert not same[fr["distractors"][j]].all() and same[~fr["distractors"][j]].mean() > 0.99
    assert list(fr["split"][:2]) == ["train", "train"] and list(fr["step"][:2]) == [0, 11]
    assert json.loads(fr["scene"][-1]) != {} and json.loads(fr["scene"][0]) == {}
    assert fr["attrs"]["n_rollouts"] == 1 and fr["attrs"]["task"] == "button-press-wall-v3"
    # the projected object of interest lands on the object's mask (or right next to it)
    for m, (x, y) in zip(fr["masks"], fr["object_px"]):
        ys, xs = np.nonzero(m == 2)
        assert np.min(np.hypot(xs - x, ys - y)) <= 2.0
    # lighting changes the image, not the layout or the masks
    assert not np.array_equal(fr["images"][2], fr["images"][4])
    np.testing.assert_array_equal(fr["masks"][2], fr["masks"][4])


def test_analysis_frames_equal_a_full_length_expert_replay(tmp_path):
    """The expert stops at the last kept frame: the frames, steps and solved flags are those of an expert
    replayed for all max_steps with a frame rendered at every step (an independent loop)."""
    from afa.analysis.frames import make_analysis_frames
    from afa.sim.metaworld import EnvConfig, VisuomotorEnv

    cfg = EnvConfig("button-press-wall-v3", image_size=48, shadows=False)
    out = tmp_path / "f.h5"
    make_analysis_frames(cfg, ["id"], 2, out, n_rollouts=1, max_steps=40)
    fr = load_frames(out)
    assert list(fr["step"]) == [0, 39, 0, 39]
    want_images, want_solved = [], []
    with VisuomotorEnv(cfg, masks=True) as env:
        for split in ("train", "eval"):
            obs, solved = env.reset(split, 0), False
            for t in range(40):
                if t in (0, 39):
                    want_images.append(obs.image)
                    want_solved.append(solved)
                obs, ok = env.step(env.expert_action())
                solved = solved or ok
    np.testing.assert_array_equal(fr["images"], np.stack(want_images))
    assert list(fr["solved"]) == want_solved


def test_rerender_table_drops_the_t_table_critical_of_few_points(tmp_path):
    """A committed table's Pearson rows of 3 points said 'needs |rho| >= 0.997'; the exact test can't reach it."""
    from afa.analysis.correlations import CORRELATION_COLUMNS, rerender_table

    row = dict.fromkeys(CORRELATION_COLUMNS, "") | {"scope": "vit", "group": "afa", "metric": "mass",
                                                     "metric_domain": "demo", "method": "pearson", "n": 3, "rho": 0.75,
                                                     "p": 0.5, "critical": 0.997,
                                                     "note": "only 3 points: p < 0.05 needs |rho| >= 0.997"}  # fmt: skip
    csv_path, md = tmp_path / "c.csv", tmp_path / "c.md"
    pd.DataFrame([row]).to_csv(csv_path, index=False)
    out = rerender_table(csv_path, md)
    assert np.isnan(out["critical"].iloc[0]) and out["note"].iloc[0] == "only 3 points: no |rho| reaches p < 0.05"
    assert "0.997" not in md.read_text() and "0.997" not in csv_path.read_text()
    pd.DataFrame([row | {"n": 6}]).to_csv(csv_path, index=False)
    with pytest.raises(ValueError, match="needs the points"):
        rerender_table(csv_path, md)
