"""LeRobot's own policies as baselines beside the PVR poolings: ACT and Diffusion Policy, trained by LeRobot's trainer.

Nothing of either policy is re-implemented here. ``train_baseline`` runs LeRobot's own ``lerobot-train``
(``python -m lerobot.scripts.lerobot_train``) on a dataset exported by ``afa.robots.export``
(``results/lerobot/{task}``) and keeps the checkpoint LeRobot writes (``checkpoints/last/pretrained_model``:
``config.json``, ``model.safetensors``, the processors' files) as ``results/baselines/{baseline}/{task}/seed{seed}``,
with ``afa_baseline.json`` beside it. ``load_baseline`` loads it with LeRobot's classes
(``get_policy_class(type).from_pretrained`` and ``make_pre_post_processors``), so normalisation, action chunks
and observation queues are LeRobot's.

Vision backbone. Both policies take a torchvision ResNet-18 whose ImageNet weights LeRobot downloads at run
time. Offline the backbone is trained from scratch (``pretrained_backbone_weights=None``), and every table labels
such a row as random-init, like the random-init PVR controls. Where the user has torchvision's file
(``resnet18-f37072fd.pth``, ``ResNet18_Weights.IMAGENET1K_V1``), ``backbone_weights`` points at it: it is put in
a private ``TORCH_HOME`` cache under torchvision's own name, so torchvision loads it instead of downloading.
"""

from __future__ import annotations

import json
import logging
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

__all__ = ["BASELINES", "BASELINE_PVR", "META_FILE", "RESNET18_FILE", "baseline_label", "is_baseline",
           "check_policy_args", "train_command", "train_baseline", "load_baseline"]

log = logging.getLogger(__name__)

#: Baseline name -> (LeRobot policy type, display label).
BASELINES: dict[str, tuple[str, str]] = {
    "act": ("act", "ACT (LeRobot)"),
    "diffusion": ("diffusion", "Diffusion Policy (LeRobot)"),
}
#: The ``pvr`` column of a baseline's rollouts: the policy brings its own vision backbone.
BASELINE_PVR = "lerobot"
META_FILE = "afa_baseline.json"
#: torchvision's file name of ``ResNet18_Weights.IMAGENET1K_V1`` (the hash prefix is part of the name).
RESNET18_FILE = "resnet18-f37072fd.pth"
_RESNET18_ENUM = "ResNet18_Weights.IMAGENET1K_V1"


def is_baseline(name: str) -> bool:
    return name in BASELINES


def baseline_label(name: str) -> str:
    """The display label of a baseline (e.g. "ACT (LeRobot)")."""
    return BASELINES[name][1]


def _check_name(name: str) -> str:
    if name not in BASELINES:
        raise ValueError(f"unknown LeRobot baseline {name!r}: use one of {sorted(BASELINES)} (config key 'baselines')")
    return BASELINES[name][0]


def _arg(value: Any) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (list, tuple)):
        return "[" + ",".join(_arg(v) for v in value) + "]"
    return str(value)


def check_policy_args(name: str, policy_args: dict[str, Any] | None) -> None:
    """Refuse keys that LeRobot's config class of the baseline does not have (before any training)."""
    import dataclasses

    from lerobot.policies.factory import make_policy_config

    fields = {f.name for f in dataclasses.fields(type(make_policy_config(_check_name(name))))}
    unknown = sorted(set(policy_args or {}) - fields)
    if unknown:
        raise ValueError(f"baselines.{name} has keys that LeRobot's {name} config does not: {unknown}. "
                         f"Its keys: {', '.join(sorted(fields))}")  # fmt: skip


def train_command(dataset_root: str | os.PathLike, name: str, out_dir: str | os.PathLike, *, steps: int,
                  batch_size: int, seed: int, device: str = "cpu", pretrained_backbone: bool = False,
                  policy_args: dict[str, Any] | None = None, repo_id: str | None = None) -> list[str]:  # fmt: skip
    """The ``lerobot-train`` command line of one baseline (LeRobot's trainer; no hub, no wandb, no workers)."""
    policy_type = _check_name(name)
    root = Path(dataset_root)
    cmd = [sys.executable, "-m", "lerobot.scripts.lerobot_train", f"--policy.type={policy_type}",
           f"--dataset.repo_id={repo_id or 'afa/' + root.name}", f"--dataset.root={root}",
           f"--output_dir={out_dir}", f"--steps={int(steps)}", f"--batch_size={int(batch_size)}",
           f"--seed={int(seed)}", f"--save_freq={int(steps)}", f"--log_freq={max(1, int(steps) // 20)}",
           "--num_workers=0", "--wandb.enable=false", "--policy.push_to_hub=false", f"--policy.device={device}",
           f"--policy.pretrained_backbone_weights={_RESNET18_ENUM if pretrained_backbone else 'null'}"]  # fmt: skip
    for key, value in sorted((policy_args or {}).items()):
        cmd.append(f"--policy.{key}={_arg(value)}")
    return cmd


def _torch_home(backbone_weights: str | os.PathLike, tmp: Path) -> Path:
    """A TORCH_HOME whose hub cache holds ``backbone_weights`` under torchvision's name for ResNet-18."""
    src = Path(backbone_weights)
    if not src.is_file():
        raise FileNotFoundError(f"baselines.backbone_weights: {src} is not a file. Point it at torchvision's "
                                f"{RESNET18_FILE} (ResNet18_Weights.IMAGENET1K_V1), or set it to null to train "
                                "the backbone from scratch.")  # fmt: skip
    home = tmp / "torch_home"
    (home / "hub" / "checkpoints").mkdir(parents=True)
    os.symlink(src.resolve(), home / "hub" / "checkpoints" / RESNET18_FILE)
    return home


def train_baseline(dataset_root: str | os.PathLike, name: str, out_dir: str | os.PathLike, *, steps: int,
                   batch_size: int, seed: int, task: str, device: str = "cpu",
                   backbone_weights: str | os.PathLike | None = None, policy_args: dict[str, Any] | None = None,
                   threads: int = 1, log_file: Any = None) -> dict[str, Any]:  # fmt: skip
    """Train one baseline with ``lerobot-train`` and keep its final checkpoint at ``out_dir`` (atomically).

    Returns:
        The metadata written to ``out_dir/afa_baseline.json``.

    Raises:
        FileNotFoundError: the dataset or the backbone file is missing (names the rule or key to fix).
        RuntimeError: LeRobot's trainer failed (its last output lines are in the message and the log).
    """
    root = Path(dataset_root)
    check_policy_args(name, policy_args)
    if not (root / "meta" / "info.json").is_file():
        raise FileNotFoundError(f"{root} is not a LeRobot dataset (no meta/info.json); make it with "
                                f"`snakemake --cores 1 {root}` (the lerobot_export rule)")  # fmt: skip
    out_dir = Path(out_dir)
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.", suffix=".tmp", dir=out_dir.parent))
    try:
        env = dict(os.environ, HF_HUB_OFFLINE="1", OMP_NUM_THREADS=str(threads), MKL_NUM_THREADS=str(threads),
                   TOKENIZERS_PARALLELISM="false")  # fmt: skip
        if backbone_weights is not None:
            env["TORCH_HOME"] = str(_torch_home(backbone_weights, tmp))
        cmd = train_command(root, name, tmp / "train", steps=steps, batch_size=batch_size, seed=seed, device=device,
                            pretrained_backbone=backbone_weights is not None, policy_args=policy_args)  # fmt: skip
        log.info("training %s on %s: %s", name, root, " ".join(cmd[1:]))
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        if log_file is not None:
            log_file.write(proc.stdout)
            log_file.flush()
        if proc.returncode != 0:
            tail = "\n".join(proc.stdout.strip().splitlines()[-15:])
            raise RuntimeError(f"lerobot-train failed for {name} on {root} (exit {proc.returncode}):\n{tail}")
        ckpt = tmp / "train" / "checkpoints" / "last" / "pretrained_model"
        meta = {"baseline": name, "policy_type": BASELINES[name][0], "task": task, "seed": int(seed),
                "steps": int(steps), "batch_size": int(batch_size), "dataset": str(root),
                "backbone": "imagenet" if backbone_weights is not None else "scratch",
                "backbone_weights": str(backbone_weights) if backbone_weights is not None else None,
                "random_init": backbone_weights is None, "policy_args": policy_args or {},
                "train_seconds": round(time.perf_counter() - t0, 1)}  # fmt: skip
        (ckpt / META_FILE).write_text(json.dumps(meta, indent=1, sort_keys=True))
        if out_dir.exists():
            shutil.rmtree(out_dir)
        os.replace(ckpt, out_dir)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return meta


def load_baseline(path: str | os.PathLike, device: str = "cpu") -> tuple[Any, Any, Any, dict[str, Any]]:
    """(policy, preprocessor, postprocessor, metadata) of a checkpoint written by ``train_baseline``.

    The policy is LeRobot's own class for the checkpoint's type, in eval mode on ``device``.
    """
    from lerobot.policies.factory import get_policy_class, make_pre_post_processors

    path = Path(path)
    if not (path / "config.json").is_file() or not (path / "model.safetensors").is_file():
        raise FileNotFoundError(f"{path} is not a LeRobot checkpoint (config.json, model.safetensors); make it with "
                                "the `baseline_train` rule")  # fmt: skip
    meta = json.loads((path / META_FILE).read_text()) if (path / META_FILE).is_file() else {}
    policy_type = json.loads((path / "config.json").read_text())["type"]
    policy = get_policy_class(policy_type).from_pretrained(str(path))
    policy.config.device = device
    policy = policy.to(device).eval()
    pre, post = make_pre_post_processors(policy.config, pretrained_path=str(path),
                                         preprocessor_overrides={"device_processor": {"device": device}})  # fmt: skip
    return policy, pre, post, meta
