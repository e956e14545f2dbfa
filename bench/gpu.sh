#!/usr/bin/env bash
# GPU readiness in one run (written for one H100, budget < 8 minutes; no GPU has run it yet, see
# bench/README.md): the tiny config end to end on cuda, then side by side
#   1. ViT-B/16 feature extraction, fp32 and bf16, against the bare forward;
#   2. training steps/s of every pooling at ViT-B/16 (C=768, L=196) and ResNet-50 (C=2048, L=49) token sizes,
#      5 seeds stacked (vmap) against 5 seeds one after another;
#   3. lockstep evaluation env-steps/s with 1, 8 and 25 environments, EGL rendering on the GPU;
#   4. the projected hours of the paper grid per stage on one GPU, from the rates measured above.
# Usage: bash bench/gpu.sh [--device cpu|cuda] [OUT_DIR]   (default cuda; OUT_DIR default: a temporary folder)
#   --device cpu runs every step at a tiny size on the CPU (what CI runs: the script works where no GPU is
#   lent) and prints the same table; its rates say nothing about a GPU.
set -euo pipefail
cd "$(dirname "$0")/.."
PY="${PYTHON:-.venv/bin/python}"
DEV=cuda
if [[ ${1:-} == --device ]]; then DEV="$2"; shift 2; fi
[[ $DEV == cuda || $DEV == cpu ]] || { echo "bench/gpu.sh: --device must be cpu or cuda, got '$DEV'" >&2; exit 2; }
OUT="${1:-$(mktemp -d)}"
mkdir -p "$OUT"
export MUJOCO_GL=egl
# EGL on the NVIDIA driver instead of Mesa's llvmpipe; MUJOCO_EGL_DEVICE_ID comes from the allocation
# (afa.sim.egl, at import: CUDA_VISIBLE_DEVICES / SLURM_*_GPUS)
if [[ $DEV == cuda ]]; then
    export __EGL_VENDOR_LIBRARY_FILENAMES="${__EGL_VENDOR_LIBRARY_FILENAMES:-/usr/share/glvnd/egl_vendor.d/10_nvidia.json}"
    [[ -f $__EGL_VENDOR_LIBRARY_FILENAMES ]] || unset __EGL_VENDOR_LIBRARY_FILENAMES
fi
# sizes: the GPU run's, or tiny ones on the CPU (same steps, same table)
if [[ $DEV == cuda ]]; then
    FRAMES=512 FBATCH=64 VITB=64 TSIZES=vitb,r50 TSTEPS=200 TFRAMES=2000 NENVS="1 8 25" ESTEPS=40 VITN=20 CORES=8
else
    # (ViT-B/16 in bf16 runs at a fraction of its fp32 rate on a CPU without bf16 units: batch 2, one pass)
    FRAMES=32 FBATCH=16 VITB=2 TSIZES=vitb TSTEPS=2 TFRAMES=32 NENVS="1 2 4" ESTEPS=3 VITN=1 CORES=2
fi
export DEV VITN VITB TSTEPS

"$PY" - <<'EOF'
import os, torch
if os.environ["DEV"] == "cuda":
    assert torch.cuda.is_available(), "bench/gpu.sh needs a CUDA device (or --device cpu for the tiny CPU run)"
    print(f"device: {torch.cuda.get_device_name(0)}, torch {torch.__version__}, CUDA {torch.version.cuda}")
else:
    print(f"device: cpu (tiny sizes), torch {torch.__version__}")
EOF
[[ $DEV == cpu ]] || nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader || true

step() { echo; echo "== $1 ($(date +%T))"; }

# the run's config: the tiny config on $DEV, without its LeRobot baseline (the study's stages are timed here)
cat >"$OUT/cuda.yaml" <<EOF
features: {batch_size: 16, device: $DEV}
train: {steps: 20, batch_size: 32, lr: 0.001, warmup_steps: 5, hidden: [32, 32, 32], multi_seed: true, device: $DEV}
evaluate: {domains: [id, lighting, texture], n_rollouts: 1, max_steps: 6, n_envs: 1, max_failed_fraction: 0.0,
           device: $DEV}
baselines: {policies: []}
EOF
# on the CPU: one PVR, two poolings, one seed, one demo, to the success table only (demos, features, training,
# evaluation, report: 7 jobs); the test suite runs every rule of the tiny config (tests/conftest.py tiny_run)
TARGET=()
if [[ $DEV == cpu ]]; then
    printf 'pvrs: [random_vit_t16]\npoolings: [global, afa]\nseeds: [0]\n' >>"$OUT/cuda.yaml"
    printf 'demos: {n_episodes: 1, max_steps: 175, max_tries_factor: 3, n_val_episodes: 0}\n' >>"$OUT/cuda.yaml"
    TARGET=(reports/table_success.csv)
fi
step "0. preflight (python -m afa.doctor)"
"$PY" -m afa.doctor --configfile tests/config/tiny.yaml --configfile "$OUT/cuda.yaml" --device "$DEV" \
    --directory "$OUT" | tee "$OUT/preflight.txt"

step "tiny config on $DEV, end to end"
start=$(date +%s)
timeout 900 .venv/bin/snakemake --quiet --cores "$CORES" --configfile tests/config/tiny.yaml "$OUT/cuda.yaml" \
    --directory "$OUT/tiny" "${TARGET[@]}" >"$OUT/tiny.log" 2>&1 || { tail -40 "$OUT/tiny.log"; exit 1; }
echo "tiny run on $DEV: $(($(date +%s) - start)) s; $(grep -c . "$OUT/tiny/reports/table_success.csv") lines of table_success.csv"

# the extraction stage is timed on the registry's random-weight ViT-Ti/16 and EfficientNet-Lite0 (ratio to their
# bare forward); ViT-B/16 (random weights: the paper's weight files are not shipped) gives the bare fp32/bf16 rates
step "1. features: extraction stage against the bare forward; ViT-B/16 bare forward fp32 and bf16"
timeout 300 "$PY" bench/bench_features.py --pvrs random_vit_t16 efficientnet_lite0 --frames "$FRAMES" \
    --batch-size "$FBATCH" --device "$DEV" --repeats 2 | tee "$OUT/features.txt"
"$PY" - <<'EOF' | tee -a "$OUT/features.txt"
import os, time, torch, timm
dev, n, b = os.environ["DEV"], int(os.environ["VITN"]), int(os.environ["VITB"])
sync = torch.cuda.synchronize if dev == "cuda" else (lambda: None)
net = timm.create_model("vit_base_patch16_224", pretrained=False).to(dev).eval()
x = torch.randn(b, 3, 224, 224, device=dev)
for name, ctx in [("fp32", torch.autocast(dev, enabled=False)), ("bf16", torch.autocast(dev, dtype=torch.bfloat16))]:
    with torch.inference_mode(), ctx:
        for _ in range(1 if dev == "cpu" else 3):
            net.forward_features(x)
        sync(); t = time.perf_counter()
        for _ in range(n):
            net.forward_features(x)
        sync()
    print(f"ViT-B/16 bare forward_features {name}, batch {b}: {n * b / (time.perf_counter() - t):.3g} frames/s")
EOF

step "2. training steps/s per pooling, 5 seeds stacked vs one at a time"
timeout 900 "$PY" bench/bench_train.py --device "$DEV" --sizes "$TSIZES" --steps "$TSTEPS" --frames "$TFRAMES" --skip-processes | tee "$OUT/train.txt"

step "3. lockstep evaluation, EGL on the GPU"
for n in $NENVS; do
    timeout 300 "$PY" bench/bench_evaluate.py --device "$DEV" --pvr random_vit_t16 --n-envs "$n" --rollouts "$n" \
        --max-steps "$ESTEPS" --shadows 1 --skip-reference --threads 4 | grep -E "^#|batched" | tee -a "$OUT/evaluate.txt"
done

step "4. projected hours of the paper grid on one $DEV device (from the rates above)"
OUT="$OUT" "$PY" - <<'EOF'
import os, re
out = os.environ["OUT"]
def rates(path, pattern):
    return [float(x) for x in re.findall(pattern, open(os.path.join(out, path)).read())]
frames = 10 * 25 * 175  # tasks x demos x steps
vit_fps = rates("features.txt", r"ViT-B/16 bare forward_features fp32, batch \d+: ([\d.e+-]+) frames")[0]
print(f"features: 15 PVRs x {frames} frames at the ViT-B fp32 bare rate {vit_fps:.0f}/s: "
      f"{15 * frames / vit_fps / 3600:.2f} h (upper bound for the ResNets)")
rows = [r.split("|") for r in open(os.path.join(out, "train.txt")) if r.startswith("| ") and "C=" in r]
steps, seeds = 80_000, 5
total = 0.0
for r in rows:
    size, pooling, stacked_s = r[1].strip(), r[2].strip(), float(r[8])
    per_job = stacked_s / int(os.environ["TSTEPS"]) * steps  # TSTEPS steps of 5 stacked seeds in bench_train
    n_jobs = 10 * (7 if "C=2048" in size else 8)  # 7 ResNet-50 and 8 ViT-B PVRs of config/paper.yaml, x 10 tasks
    total += per_job * n_jobs
    print(f"train {size} {pooling}: {per_job / 3600:.2f} h a job (5 seeds stacked), {n_jobs} jobs")
print(f"train, all 600 jobs: {total / 3600:.1f} h")
n_envs, eval_rate = max((int(n), float(r)) for n, r in re.findall(
    r"batched \((\d+) envs.*= ([\d.]+) env-steps/s", open(os.path.join(out, "evaluate.txt")).read()))
env_steps = 600 * 5 * 3 * 25 * 175  # jobs x seeds x domains x rollouts x steps
print(f"evaluate: {env_steps} env-steps at {eval_rate:.1f}/s ({n_envs} envs): {env_steps / eval_rate / 3600:.1f} h")
EOF
echo; echo "logs: $OUT"
