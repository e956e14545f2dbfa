"""The preflight's checks: each returns a Check whose failure names the fix."""

from __future__ import annotations

import importlib.metadata as md
import os
import re
import shutil
import sys
from dataclasses import dataclass
from pathlib import Path

from afa.doctor.sizes import project_sizes

__all__ = ["Check", "run_checks", "check_stack", "check_gl", "check_cuda", "check_weights", "check_disk",
           "check_memory"]  # fmt: skip

ROOT = Path(__file__).resolve().parents[2]
GB = 1e9


@dataclass(frozen=True)
class Check:
    name: str
    ok: bool
    detail: str
    fix: str = ""

    def line(self) -> str:
        head = f"[{'ok' if self.ok else 'FAIL'}] {self.name}: {self.detail}"
        return head if self.ok else f"{head}\n       fix: {self.fix}"


def _pins(path: Path = ROOT / "tools" / "requirements.txt") -> dict[str, str]:
    pins = {}
    for line in path.read_text().splitlines() if path.is_file() else []:
        m = re.match(r"^([A-Za-z0-9_.\-]+)(?:\[[^\]]*\])?==([^\s#;]+)", line.strip())
        if m:
            pins[m.group(1)] = m.group(2)
    return pins


def check_stack() -> Check:
    """Python >= 3.12 and every ``==`` pin of tools/requirements.txt installed at its version."""
    fix = "bash tools/install.sh (installs the pinned stack into .venv) and run with .venv/bin/python"
    wrong = []
    for name, want in _pins().items():
        try:
            have = md.version(name)
        except md.PackageNotFoundError:
            have = "missing"
        if have != want:
            wrong.append(f"{name} {have} (pinned {want})")
    if wrong:
        return Check("python stack", False, "; ".join(wrong), fix)
    import torch

    return Check("python stack", True, f"Python {sys.version.split()[0]}, torch {torch.__version__}, "
                 f"mujoco {md.version('mujoco')}, metaworld {md.version('metaworld')}, {len(_pins())} pins")  # fmt: skip


def check_gl(cfg: dict) -> Check:
    """The GL backend and its EGL device, and one frame rendered in the config's first task."""
    from afa.sim import EGL_SOURCE_VAR, ensure_gl_backend, preload_torchvision

    try:
        backend = ensure_gl_backend()
        from afa.sim.metaworld import EnvConfig, VisuomotorEnv

        preload_torchvision()
        env = VisuomotorEnv(EnvConfig(task=cfg["tasks"][0], image_size=64))
        image = env.reset("train", 0).image
        env.close()
    except Exception as e:  # GLBackendError carries its own fix; anything else is reported as is
        msg = str(e)
        fix = msg.split("\n", 1)[1] if "\n" in msg else "see the error above"
        return Check("GL + frame", False, msg.split("\n", 1)[0], fix.replace("\n", "\n            "))
    device = os.environ.get("MUJOCO_EGL_DEVICE_ID")
    where = f", EGL device {device} ({os.environ.get(EGL_SOURCE_VAR, 'set by the user')})" if device else ""
    if float(image.std()) == 0.0:
        return Check("GL + frame", False, f"MUJOCO_GL={backend}{where}: the frame is one flat colour",
                     "the GL driver renders nothing: try MUJOCO_GL=osmesa, or check the GPU's EGL driver")  # fmt: skip
    return Check("GL + frame", True, f"MUJOCO_GL={backend}{where}; a {image.shape[0]}x{image.shape[1]} frame "
                 f"of {cfg['tasks'][0]} rendered (std {float(image.std()):.1f})")  # fmt: skip


def cuda_stages(cfg: dict) -> list[str]:
    return [
        s
        for s in ("features", "train", "evaluate")
        if str(cfg.get(s, {}).get("device", "cpu")).startswith("cuda")
    ]


def check_cuda(cfg: dict, device: str = "auto") -> Check:
    """CUDA where the config (or --device cuda) asks for it, and the device a job sees."""
    import torch

    stages = cuda_stages(cfg) if device == "auto" else (["--device cuda"] if device == "cuda" else [])
    visible = os.environ.get("CUDA_VISIBLE_DEVICES", "<unset>")
    if not torch.cuda.is_available():
        if stages:
            return Check("CUDA", False, f"{', '.join(stages)} ask for cuda and torch sees no GPU "
                         f"(CUDA_VISIBLE_DEVICES={visible}, torch {torch.__version__}, CUDA {torch.version.cuda})",
                         "run on a GPU node (the profile's gpu_partition, --gres=gpu:1), or set the stages' "
                         "device: cpu in the config")  # fmt: skip
        return Check("CUDA", True, "not needed (every stage runs on cpu); torch sees no GPU")
    name = torch.cuda.get_device_name(0)
    return Check("CUDA", True, f"{torch.cuda.device_count()} device(s) visible, a job uses cuda:0 = {name} "
                 f"(CUDA_VISIBLE_DEVICES={visible}); stages on cuda: {', '.join(stages) or 'none'}")  # fmt: skip


def check_weights(cfg: dict) -> Check:
    """Every configured PVR's weight file present, and how each is pinned (manifest sha256 or lock)."""
    import afa.pvr as pvr

    weights_dir = cfg.get("weights_dir", "resources/weights")
    missing, present = [], []
    for name in cfg["pvrs"]:
        state = pvr.weights_present(name, weights_dir)
        if state is False:
            missing.append(name)
        elif state:
            present.append(name)
    if missing:
        return Check("weights", False, f"missing in {weights_dir}: {', '.join(missing)}",
                     f"snakemake weights --configfile <your config> (or python -m afa.pvr fetch NAME); "
                     f"where downloads are blocked, copy the files named in {weights_dir}/manifest.yaml there")  # fmt: skip
    if bad := _mismatched(pvr, present, weights_dir):
        return Check("weights", False, bad, "delete the file and download it again (python -m afa.pvr fetch NAME); "
                     "if it was replaced on purpose, delete its entry from the weights lock and load it again")  # fmt: skip
    controls = len(cfg["pvrs"]) - len(present)
    detail = f"{len(present)} file(s) present, {controls} random-init control(s)"
    locked = _locked(pvr, present)
    return Check("weights", True, f"{detail}; {locked}")


def _mismatched(pvr, names: list[str], weights_dir: str) -> str:
    """Present files whose size differs from their lock entry (afa.pvr.verify_locked with sizes only: no
    file is read here; every load checks the sha256)."""
    if not hasattr(pvr, "verify_locked"):
        return ""
    errors = []
    for name in names:
        try:
            pvr.verify_locked(name, weights_dir, sha256=False)
        except pvr.ChecksumError as e:
            errors.append(str(e))
    return "; ".join(errors)


def _locked(pvr, names: list[str]) -> str:
    """How the present files are pinned: by the manifest's sha256 (the PyPI weights), else by the weights
    lock next to the manifest (afa.pvr's read_lock / lock_path)."""
    from afa.io.manifest import MANIFEST, load_manifest

    if not names:
        return "nothing to lock"
    manifest = load_manifest()
    pinned = [n for n in names if n in manifest and manifest[n].sha256]
    rest = [n for n in names if n not in pinned]
    parts = [f"pinned by the manifest's sha256: {', '.join(pinned)}"] if pinned else []
    if rest:
        lock = pvr.lock_path(MANIFEST)
        known = pvr.read_lock(lock)
        unlocked = [n for n in rest if n not in known]
        if unlocked:
            parts.append(f"not yet in {lock}: {', '.join(unlocked)} (recorded at their first load; commit it)")
        if len(unlocked) < len(rest):
            parts.append(f"in {lock}: {', '.join(n for n in rest if n not in unlocked)}")
    return "; ".join(parts)


def check_disk(cfg: dict, workdir: Path) -> Check:
    """Free disk under the run folder against the projected caches and checkpoints."""
    proj = project_sizes(cfg)
    d = cfg["demos"]
    demos = (
        len(cfg["tasks"])
        * (d["n_episodes"] + d.get("n_val_episodes", 0))
        * d["max_steps"]
        * cfg["image_size"] ** 2
        * 11
    )
    need = proj.total_bytes + demos
    probe = workdir if workdir.exists() else next(p for p in workdir.parents if p.exists())
    free = shutil.disk_usage(probe).free
    detail = (f"projected {need / GB:.2f} GB (feature caches {proj.cache_bytes / GB:.2f} GB, largest "
              f"{proj.largest_cache} {proj.largest_cache_bytes / GB:.2f} GB a task; checkpoints "
              f"{proj.checkpoint_bytes / GB:.3f} GB; demos {demos / GB:.2f} GB), free {free / GB:.1f} GB at {probe}")  # fmt: skip
    if free < 1.1 * need:
        return Check("disk", False, detail, f"free {(1.1 * need - free) / GB:.1f} GB more on that filesystem, or run "
                     "with --directory on a larger one (scratch), or split the grid (fewer pvrs per run)")  # fmt: skip
    return Check("disk", True, detail)


def check_memory(cfg: dict, requests: dict[str, int] | None) -> Check:
    """Memory per job: each rule's largest mem_mb request against what it will hold (a train job holds its
    task's whole token cache) and against this machine's memory."""
    total_mb = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 1e6
    if not requests:
        return Check(
            "memory",
            True,
            f"{total_mb / 1e3:.1f} GB here; no profile given (--profile): requests not checked",
        )
    proj = project_sizes(cfg)
    problems = []
    train_need = 1500 + proj.largest_cache_bytes / 1e6  # the process and torch, plus the loaded cache
    if "train" in requests and requests["train"] < train_need:
        problems.append(
            f"train asks {requests['train']} MB but holds the {proj.largest_cache} cache: ~{train_need:.0f} MB"
        )
    cap = (cfg.get("cluster") or {}).get("max_mem_mb")
    for rule, mb in sorted(requests.items()):
        if mb > total_mb:
            problems.append(f"{rule} asks {mb} MB, more than this node's {total_mb:.0f} MB")
    largest = max(requests, key=requests.get)
    detail = f"largest request {largest} {requests[largest]} MB; this node {total_mb:.0f} MB; cluster.max_mem_mb {cap}"
    if problems:
        return Check("memory", False, f"{detail}; " + "; ".join(problems),
                     "raise cluster.max_mem_mb to your nodes' memory (the profile's cluster= line), or run the "
                     "preflight on the node size the jobs get; a train job too small is resubmitted with 1.5x")  # fmt: skip
    return Check("memory", True, detail)


def run_checks(cfg: dict, device: str = "auto", workdir: Path | str = ".", requests: dict[str, int] | None = None,
               render: bool = True) -> list[Check]:  # fmt: skip
    """Every check, in order; a check that raises is reported as a failure with its error."""
    steps = [("python stack", check_stack), ("CUDA", lambda: check_cuda(cfg, device)),
             ("weights", lambda: check_weights(cfg)), ("disk", lambda: check_disk(cfg, Path(workdir))),
             ("memory", lambda: check_memory(cfg, requests))]  # fmt: skip
    if render:
        steps.insert(1, ("GL + frame", lambda: check_gl(cfg)))
    out = []
    for name, fn in steps:
        try:
            out.append(fn())
        except Exception as e:
            out.append(
                Check(name, False, f"{type(e).__name__}: {e}", "see the error; rerun with the run's config")
            )
    return out
