# Configuration validation, the grid, wildcard constraints and every helper function of the workflow.
import os
import re

from afa.config import ConfigError, validate_config, load_schema

os.environ.setdefault("MUJOCO_GL", "egl")  # headless rendering; osmesa is the fallback

try:
    config.update(
        validate_config(
            config, load_schema(workflow.source_path("../schemas/config.schema.yaml"))
        )
    )
except ConfigError as err:
    raise WorkflowError(str(err)) from None

SAM2_CHECKPOINT = config["analysis"]["sam2_checkpoint"]
if config["analysis"]["mask_source"] == "sam2" and not (
    SAM2_CHECKPOINT and os.path.isfile(SAM2_CHECKPOINT)
):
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


wildcard_constraints:
    task="|".join(re.escape(t) for t in TASKS),
    pvr="|".join(re.escape(p) for p in PVRS),
    pooling="|".join(POOLINGS),
    seed=r"\d+",


ENV = {
    "camera": config["camera"],
    "image_size": config["image_size"],
    "shadows": config["render"]["shadows"],
    "multisample": config["render"]["multisample"],
}


def env_params(wildcards):
    return dict(ENV, task=wildcards.task)


def _weight_manifest():
    """resources/weights/manifest.yaml: PVR name -> entry (file, url, sha256, package)."""
    import yaml

    with open(workflow.source_path("../../resources/weights/manifest.yaml")) as fh:
        return yaml.safe_load(fh) or {}


WEIGHT_MANIFEST = _weight_manifest()


def weight_file(pvr):
    """Local weight file of a PVR, or None (random-init controls, weights shipped in a PyPI package)."""
    entry = WEIGHT_MANIFEST.get(pvr)
    if entry is None or entry.get("package"):
        return None
    return f"{config['weights_dir']}/{entry['file']}"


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
        if entry.get("file") == wildcards.filename:
            return name
    raise WorkflowError(
        f"{wildcards.filename} is not a weight file of resources/weights/manifest.yaml"
    )


def policy_paths(pvr, pooling, task):
    return [f"results/policies/{pvr}/{pooling}/{task}/seed{s}/policy.pt" for s in SEEDS]


def all_rollouts():
    return expand(
        "results/eval/{pvr}/{pooling}/{task}/seed{seed}/rollouts.csv",
        pvr=PVRS,
        pooling=POOLINGS,
        task=TASKS,
        seed=SEEDS,
    )


# Poolings whose attention the analysis measures: the PVR's own (ViT CLS) attention and AFA's query.
ATTENTION_POOLINGS = [p for p in POOLINGS if p in ("pvr", "afa")]


def sam2_reports():
    """SAM2's IoU against the simulator masks, reported where a SAM2 checkpoint is configured."""
    return ["reports/table_sam2_iou.csv"] if SAM2_CHECKPOINT else []


def all_metrics():
    return expand(
        "results/analysis/metrics/{pvr}/{pooling}/{task}/seed{seed}.csv",
        pvr=PVRS,
        pooling=ATTENTION_POOLINGS,
        task=TASKS,
        seed=SEEDS,
    )


def attention_figure_policies():
    """One AFA policy per (PVR, task) for the heatmap figure (none when AFA is not configured)."""
    if "afa" not in POOLINGS:
        return []
    return expand(
        "results/policies/{pvr}/afa/{task}/seed{seed}/policy.pt",
        pvr=PVRS,
        task=TASKS,
        seed=SEEDS[:1],
    )
