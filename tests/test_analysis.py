"""Attention-analysis stage: metrics on frames, correlations against scipy, figures, frames from the env."""

import json

import h5py
import numpy as np
import pandas as pd
import pytest
import scipy.stats as sps

from afa.analysis import (
    METRIC_COLUMNS,
    NO_ATTENTION_NOTE,
    attention_metrics,
    correlations,
    load_frames,
)
from afa.analysis_figures import plot_attention, plot_correlations

SIZE = 112  # 14 x 8: the 14 x 14 token grid of a /16 ViT tiles it exactly
DOMAINS = ["demo", "demo", "id", "lighting", "texture", "texture"]


def write_frames(path, task="button-press-wall-v3", n=6):
    """A frames file in the documented layout, independent of make_analysis_frames."""
    rng = np.random.default_rng(0)
    masks = np.zeros((n, SIZE, SIZE), np.uint8)
    masks[:, 0:40, 10:50] = 1  # robot
    masks[:, 70:90, 60:100] = 2  # object
    with h5py.File(path, "w") as f:
        f["images"] = rng.integers(0, 256, (n, SIZE, SIZE, 3), dtype=np.uint8)
        f["masks"] = masks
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
def frames(tmp_path_factory):
    return write_frames(tmp_path_factory.mktemp("frames") / "button-press-wall-v3.h5")


def _block_map(attn_tokens, grid=14, size=SIZE):
    k = size // grid
    return np.kron(attn_tokens.reshape(grid, grid), np.ones((k, k))) / (k * k)


def test_pvr_cls_metrics_match_a_direct_computation(tmp_path, frames, vit):
    import torch

    out = tmp_path / "m.csv"
    attention_metrics(frames, vit, "pvr", None, out, seed=3)
    df = pd.read_csv(out)
    assert list(df.columns) == list(METRIC_COLUMNS)
    assert set(df["domain"]) == {"demo", "id", "lighting", "texture", "ood", "all"}
    row = df.set_index("domain").loc["all"]
    assert row["attention"] == "pvr_cls" and row["n_frames"] == len(DOMAINS) and row["seed"] == 3
    assert row["heads"] == 3  # ViT-Ti
    # reference: attention straight from the PVR, block map by np.kron, mask sums by hand
    fr = load_frames(frames)
    with torch.inference_mode():
        a = vit.encode(torch.from_numpy(fr["images"])).attention.float().numpy().mean(1)  # (N, L)
    fg = fr["masks"] > 0
    mass = [(_block_map(a[i]) * fg[i]).sum() / a[i].sum() for i in range(len(a))]
    p = a / a.sum(1, keepdims=True)
    ent = (-(p * np.log(p)).sum(1)) / np.log(196)
    assert row["mass"] == pytest.approx(np.mean(mass), rel=1e-4)
    assert row["entropy"] == pytest.approx(np.mean(ent), rel=1e-4)
    assert 0 <= row["jaccard"] <= 1
    ood = df.set_index("domain").loc["ood"]
    assert ood["n_frames"] == 3 and ood["mass"] == pytest.approx(np.mean(mass[3:]), rel=1e-4)


def test_cnn_raw_pvr_is_skipped_with_a_note(tmp_path, frames):
    from afa.pvr import create_pvr

    out = tmp_path / "cnn.csv"
    attention_metrics(frames, create_pvr("random_resnet50"), "pvr", None, out)
    df = pd.read_csv(out)
    assert (df["note"] == NO_ATTENTION_NOTE).all()
    assert (df["attention"] == "none").all()
    assert df[["mass", "entropy", "jaccard"]].isna().all().all()  # never zeros


def test_afa_query_attention_metrics(tmp_path, frames, vit):
    import torch

    from afa.policy import Policy, save_policy
    from afa.pooling import create_pooling

    torch.manual_seed(0)
    pol = Policy(create_pooling("afa", vit.embed_dim, vit.grid), hidden=(16, 16, 16))
    with torch.no_grad():
        pol.pooling.query.normal_(0, 3.0)  # a peaked, non-uniform attention
    path = tmp_path / "policy.pt"
    save_policy(path, pol, {"pvr": "random_vit_t16", "task": "button-press-wall-v3", "seed": 7,
                            "features_attrs": {"random_init": True, "weights_sha256": None}})
    out = tmp_path / "afa.csv"
    attention_metrics(frames, vit, "afa", path, out)
    df = pd.read_csv(out).set_index("domain")
    assert (df["attention"] == "afa_query").all() and (df["seed"] == 7).all()
    assert df.loc["all", "heads"] == pol.pooling.num_heads
    fr = load_frames(frames)
    with torch.inference_mode():
        tok = vit.encode(torch.from_numpy(fr["images"])).tokens.half().float()
        a = pol.pooling.attention(tok).numpy()  # (N, heads, L)
    per_head = (-(a * np.log(a)).sum(-1) / np.log(196)).mean(0)
    np.testing.assert_allclose(json.loads(df.loc["all", "entropy_per_head"]), per_head, atol=1e-4)
    m = a.mean(1)
    ent = (-(m * np.log(m)).sum(-1) / np.log(196)).mean()
    assert df.loc["all", "entropy"] == pytest.approx(ent, rel=1e-4)
    with pytest.raises(ValueError, match="policy"):
        attention_metrics(frames, vit, "afa", None, tmp_path / "x.csv")


def _metric_rows(pvr, pooling, mass, entropy, jac, random_init=False, tasks=("t1", "t2")):
    return [{"pvr": pvr, "label": pvr.upper(), "random_init": random_init, "pooling": pooling, "task": t,
             "seed": 0, "domain": "demo", "n_frames": 4, "attention": "afa_query", "mass": mass,
             "entropy": entropy, "jaccard": jac, "note": ""} for t in tasks]


@pytest.fixture()
def corr_inputs(tmp_path):
    rng = np.random.default_rng(5)
    pvrs = [f"p{i}" for i in range(6)]
    succ = {(p, pool): float(v) for p in pvrs for pool, v in zip(("pvr", "afa"), rng.random(2))}
    metric_rows, success_rows = [], []
    for (p, pool), s in succ.items():
        mass = 0.2 + 0.5 * s + 0.1 * rng.random()
        metric_rows += _metric_rows(p, pool, mass, 1 - mass + 0.05 * rng.random(), 0.3 * rng.random())
        success_rows.append({"pvr": p, "label": p, "random_init": False, "pooling": pool, "domain": "ood",
                             "iqm": s, "ci_low": s - 0.1, "ci_high": s + 0.1, "n_runs": 3, "n_tasks": 2})
        success_rows.append({**success_rows[-1], "domain": "id", "iqm": 0.9})
    # a random-init control with an extreme value: must stay out of the correlations
    metric_rows += _metric_rows("rnd", "afa", 0.99, 0.0, 0.9, random_init=True)
    success_rows.append({"pvr": "rnd", "label": "rnd", "random_init": True, "pooling": "afa", "domain": "ood",
                         "iqm": 0.0, "ci_low": 0, "ci_high": 0, "n_runs": 3, "n_tasks": 2})
    pd.DataFrame(metric_rows).to_csv(tmp_path / "metrics.csv", index=False)
    pd.DataFrame(success_rows).to_csv(tmp_path / "success.csv", index=False)
    return tmp_path, succ, pd.DataFrame(metric_rows)


def test_correlations_match_scipy(corr_inputs):
    d, succ, mrows = corr_inputs
    df = correlations([d / "metrics.csv"], d / "success.csv", d / "c.csv", d / "c.md", reps=200, seed=0,
                      metric_domains=("demo",))
    assert (d / "c.md").read_text().count("|") > 20
    real = mrows[~mrows["random_init"]].groupby(["pvr", "pooling"])[["mass", "entropy", "jaccard"]].mean()
    for group, pools in (("pvr", ["pvr"]), ("afa", ["afa"]), ("pooled", ["pvr", "afa"])):
        sub = real[real.index.get_level_values(1).isin(pools)]
        y = np.array([succ[k] for k in sub.index])
        for metric in ("mass", "entropy", "jaccard"):
            for method, fn in (("pearson", sps.pearsonr), ("spearman", sps.spearmanr)):
                r = df[(df.group == group) & (df.metric == metric) & (df.method == method)].iloc[0]
                ref = fn(sub[metric].to_numpy(), y)
                assert r["n"] == len(y) == (12 if group == "pooled" else 6)
                assert r["rho"] == pytest.approx(ref.statistic, abs=1e-10)
                assert r["p"] == pytest.approx(ref.pvalue, rel=1e-6)
                assert r["lo"] <= r["rho"] <= r["hi"]
    # reproducible with the same seed
    again = correlations([d / "metrics.csv"], d / "success.csv", d / "c2.csv", d / "c2.md", reps=200, seed=0,
                         metric_domains=("demo",))
    np.testing.assert_array_equal(again["lo"].to_numpy(), df["lo"].to_numpy())


def test_fewer_than_three_pvrs_give_nan_with_a_note_and_a_figure(tmp_path):
    rows = _metric_rows("a", "pvr", 0.3, 0.9, 0.1) + _metric_rows("a", "afa", 0.6, 0.5, 0.3)
    rows += _metric_rows("b", "pvr", 0.2, 0.95, 0.1) + _metric_rows("b", "afa", 0.7, 0.4, 0.4)
    pd.DataFrame(rows).to_csv(tmp_path / "m.csv", index=False)
    pd.DataFrame([{"pvr": p, "label": p, "random_init": False, "pooling": pool, "domain": "ood", "iqm": s,
                   "ci_low": 0, "ci_high": 1, "n_runs": 1, "n_tasks": 2}
                  for p, pool, s in (("a", "pvr", .1), ("a", "afa", .4), ("b", "pvr", .2), ("b", "afa", .5))]
                 ).to_csv(tmp_path / "s.csv", index=False)
    df = correlations([tmp_path / "m.csv"], tmp_path / "s.csv", tmp_path / "c.csv", tmp_path / "c.md", reps=50)
    demo = df[df.metric_domain == "demo"]
    assert demo[demo.group != "pooled"]["rho"].isna().all()
    assert demo[demo.group != "pooled"]["note"].str.contains("< 3").all()
    assert demo[demo.group == "pooled"]["n"].eq(4).all()  # 4 points pooled: defined
    plot_correlations(tmp_path / "c.csv", [tmp_path / "m.csv"], tmp_path / "s.csv", tmp_path / "fig.pdf")
    assert (tmp_path / "fig.pdf").read_bytes()[:4] == b"%PDF"


def test_plot_correlations_paper_grid(corr_inputs):
    d, _, _ = corr_inputs
    correlations([d / "metrics.csv"], d / "success.csv", d / "c.csv", d / "c.md", reps=50)
    plot_correlations(d / "c.csv", [d / "metrics.csv"], d / "success.csv", d / "fig.pdf")
    assert (d / "fig.pdf").stat().st_size > 5000


def test_plot_attention_vit_and_cnn(tmp_path, frames, vit):
    from afa.pvr import create_pvr

    out = tmp_path / "att.pdf"
    plot_attention([frames], [], [vit, create_pvr("random_resnet50")], out, domains=("id", "texture"))
    assert out.read_bytes()[:4] == b"%PDF"


def test_make_analysis_frames_from_the_simulator(tmp_path):
    from afa.analysis import make_analysis_frames
    from afa.envs import EnvConfig

    out = tmp_path / "f.h5"
    make_analysis_frames(EnvConfig("button-press-wall-v3", image_size=64, shadows=False), ["id", "lighting"], 2,
                         out, rollouts_per_domain=1, max_steps=12)
    fr = load_frames(out)
    assert fr["images"].shape == (6, 64, 64, 3) and fr["masks"].shape == (6, 64, 64)
    assert list(fr["domain"]) == ["demo"] * 2 + ["id"] * 2 + ["lighting"] * 2
    assert list(fr["split"][:2]) == ["train", "train"] and list(fr["step"][:2]) == [0, 11]
    assert json.loads(fr["scene"][-1]) != {} and json.loads(fr["scene"][0]) == {}
    # the projected object of interest lands on the object's mask (or right next to it)
    for m, (x, y) in zip(fr["masks"], fr["object_px"]):
        ys, xs = np.nonzero(m == 2)
        assert np.min(np.hypot(xs - x, ys - y)) <= 2.0
    # lighting changes the image, not the layout or the masks
    assert not np.array_equal(fr["images"][2], fr["images"][4])
    np.testing.assert_array_equal(fr["masks"][2], fr["masks"][4])
