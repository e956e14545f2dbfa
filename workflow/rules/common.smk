# Configuration validation, the grid, wildcard constraints and every helper function of the workflow.
import json
import os
import re
import sys
import warnings

from afa.core.codehash import NO_POOLING, code_hash as _code_hash
from afa.core.config import ConfigError, build_configs, validate_config
from afa.core.fingerprint import machine_key
from afa.core.numerics import apply_numeric_mode
from afa.core.pooling_catalog import check_pooling_params, pooling_facts
from afa.io.manifest import load_manifest
from afa.io.manifest import weight_file as manifest_weight_file

os.environ.setdefault("MUJOCO_GL", "egl")  # headless rendering; osmesa is the fallback

try:
    with warnings.catch_warnings(record=True) as _caught:
        warnings.simplefilter("always", DeprecationWarning)
        config.update(validate_config(config))
    for _w in _caught:
        logger.warning(f"config: {_w.message}")
    CFG = build_configs(
        config
    )  # the typed stage configs, built once: a bad value fails here
    for _note in CFG.warnings:
        logger.warning(f"config: {_note}")
except ConfigError as err:
    raise WorkflowError(str(err)) from None

# The numeric mode (numerics.mode, afa.core.numerics): its variables set in this process's environment, which
# every job inherits, before any job imports torch or numpy (a cluster job's Snakemake parses this on its node).
NUMERIC_MODE = apply_numeric_mode(config["numerics"]["mode"])
logger.info(NUMERIC_MODE.summary())
for _note in NUMERIC_MODE.notes if NUMERIC_MODE.mode != "auto" else ():
    logger.warning(f"numerics: {_note}")


def _cores_given():
    """--cores N, or None where none is set (a cluster executor: workflow.cores then raises)."""
    try:
        return workflow.cores
    except Exception:
        return None


if NUMERIC_MODE.pinned and _cores_given() == 1:
    logger.warning(
        "numerics: --cores 1 gives the 2-thread PVR jobs (features) one thread, and EfficientNet's features "
        "then differ in the last bits from a run with 2 or more cores (docs/reproducibility.md)"
    )

SAM2_CHECKPOINT = config["analysis"]["sam2_checkpoint"]
MASK_SOURCE = config["analysis"]["mask_source"]
if MASK_SOURCE == "sam2" and not (SAM2_CHECKPOINT and os.path.isfile(SAM2_CHECKPOINT)):
    raise WorkflowError(
        "analysis.mask_source is 'sam2' but analysis.sam2_checkpoint "
        f"({SAM2_CHECKPOINT!r}) is not a file: put the official sam2.1_hiera_tiny.pt "
        "(facebookresearch/sam2, Apache-2.0) at resources/weights/sam2.1_hiera_tiny.pt and set "
        "analysis.sam2_checkpoint to it, or use mask_source: simulator"
    )

TASKS = config["tasks"]
PVRS = config["pvrs"]
POOLINGS = config["poolings"]
SEEDS = config["seeds"]
DOMAINS = config["evaluate"]["domains"]
N_VAL_EPISODES = config["demos"]["n_val_episodes"]
BASELINE_NAMES = config["baselines"]["policies"]


def _pooling_facts():
    """Each configured pooling's constructor arguments (checked against the constructor) and attention source.

    Read from the pooling modules' source (afa.core.pooling_catalog): parsing the workflow imports no torch.
    """

    params, sources = {}, {}
    for p in POOLINGS:
        params[p] = dict(config["pooling_params"].get(p, {}))
        try:
            pooling_facts(p)  # an unknown name lists the known ones
        except ValueError as err:
            raise WorkflowError(
                f"invalid configuration:\n  - config key 'poolings': {err}"
            ) from None
        try:
            check_pooling_params(p, params[p])
        except ValueError as err:
            raise WorkflowError(
                f"invalid configuration:\n  - config key {err}"
            ) from None
        sources[p] = pooling_facts(p).attention_source
    return params, sources


POOLING_PARAMS, ATTENTION_SOURCE = _pooling_facts()
# Poolings whose attention the analysis measures (the PVR's own CLS attention, a learned query).
ATTENTION_POOLINGS = [p for p in POOLINGS if ATTENTION_SOURCE[p] != "none"]
QUERY_POOLINGS = [p for p in POOLINGS if ATTENTION_SOURCE[p] == "query"]


# -- code-aware rerun triggers (afa.core.codehash): a `params` entry per rule, so editing the afa code a job runs
# reruns that job and its downstream; comments, formatting and docstrings rerun nothing.
def _script(name):
    return os.path.join(workflow.basedir, "workflow", "scripts", name)


def code_hash(script):
    """Hash of a rule's script and of the afa modules it imports (transitively)."""
    return _code_hash(_script(script))


_POOLING_HASHES = {}


def baseline_code_hash(script):
    """Hash of a LeRobot baseline's job: its code without any one pooling's (it builds none)."""
    return _code_hash(_script(script), pooling_module=NO_POOLING)


def pooling_code_hash(script):
    """Per-pooling hash for jobs of one pooling: its own module plus the shared code, not other poolings'."""

    def _hash(wildcards):
        key = (script, wildcards.pooling)  # once per (script, pooling), not per job
        if key not in _POOLING_HASHES:
            pooling_module = pooling_facts(wildcards.pooling).module
            _POOLING_HASHES[key] = _code_hash(
                _script(script), pooling_module=pooling_module
            )
        return _POOLING_HASHES[key]

    return _hash


wildcard_constraints:
    task="|".join(re.escape(t) for t in TASKS),
    pvr="|".join(re.escape(p) for p in PVRS),
    pooling="|".join(POOLINGS),
    seed=r"\d+",
    source="simulator|sam2",


ENV = {
    "camera": config["camera"],
    "image_size": config["image_size"],
    "shadows": config["render"]["shadows"],
    "multisample": config["render"]["multisample"],
}


def env_params(wildcards):
    return dict(ENV, task=wildcards.task)


def val_inputs(wildcards):
    """The validation demonstrations and their features, when demos.n_val_episodes > 0 (else none)."""
    if not N_VAL_EPISODES:
        return {}
    return {
        "val_features": f"results/features/{wildcards.pvr}/{wildcards.task}-val.h5",
        "val_demos": f"results/demos/{wildcards.task}-val.h5",
    }


def pooling_params(wildcards):
    return POOLING_PARAMS[wildcards.pooling]


# Settings that change no output are left out of `params`, so changing them reruns nothing: the scripts
# read them from the config (evaluate.n_envs: rollouts are seeded per (seed, domain, rollout), tested equal
# for any n_envs; train.multi_seed: every job trains one seed).
NO_RERUN = {"evaluate": ("n_envs",), "train": ("multi_seed",)}
eval_params = {
    k: v for k, v in config["evaluate"].items() if k not in NO_RERUN["evaluate"]
}
train_params = {k: v for k, v in config["train"].items() if k not in NO_RERUN["train"]}


def baseline_train_params(wildcards):
    """lerobot-train's settings of one baseline: steps, batch size, backbone file, its own policy keys."""
    b = config["baselines"]
    return dict(
        steps=b["steps"],
        batch_size=b["batch_size"],
        backbone_weights=b["backbone_weights"],
        device=b["device"],
        policy_args=dict(b.get(wildcards.baseline) or {}),
    )


# -- weights (resources/weights/manifest.yaml, read by the same torch-free parser as the loaders) ----------
WEIGHT_MANIFEST = load_manifest(
    workflow.source_path("../../resources/weights/manifest.yaml")
)


def preflight_report():
    """The preflight's report when cluster.preflight is on (the first job: demos wait for it), else none."""
    return ["results/preflight.txt"] if config["cluster"]["preflight"] else []


def weight_file(pvr):
    """Local weight file of a PVR, or None (random-init controls, weights shipped in a PyPI package)."""
    return manifest_weight_file(pvr, config["weights_dir"], WEIGHT_MANIFEST)


def weights_target():
    """Output pattern of the rule that fetches one weight file."""
    return os.path.join(config["weights_dir"], "{filename}")


def weight_inputs(wildcards):
    path = weight_file(wildcards.pvr)
    return [] if path is None else [path]


def all_weight_files():
    return [p for p in map(weight_file, PVRS) if p is not None]


def pvr_of_weight_file(wildcards):
    for name, entry in WEIGHT_MANIFEST.items():
        if entry.file == wildcards.filename:
            return name
    raise WorkflowError(
        f"{wildcards.filename} is not a weight file of resources/weights/manifest.yaml"
    )


# -- targets ----------------------------------------------------------------------------------------------
def seed_paths(pattern):
    """One path per configured seed of a per-seed pattern whose other wildcards stay open."""
    return expand(pattern, seed=SEEDS, allow_missing=True)


def all_rollouts():
    """Every policy's rollouts: each (PVR, pooling) and each LeRobot baseline, per task and seed."""
    return expand(
        "results/eval/{pvr}/{pooling}/{task}/seed{seed}/rollouts.csv",
        pvr=PVRS,
        pooling=POOLINGS,
        task=TASKS,
        seed=SEEDS,
    ) + expand(
        "results/eval/lerobot/{baseline}/{task}/seed{seed}/rollouts.csv",
        baseline=BASELINE_NAMES,
        task=TASKS,
        seed=SEEDS,
    )


def report_policies():
    """One trained policy per (PVR, pooling) for the capacity table (first task, first seed)."""
    return expand(
        "results/policies/{pvr}/{pooling}/{task}/seed{seed}/policy.pt",
        pvr=PVRS,
        pooling=POOLINGS,
        task=TASKS[:1],
        seed=SEEDS[:1],
    )


def all_metrics():
    return expand(
        "results/analysis/metrics/{pvr}/{pooling}/{task}/seed{seed}.csv",
        pvr=PVRS,
        pooling=ATTENTION_POOLINGS,
        task=TASKS,
        seed=SEEDS,
    )


def frame_features():
    return expand("results/analysis/features/{pvr}/{task}.h5", pvr=PVRS, task=TASKS)


def attention_figure_policies():
    """One policy with a learned query per (PVR, task) for the heatmap figure (none without one)."""
    return expand(
        "results/policies/{pvr}/{pooling}/{task}/seed{seed}/policy.pt",
        pvr=PVRS,
        pooling=QUERY_POOLINGS[:1],
        task=TASKS,
        seed=SEEDS[:1],
    )


def metrics_policies(wildcards):
    """The policy a metrics job reads: that of a learned query; none for the PVR's own attention."""
    if ATTENTION_SOURCE[wildcards.pooling] != "query":
        return []
    return [
        f"results/policies/{wildcards.pvr}/{wildcards.pooling}/{wildcards.task}/seed{wildcards.seed}/policy.pt"
    ]


def final_targets():
    """The default target's inputs: the reports, plus the SAM2 IoU table when a SAM2 checkpoint is configured."""
    targets = [
        "reports/fig_results.pdf",
        "reports/table_success.md",
        "reports/table_pvrs.md",
        "reports/fig_scenes.pdf",
        "reports/textures.png",
        "reports/fig_correlations.pdf",
        "reports/fig_attention.pdf",
        "results/fingerprint.json",  # the machine and numeric mode (rule fingerprint)
    ]
    if SAM2_CHECKPOINT:
        targets.append("reports/table_sam2_iou.csv")
    return targets


# ---- Real robots: LeRobot datasets (real_datasets:, docs/robots.md) ----------------------------
from afa.robots.source import RealDatasetError, parse_real_datasets

try:
    # Checks every entry against its dataset's meta/ (keys, camera, fps, episodes) before any job.
    REAL = {d.name: d for d in parse_real_datasets(config["real_datasets"])}
except RealDatasetError as err:
    raise WorkflowError(str(err)) from None
REAL_EVAL_SPLITS = ("test", "ood")


def real_split_name(name, split):
    """File name of a real dataset's split: {name} (train), {name}-test, {name}-ood."""
    return name if split == "train" else f"{name}-{split}"


def _alternatives(values):
    # an empty list must match nothing (an empty alternation would match the empty string)
    return "|".join(re.escape(v) for v in values) or r"(?!x)x"


REAL_NAME_RE = _alternatives(REAL)
REAL_SPLIT_RE = _alternatives(
    [real_split_name(n, s) for n, d in REAL.items() for s in d.splits()]
)


def real_import_params(wildcards):
    """The entry and split behind results/demos/{real_split}.h5."""
    name, _, split = wildcards.real_split.partition("-")
    return {"entry": REAL[name].to_dict(), "split": split or "train"}


def real_policy_paths(wildcards):
    return [
        f"results/policies/{wildcards.pvr}/{wildcards.pooling}/{wildcards.real}/seed{s}/policy.pt"
        for s in SEEDS
    ]


def real_offline_csvs():
    return [
        f"results/real/{pvr}/{pooling}/{name}/{split}.csv"
        for pvr in PVRS
        for pooling in POOLINGS
        for name, d in REAL.items()
        for split in REAL_EVAL_SPLITS
        if d.episodes(split)
    ]


def real_attention_inputs():
    """First-seed AFA policies, and PVR (global) ones beside them, and the held-out splits they are drawn on
    (none without afa)."""
    if "afa" not in QUERY_POOLINGS:
        return {"policies": [], "demos": [], "features": []}
    splits = [
        (n, s) for n, d in REAL.items() for s in REAL_EVAL_SPLITS if d.episodes(s)
    ]
    return {
        "policies": [
            f"results/policies/{p}/{q}/{n}/seed{SEEDS[0]}/policy.pt"
            for p in PVRS
            for n in REAL
            for q in ("global", "afa")
            if q in POOLINGS
        ],
        "demos": [f"results/demos/{real_split_name(n, s)}.h5" for n, s in splits],
        "features": [
            f"results/features/{p}/{real_split_name(n, s)}.h5"
            for p in PVRS
            for n, s in splits
        ],
    }


def real_reports():
    """Everything the `real` target builds (empty without real_datasets)."""
    if not real_offline_csvs():
        return []
    out = ["reports/table_real_offline.md", "reports/fig_real_offline.pdf"]
    if real_attention_inputs()["policies"]:
        out.append("reports/fig_attention_real.pdf")
    return out


# ---- the tabletop twins (twin:, kuka:; helpers in worlds.smk, rules in tabletop.smk) --------------
include: "worlds.smk"
