"""The SO-101 twin's diagnostic ladder: is it vision, the learner or the data that keeps cloned policies off the task?

Each rung is a cheap measurement that splits those hypotheses, written as one row of
``reports/twin_diagnostics.{md,csv}`` (rung, subject, measure, value, n), with ``twin_diagnostics.png``:

1. **fit**: the training and held-out loss curves of every (pooling, seed) (the held-out demonstrations are
   ``twin.test_demos`` extra episodes on layouts of their own), and the error per joint (in the follower's
   units) and per step index of each pooling's seed-0 policy on the held-out demonstrations.
2. **closed loop on training layouts**: the policies of seed 0 re-run, through the deploy path, on the
   layouts they were trained on (lossless frames, as recorded), beside the held-out layouts of the table.
3. **privileged and proprioception-only policies**: the same learner (the twin's training config, the
   ``global`` pooling of an MLP) given the box's true pose from the simulator instead of image features, or
   nothing but the joints; trained on a replay of the same demonstrations and rolled out without rendering.
   If the privileged policy fails, no vision can rescue the recipe: the learner or the data is short.
4. **probe**: the box's (x, y) in mm and yaw (relative to its bearing, degrees) regressed from each input the
   policy sees (the PVR's global feature, AFA's pooled output, the flattened tokens) on the frames before the
   grasp, ridge cross-validated by demonstration (:mod:`afa.core.probe`), beside a colour-centroid baseline
   (the blue pixels' centroid) and the error of predicting the mean; each error also split into the frames where the
   top camera sees at least half of the box (its simulator mask against the episode's first frame) and the rest.
5. **sensitivity to the image**: how much a policy's actions change when its image input is swapped for that
   of another demonstration at the same step, relative to how much the expert's actions differ between the
   two: near 0 the policy ignores the image (copycat on proprioception), near 1 it follows it as the expert does.
0. **grasp tolerance** (``afa.sim.so101.expert.aim_tolerance``): the expert itself aiming off the box by ``TOLERANCE_MM`` in a random
   direction and turned by ``TOLERANCE_DEG`` either way until the grasp, on held-out layouts: how far off a
   policy may be and still place the box, a bound on every other rung.

The demonstrations' layouts come from the recording (``afa_twin.json``: ``layout_rollouts``); the replay of
the expert on them is checked against the recorded joints and actions before anything is trained on it.
"""

from __future__ import annotations

import csv
import json
import logging
import os
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch

from afa.io import atomic_path
from afa.robots.twin_state import (
    Replay,
    privileged_input,
    replay_expert,
    rollout_state_policy,
    train_state_policy,
)

__all__ = ["Replay", "replay_expert", "privileged_input", "train_state_policy", "rollout_state_policy",
           "colour_centroids", "image_sensitivity", "run_ladder", "COLUMNS"]  # the state policies: afa.robots.twin_state

log = logging.getLogger("afa.robots.twin_diagnostics")
COLUMNS = ("rung", "subject", "measure", "value", "n", "note")
#: The box's colour in the top camera: blue well above red and green (``afa.sim.so101.scene``'s box).
_BLUE_MIN, _BLUE_MARGIN = 90, 40


def colour_centroids(images: np.ndarray) -> np.ndarray:
    """(N, 5) features of the blue box's pixels per frame: centroid u, v, their squares and product (0 if none)."""
    img = np.asarray(images).astype(np.int16)
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    blue = (b > _BLUE_MIN) & (b > r + _BLUE_MARGIN) & (b > g + _BLUE_MARGIN)
    h, w = blue.shape[1:]
    vv, uu = np.mgrid[0:h, 0:w]
    n = blue.sum(axis=(1, 2)).clip(min=1)
    u = (blue * uu).sum(axis=(1, 2)) / n / w
    v = (blue * vv).sum(axis=(1, 2)) / n / h
    return np.column_stack([u, v, u * u, v * v, u * v])


def image_sensitivity(policy: Any, tokens: torch.Tensor | None, global_feat: torch.Tensor, proprio: torch.Tensor,
                      actions: torch.Tensor, episode: np.ndarray, step: np.ndarray) -> dict[str, float]:
    """How far actions move when the image input of each frame is swapped for that of the next demonstration
    at the same step index (demonstrations in order, cyclically), against how far the expert's actions differ
    between the same two frames; arm joints (the first five), in the follower's units.

    Returns ``policy_change`` and ``expert_change`` (mean absolute, over frames and arm joints), their ratio,
    and ``n`` (frames that had a partner)."""
    src, dst = [], []
    for t in np.unique(step):
        idx = np.flatnonzero(step == t)
        idx = idx[np.argsort(episode[idx], kind="stable")]
        if len(idx) < 2:
            continue
        src.extend(idx.tolist())
        dst.extend(np.roll(idx, -1).tolist())
    src_t, dst_t = torch.as_tensor(src), torch.as_tensor(dst)
    with torch.no_grad():
        tok = None if tokens is None else tokens[src_t].float()
        tok_sw = None if tokens is None else tokens[dst_t].float()
        own = policy.act(tok, global_feat[src_t], proprio[src_t], deterministic=True)
        swapped = policy.act(tok_sw, global_feat[dst_t], proprio[src_t], deterministic=True)
    pc = float((swapped - own)[:, :5].abs().mean())
    ec = float((actions[dst_t] - actions[src_t])[:, :5].abs().mean())
    return {"policy_change": pc, "expert_change": ec, "ratio": pc / ec if ec > 0 else float("nan"), "n": len(src)}


# -- the ladder -------------------------------------------------------------------------------------------
def _layouts(root: Path, episodes: Sequence[int]) -> list[Any]:
    from afa.sim.so101 import DEMO_SEED, sample_layout

    stats = json.loads((root / "afa_twin.json").read_text())
    kept = stats["layout_rollouts"]
    return [sample_layout("id", DEMO_SEED, int(kept[e])) for e in episodes]


def _check_replay(rep: Replay, demos: dict[str, Any], what: str) -> float:
    if len(rep.state) != len(demos["proprio"]):
        raise ValueError(f"the expert's replay has {len(rep.state)} frames, the recorded {what} {len(demos['proprio'])}: "
                         "the expert or the scene changed since the recording; re-record (rule twin_record)")
    gap = float(max(np.abs(rep.state - demos["proprio"]).max(), np.abs(rep.action - demos["actions"]).max()))
    if gap > 1e-2:
        raise ValueError(f"the expert's replay differs from the recorded {what} by {gap:.3g} units: the expert or the "
                         "scene changed since the recording; re-record (rule twin_record)")
    return gap


def _rmse(pred: torch.Tensor, target: torch.Tensor) -> np.ndarray:
    return ((pred - target) ** 2).mean(0).sqrt().numpy()


def _pre_grasp(actions: np.ndarray, episode: np.ndarray) -> np.ndarray:
    """Frames before each episode's first closing command (the box still where the layout put it)."""
    closing = actions[:, 5] < 30.0
    keep = np.zeros(len(actions), bool)
    for e in np.unique(episode):
        idx = np.flatnonzero(episode == e)
        first = idx[closing[idx]][0] if closing[idx].any() else idx[-1] + 1
        keep[idx[idx < first]] = True
    return keep


class _Rows(list):
    """The report's rows; ``add`` appends one and logs it."""

    def add(self, rung: str, subject: str, measure: str, value: float, n: int, note: str = "") -> None:
        self.append({"rung": rung, "subject": subject, "measure": measure, "value": float(value), "n": int(n),
                     "note": note})
        log.info("%s | %s | %s = %.4g (n=%d) %s", rung, subject, measure, value, n, note)


def _rung_state(rows: _Rows, rep: Replay, rep_test: Replay, train_layouts: list, heldout: list, train_cfg: Any,
                max_steps: int, n_train_layouts: int, sim: Any) -> dict[str, Any]:
    """Rung 3: the privileged and proprioception-only policies; returns their training curves."""
    low, high = rep.action.min(0), rep.action.max(0)
    curves = {}
    for kind in ("privileged", "proprio"):
        res = train_state_policy(rep, kind, train_cfg)
        curves[kind] = res.curve
        g = privileged_input(rep_test.box) if kind == "privileged" else np.zeros((len(rep_test.box), 5), np.float32)
        with torch.no_grad():
            pred = res.policy.act(None, torch.from_numpy(g), torch.from_numpy(rep_test.state.astype(np.float32)),
                                  deterministic=True)  # fmt: skip
        err = _rmse(pred, torch.from_numpy(rep_test.action.astype(np.float32)))
        rows.add("3 state policy", kind, "held-out demos RMSE, arm joints (deg)", err[:5].mean(), len(g))
        for where, lays in (("training layouts", train_layouts[:n_train_layouts]), ("held-out layouts", heldout)):
            outs = rollout_state_policy(res.policy, kind, lays, max_steps, sim, low, high)
            rows.add("3 state policy", kind, f"closed-loop success on {where} (%)",
                     100 * np.mean([o["score"] == 1.0 for o in outs]), len(outs))
            rows.add("3 state policy", kind, f"closed-loop mean score on {where} (%)",
                     100 * np.mean([o["score"] for o in outs]), len(outs))
    return curves


def _rung_curves(rows: _Rows, policies: dict[str, Sequence[Any]]) -> dict[tuple[str, int], Any]:
    """Rung 1, the curves: final train loss, final and lowest held-out loss of every (pooling, seed)."""
    import pandas as pd

    curves = {}
    for pooling, paths in policies.items():
        for k, p in enumerate(paths):
            c = pd.read_csv(Path(p).parent / "train_curve.csv")
            curves[(pooling, k)] = c
            last, who = c.iloc[-1], f"{pooling} seed {k}"
            rows.add("1 fit", who, "final train loss (normalised MSE)", last["train_loss"], int(last["step"]))
            if np.isfinite(last["val_loss"]):
                best = c.loc[c["val_loss"].idxmin()]
                rows.add("1 fit", who, "final held-out loss", last["val_loss"], int(last["step"]))
                rows.add("1 fit", who, "lowest held-out loss", best["val_loss"], int(best["step"]),
                         f"at step {int(best['step'])}")
    return curves


def _rung_errors(rows: _Rows, policies: dict[str, Sequence[Any]], feats: Any, tfeats: Any, demos: dict, test: dict,
                 names: Sequence[str]) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """Rung 1's held-out errors (per joint, per step index) and rung 5 (sensitivity), seed 0 of each pooling;
    returns the per-step errors and each token pooling's pooled output on the training frames (for rung 4)."""
    from afa.policy import load_policy

    tok, glob = torch.from_numpy(feats.tokens), torch.from_numpy(feats.global_feat)
    ttok, tglob = torch.from_numpy(tfeats.tokens), torch.from_numpy(tfeats.global_feat)
    prop, act = torch.from_numpy(demos["proprio"]), torch.from_numpy(demos["actions"])
    tprop, tact = torch.from_numpy(test["proprio"]), torch.from_numpy(test["actions"])
    step_err: dict[str, np.ndarray] = {}
    pooled: dict[str, np.ndarray] = {}
    for pooling, paths in policies.items():
        pol, _ = load_policy(str(paths[0]))
        use_tok = pol.pooling.uses_tokens
        with torch.no_grad():
            pred = pol.act(ttok.float() if use_tok else None, tglob, tprop, deterministic=True)
            if use_tok:
                pooled[pooling] = torch.cat([pol.pooling(tok[i:i + 256].float(), glob[i:i + 256])
                                             for i in range(0, len(tok), 256)]).numpy()  # fmt: skip
        err = _rmse(pred, tact)
        for j, name in enumerate(names):
            rows.add("1 fit", f"{pooling} seed 0", f"held-out demos RMSE {name}", err[j], len(tact))
        sq, steps = ((pred - tact)[:, :5] ** 2).mean(1).numpy(), test["step"]
        step_err[pooling] = np.array([np.sqrt(sq[steps == t].mean()) for t in range(int(steps.max()) + 1)])
        s = image_sensitivity(pol, tok if use_tok else None, glob, prop, act, demos["episode"], demos["step"])
        rows.add("5 sensitivity", f"{pooling} seed 0", "action change when the image is swapped / expert's change",
                 s["ratio"], s["n"], f"policy {s['policy_change']:.2f}, expert {s['expert_change']:.2f} deg")
    return step_err, pooled


def _rung_closed_loop(rows: _Rows, policies: dict[str, Sequence[Any]], kept: list[int], train_eps: list[int],
                      ev: Any, max_steps: int, n_train_layouts: int, weights_dir: str, height: int,
                      width: int) -> None:
    """Rung 2: seed 0's policies on their own training layouts through the deploy path; the held-out rollouts
    (``ev``: the table's in-domain rollout rows)."""
    from afa.robots.deploy import PolicyRunner, run_loop
    from afa.robots.twin import make_twin
    from afa.sim.so101 import DEMO_SEED

    for pooling, paths in policies.items():
        runner = PolicyRunner.load(str(paths[0]), weights_dir=weights_dir)
        scores = []
        for e in train_eps[:n_train_layouts]:
            robot = make_twin("id", DEMO_SEED, int(kept[e]), cameras=runner.cameras, height=height, width=width)
            runner.check_robot(robot)
            run_loop(robot, runner, runner.fps, max_steps, clock=lambda: 0.0, sleep=lambda _s: None, echo=log.debug)
            scores.append(robot.result["score"])
        rows.add("2 closed loop", f"{pooling} seed 0", "success on training layouts (%)",
                 100 * np.mean([s == 1.0 for s in scores]), len(scores))
        mine = ev[ev["pooling"] == pooling]
        rows.add("2 closed loop", f"{pooling} all seeds", "success on held-out layouts (%)",
                 100 * float((mine["score"] == 1.0).mean()), len(mine), "the table's in-domain rollouts")


def _box_visible(root: Path, lerobot_eps: Sequence[int], episode: np.ndarray, step: np.ndarray) -> np.ndarray:
    """Per frame, does the top camera see at least half of the box's pixels of its episode's first frame?
    (``afa_masks.h5``'s fine masks, label 2 = box, keyed by LeRobot episode and frame.)"""
    import h5py

    with h5py.File(root / "afa_masks.h5", "r") as f:
        ep_idx, fr_idx = f["episode_index"][...], f["frame_index"][...]
        box = np.array([(f["masks_fine"][i] == 2).sum() for i in range(len(ep_idx))])
    where = {(int(e), int(t)): i for i, (e, t) in enumerate(zip(ep_idx, fr_idx, strict=True))}
    eps = np.asarray(lerobot_eps)[episode]
    return np.array([box[where[(e, t)]] >= 0.5 * max(box[where[(e, 0)]], 1) for e, t in zip(eps, step, strict=True)])


def _rung_probe(rows: _Rows, demos: dict, train_layouts: list, feats: Any, pooled: dict[str, np.ndarray],
                visible: np.ndarray | None = None) -> None:
    """Rung 4: the box's (x, y) and yaw from each input, on the frames before the grasp; with ``visible`` (a bool
    per frame) each error also over the frames where the box shows and where it does not."""
    from afa.core.probe import ridge_probe

    pre = _pre_grasp(demos["actions"], demos["episode"])
    ep = demos["episode"][pre]
    vis = visible[pre] if visible is not None else None
    lay = [train_layouts[e] for e in ep]
    target = np.array([[*(1000 * x.box_xy), np.rad2deg(x.box_yaw - x.box_angle)] for x in lay])
    inputs = {"PVR global feature": feats.global_feat[pre],
              "flattened tokens": feats.tokens[pre].reshape(int(pre.sum()), -1),
              "colour centroid": colour_centroids(demos["images"][pre]),
              **{f"{p} pooled output": z[pre] for p, z in pooled.items()}}
    n = len(target)
    rows.add("4 probe", "predict the mean", "box position error (mm)",
             np.sqrt(((target[:, :2] - target[:, :2].mean(0)) ** 2).sum(1)).mean(), n)
    rows.add("4 probe", "predict the mean", "box yaw error (deg)", np.abs(target[:, 2] - target[:, 2].mean()).mean(), n)
    n_groups = len(np.unique(ep))
    if n_groups < 3:
        rows.add("4 probe", "all inputs", "skipped", float("nan"), n_groups, "fewer than 3 training demonstrations")
        return
    for name, X in inputs.items():
        pred, lams = ridge_probe(X.astype(np.float32), target, ep, k=min(5, n_groups))
        pos = np.sqrt(((pred[:, :2] - target[:, :2]) ** 2).sum(1))
        rows.add("4 probe", name, "box position error (mm)", pos.mean(), n, f"pre-grasp frames; ridge lambda {lams}")
        for label, sel in (() if vis is None else (("box visible", vis), ("box hidden", ~vis))):
            rows.add("4 probe", name, f"box position error (mm), {label}", pos[sel].mean() if sel.any() else np.nan,
                     int(sel.sum()), "the top camera sees >= half of the box" if label == "box visible" else "")
        rows.add("4 probe", name, "box yaw error (deg)", np.abs(pred[:, 2] - target[:, 2]).mean(), n)


def run_ladder(dataset_root: str | os.PathLike, demos_path: str | os.PathLike, test_demos_path: str | os.PathLike,
               features_path: str | os.PathLike, test_features_path: str | os.PathLike,
               policies: dict[str, Sequence[str | os.PathLike]], eval_csvs: Sequence[str | os.PathLike],
               out_md: str | os.PathLike, out_csv: str | os.PathLike, out_png: str | os.PathLike, train_cfg: Any,
               max_steps: int, demo_max_steps: int, n_train_layouts: int = 10, weights_dir: str = "resources/weights",
               height: int = 224, width: int = 224, n_tolerance: int = 40) -> list[dict[str, Any]]:
    """Measure every rung (module docstring) and write the report, its CSV and its figure (each atomically).

    ``n_tolerance``: layouts per cell of the grasp tolerance rung (0 skips it).

    ``policies``: pooling -> the policy checkpoints of every seed (seed order); the first is seed 0's.
    ``eval_csvs``: the in-domain rollouts of ``twin_eval`` (the held-out closed loop).
    """
    import pandas as pd

    from afa.io import demos as demos_file
    from afa.io import features as features_file
    from afa.sim.so101 import SETTLE_STEPS, TwinSim, aim_tolerance, sample_layout

    t0 = time.perf_counter()
    root, rows = Path(dataset_root), _Rows()
    demos = demos_file.read_demos(demos_path, ("proprio", "actions", "episode", "step", "images"))
    test = demos_file.read_demos(test_demos_path, ("proprio", "actions", "episode", "step"))
    lerobot = json.loads(demos["attrs"]["lerobot"])
    train_eps = [int(e) for e in lerobot["episodes"]]
    test_eps = [int(e) for e in json.loads(test["attrs"]["lerobot"])["episodes"]]
    sim = TwinSim(height, width)
    train_layouts, test_layouts = _layouts(root, train_eps), _layouts(root, test_eps)
    rep = replay_expert(train_layouts, demo_max_steps, sim)
    gap = _check_replay(rep, demos, "training demonstrations")
    rep_test = replay_expert(test_layouts, demo_max_steps, sim)
    _check_replay(rep_test, test, "held-out demonstrations")
    ev = pd.concat([pd.read_csv(p) for p in eval_csvs])  # read once: the held-out layouts here, rung 2's success
    heldout = [sample_layout("id", int(s), r) for s in sorted(set(ev["seed"]))
               for r in range(int(ev["rollout"].max()) + 1)]  # fmt: skip
    state_curves = _rung_state(rows, rep, rep_test, train_layouts, heldout, train_cfg, max_steps, n_train_layouts, sim)
    curves = _rung_curves(rows, policies)
    feats = features_file.load_features(features_path, tokens=True, attention=False)
    tfeats = features_file.load_features(test_features_path, tokens=True, attention=False)
    step_err, pooled = _rung_errors(rows, policies, feats, tfeats, demos, test, lerobot["action_names"])
    kept = json.loads((root / "afa_twin.json").read_text())["layout_rollouts"]
    _rung_closed_loop(rows, policies, kept, train_eps, ev, max_steps, n_train_layouts, weights_dir, height,
                      width)  # fmt: skip
    _rung_probe(rows, demos, train_layouts, feats, pooled, _box_visible(root, train_eps, demos["episode"], demos["step"])
                if (root / "afa_masks.h5").is_file() else None)  # fmt: skip
    for c in aim_tolerance(n_tolerance, SETTLE_STEPS, max_steps=demo_max_steps, sim=sim) if n_tolerance else []:
        rows.add("0 grasp tolerance", f"expert {c['mm']:g} mm, {c['deg']:g} deg off", "placed (%)",
                 100 * c["placed"] / c["n"], c["n"], f"lifted {c['lifted']}; held-out layouts of seed 0")
    sim.close()
    _write(rows, out_csv, out_md, gap, time.perf_counter() - t0)
    _figure(curves, state_curves, step_err, out_png)
    return list(rows)


def _write(rows: list[dict[str, Any]], out_csv: Any, out_md: Any, gap: float, seconds: float) -> None:
    with atomic_path(out_csv) as tmp, open(tmp, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=COLUMNS)
        w.writeheader()
        w.writerows(rows)
    lines = ["# The SO-101 twin's diagnostic ladder", "",
             "Each row one measurement (`afa.robots.twin_diagnostics`; the rungs are explained there). The expert's "
             f"replay matched the recorded joints and actions to {gap:.2g} units. Made in {seconds:.0f} s.", "",
             "| rung | subject | measure | value | n | note |", "|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['rung']} | {r['subject']} | {r['measure']} | {r['value']:.3g} | {r['n']} | {r['note']} |")
    lines += ["", "Figure: `twin_diagnostics.png` (loss curves; held-out error per step index)."]
    with atomic_path(out_md) as tmp:
        Path(tmp).write_text("\n".join(lines) + "\n")


def _figure(curves: dict, state_curves: dict, step_err: dict, out_png: Any) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(9, 3.2), dpi=110)
    ax = axes[0]
    for (pooling, k), c in curves.items():
        (line,) = ax.plot(c["step"], c["train_loss"], lw=1, label=f"{pooling} s{k} train")
        if np.isfinite(c["val_loss"]).any():
            ax.plot(c["step"], c["val_loss"], lw=1, ls="--", color=line.get_color(), label=f"{pooling} s{k} held-out")
    for kind, c in state_curves.items():
        ax.plot([r["step"] for r in c], [r["train_loss"] for r in c], lw=1, color="k",
                ls=":" if kind == "proprio" else "-.", label=f"{kind} train")  # fmt: skip
    ax.set_yscale("log")
    ax.set_xlabel("step")
    ax.set_ylabel("normalised action MSE")
    ax.legend(fontsize=5, ncol=2)
    ax = axes[1]
    for pooling, e in step_err.items():
        ax.plot(np.arange(len(e)), e, label=pooling)
    ax.set_xlabel("step index in the episode")
    ax.set_ylabel("held-out RMSE, arm joints (deg)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    with atomic_path(out_png) as tmp:
        fig.savefig(tmp, format="png", metadata={"Software": None})
    plt.close(fig)
