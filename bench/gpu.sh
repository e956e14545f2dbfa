#!/usr/bin/env bash
# GPU readiness in one run (written for one H100, budget < 8 minutes; no GPU has run it yet, see
# bench/README.md): the tiny config end to end on cuda, then side by side
#   1. ViT-B/16 feature extraction, fp32 and bf16, against the bare forward;
#   2. training steps/s of every pooling at ViT-B/16 (C=768, L=196) and ResNet-50 (C=2048, L=49) token sizes,
#      5 seeds stacked (vmap) against 5 seeds one after another;
#   3. lockstep evaluation env-steps/s with 1, 8 and 25 environments, EGL rendering on the GPU;
#   4. the projected hours of the paper grid per stage on one GPU, from the rates measured above.
# Usage: bash bench/gpu.sh [OUT_DIR]   (default: a temporary folder; prints everything, keeps logs in OUT_DIR)
set -euo pipefail
cd "$(dirname "$0")/.."
PY="${PYTHON:-.venv/bin/python}"
OUT="${1:-$(mktemp -d)}"
mkdir -p "$OUT"
export MUJOCO_GL=egl
# EGL on the NVIDIA driver instead of Mesa's llvmpipe (the device the GPU render uses)
export MUJOCO_EGL_DEVICE_ID="${MUJOCO_EGL_DEVICE_ID:-0}"
export __EGL_VENDOR_LIBRARY_FILENAMES="${__EGL_VENDOR_LIBRARY_FILENAMES:-/usr/share/glvnd/egl_vendor.d/10_nvidia.json}"
[[ -f $__EGL_VENDOR_LIBRARY_FILENAMES ]] || unset __EGL_VENDOR_LIBRARY_FILENAMES

"$PY" - <<'EOF'
import torch
assert torch.cuda.is_available(), "bench/gpu.sh needs a CUDA device (torch.cuda.is_available() is False)"
print(f"device: {torch.cuda.get_device_name(0)}, torch {torch.__version__}, CUDA {torch.version.cuda}")
EOF
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader || true

step() { echo; echo "== $1 ($(date +%T))"; }

step "tiny config on cuda, end to end"
cat >"$OUT/cuda.yaml" <<'EOF'
features: {batch_size: 16, device: cuda}
train: {steps: 20, batch_size: 32, lr: 0.001, warmup_steps: 5, hidden: [32, 32, 32], val_fraction: 0.5,
        multi_seed: true, tl_tokens: 4, ss_keypoints: 8, device: cuda}
evaluate: {domains: [id, lighting, texture], n_rollouts: 1, max_steps: 6, n_envs: 1, max_failed_fraction: 0.0,
           device: cuda}
EOF
start=$(date +%s)
timeout 240 .venv/bin/snakemake --cores 8 --configfile tests/config/tiny.yaml "$OUT/cuda.yaml" \
    --directory "$OUT/tiny" --quiet >"$OUT/tiny.log" 2>&1 || { tail -40 "$OUT/tiny.log"; exit 1; }
echo "tiny run on cuda: $(($(date +%s) - start)) s; $(grep -c . "$OUT/tiny/reports/table_success.csv") lines of table_success.csv"

# the extraction stage is timed on the registry's random-weight ViT-Ti/16 and EfficientNet-Lite0 (ratio to their
# bare forward); ViT-B/16 (random weights: the paper's weight files are not shipped) gives the bare fp32/bf16 rates
step "1. features: extraction stage against the bare forward; ViT-B/16 bare forward fp32 and bf16"
timeout 120 "$PY" bench/bench_features.py --pvrs random_vit_t16 efficientnet_lite0 --frames 512 --batch-size 64 \
    --device cuda --repeats 2 | tee "$OUT/features.txt"
"$PY" - <<'EOF' | tee -a "$OUT/features.txt"
import time, torch, timm
net = timm.create_model("vit_base_patch16_224", pretrained=False).cuda().eval()
x = torch.randn(64, 3, 224, 224, device="cuda")
for name, ctx in [("fp32", torch.autocast("cuda", enabled=False)), ("bf16", torch.autocast("cuda", dtype=torch.bfloat16))]:
    with torch.inference_mode(), ctx:
        for _ in range(3):
            net.forward_features(x)
        torch.cuda.synchronize(); t = time.perf_counter(); n = 20
        for _ in range(n):
            net.forward_features(x)
        torch.cuda.synchronize()
    print(f"ViT-B/16 bare forward_features {name}, batch 64: {n * 64 / (time.perf_counter() - t):.0f} frames/s")
EOF

step "2. training steps/s per pooling, 5 seeds stacked vs one at a time"
timeout 200 "$PY" bench/bench_train.py --device cuda --sizes vitb,r50 --steps 200 --frames 2000 --skip-processes | tee "$OUT/train.txt"

step "3. lockstep evaluation, EGL on the GPU"
for n in 1 8 25; do
    timeout 90 "$PY" bench/bench_evaluate.py --device cuda --pvr random_vit_t16 --n-envs "$n" --rollouts "$n" \
        --max-steps 40 --shadows 1 --skip-reference --threads 4 | grep -E "^#|batched" | tee -a "$OUT/evaluate.txt"
done

step "4. projected hours of the paper grid on one GPU (from the rates above)"
OUT="$OUT" "$PY" - <<'EOF'
import os, re
out = os.environ["OUT"]
def rates(path, pattern):
    return [float(x) for x in re.findall(pattern, open(os.path.join(out, path)).read())]
frames = 10 * 25 * 175  # tasks x demos x steps
vit_fps = rates("features.txt", r"ViT-B/16 bare forward_features fp32, batch 64: (\d+)")[0]
print(f"features: 15 PVRs x {frames} frames at the ViT-B fp32 bare rate {vit_fps:.0f}/s: "
      f"{15 * frames / vit_fps / 3600:.2f} h (upper bound for the ResNets)")
rows = [r.split("|") for r in open(os.path.join(out, "train.txt")) if r.startswith("| ") and "C=" in r]
steps, seeds = 80_000, 5
total = 0.0
for r in rows:
    size, pooling, stacked_s = r[1].strip(), r[2].strip(), float(r[8])
    per_job = stacked_s / 200 * steps  # 200 steps of 5 stacked seeds in bench_train
    n_jobs = 10 * (7 if "C=2048" in size else 8)  # 7 ResNet-50 and 8 ViT-B PVRs of config/paper.yaml, x 10 tasks
    total += per_job * n_jobs
    print(f"train {size} {pooling}: {per_job / 3600:.2f} h a job (5 seeds stacked), {n_jobs} jobs")
print(f"train, all 600 jobs: {total / 3600:.1f} h")
eval_rate = rates("evaluate.txt", r"batched \(25 envs.*= ([\d.]+) env-steps/s")[0]
env_steps = 600 * 5 * 3 * 25 * 175  # jobs x seeds x domains x rollouts x steps
print(f"evaluate: {env_steps} env-steps at {eval_rate:.1f}/s (25 envs): {env_steps / eval_rate / 3600:.1f} h")
EOF
echo; echo "logs: $OUT"
