# Default run: small, offline, finishes on a laptop CPU (2 cores).
# Uses only weights that install offline (EfficientNet-Lite0, shipped in a PyPI package) and a
# random-weight ViT control ("random init" in every output). The paper's grid is config/paper.yaml.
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
pvrs: [efficientnet_lite0, random_vit_t16]
poolings: [global, ss, tl, afa]
pooling_params:
  ss: {keypoints: 32, temperature: 1.0, learnable_temperature: false}
  tl: {num_tokens: 8, conv_layers: 4, out_dim: null}
  afa: {head_dim: 64}
seeds: [0, 1]
weights_dir: resources/weights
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
  # The paper's domains (id, lighting, texture) plus distractors and camera, 2 rollouts per domain and seed
  # (3 before the new domains). Measured on the 2-core machine (shared), EfficientNet-Lite0 + AFA, 3 envs,
  # 3 rollouts x 40 steps per domain, 1 torch thread, ms per env-step with reset and scene: id 66,
  # lighting 99, texture 85, distractors 93, camera 75, combined 141. Evaluation cost in those units:
  # before 3 x (66 + 99 + 85) = 750; now 2 x (750/3 + 93 + 75) = 836 (1.11x); all six domains at 2
  # rollouts would be 1118 (1.49x). Evaluation was ~9.6 min of the 18 min 19 s default run (8 jobs of
  # <= 2 seeds x 9 rollouts x 120 steps at ~15 env-steps/s on 2 cores), so this run is estimated at
  # ~19.5 min (all six domains: ~23 min, over the 20-minute budget). `combined` (lighting + texture +
  # distractors together, the dearest domain) is therefore left to config/cpu-study.yaml. Not re-run end
  # to end after the change: an estimate from the per-domain costs above.
  domains: [id, lighting, texture, distractors, camera]
  n_rollouts: 2
  max_steps: 120
  n_envs: 9
  deterministic: false
  max_failed_fraction: 0.1
analysis:
  mask_source: simulator
  sam2_checkpoint: null
  frames_per_domain: 4
  bootstrap_reps: 1000
report:
  bootstrap_reps: 2000
