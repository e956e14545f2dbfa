# Default run: small, offline, finishes on a laptop CPU (2 cores); its time per stage: see bench/README.md.
# One real PVR that installs offline (EfficientNet-Lite0, shipped in a PyPI package), the four poolings, 2 seeds
# and five evaluation domains. The random-init ViT-Ti control is not in it (a random ViT's CLS attention says
# nothing about the paper's Fig. 1); it stays in config/cpu-study.yaml. The paper's grid is config/paper.yaml.
tasks: [button-press-wall-v3]
camera: corner
image_size: 224
render:
  shadows: false   # ~4x cheaper on a CPU renderer; lighting-perturbed scenes always cast shadows
  multisample: false
demos:
  n_episodes: 5
  max_steps: 175
  max_tries_factor: 3
  n_val_episodes: 1   # one extra episode on its own layout: the validation loss
pvrs: [efficientnet_lite0]
poolings: [global, ss, tl, afa]
pooling_params:
  ss: {keypoints: 32, temperature: 1.0, learnable_temperature: false}
  tl: {num_tokens: 8, conv_layers: 4, out_dim: null}
  afa: {head_dim: 64}
seeds: [0, 1]
weights_dir: resources/weights
numerics:
  # avx2 (pinned): every job runs the AVX2 kernels of torch, MKL, oneDNN, numpy and Mesa, so that any x86-64
  # machine with AVX2 makes these bits (docs/reproducibility.md); auto: each library's own choice (opt-out)
  mode: avx2
features:
  batch_size: 32
  device: auto
train:
  steps: 1000
  batch_size: 128
  lr: 0.001
  schedule: cosine
  warmup_steps: 50
  warmup_poolings: [all]
  weight_decay: 0.0
  hidden: [256, 256, 256]
  action_std: 0.1
  multi_seed: true
evaluate:
  # The paper's domains (id, lighting, texture) plus distractors and camera, 2 rollouts per domain and seed.
  # `combined` (lighting + texture + distractors together) is the dearest domain per env-step; add it to the
  # list to run it (the cost of each stage: bench/README.md).
  domains: [id, lighting, texture, distractors, camera]
  n_rollouts: 2
  max_steps: 120
  n_envs: 2   # few: on a CPU a PVR forward costs the same per image at any batch, and every environment's
              # first reset pays a fresh GL context (bench/README.md, "Evaluation"); changes no number
  deterministic: false
  max_failed_fraction: 0.1
analysis:
  mask_source: simulator
  sam2_checkpoint: null
  frames_per_domain: 4
  bootstrap_reps: 1000
report:
  bootstrap_reps: 2000
