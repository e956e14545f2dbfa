# The paper's full grid: 10 tasks x 14 PVRs x 4 poolings x 5 seeds, 25 demos of <= 175 steps,
# 80K training steps with batch 128. Run it on a cluster:
#   snakemake --profile workflow/profiles/slurm --configfile config/paper.yaml
# (--configfile merges over config.yaml; every key that matters is set here.)
tasks: [box-close-v3, disassemble-v3, shelf-place-v3, peg-insert-side-v3, bin-picking-v3,
        coffee-pull-v3, assembly-v3, drawer-open-v3, pick-place-wall-v3, button-press-wall-v3]
camera: corner
image_size: 224
render:
  shadows: true
  multisample: false
demos:
  n_episodes: 25
  max_steps: 175
  max_tries_factor: 3
  n_val_episodes: 0   # the paper: no validation loss
# The paper's 14 simulation PVRs (Table I: 7 ViTs, 7 ResNet-50s). DINOv3 (`dinov3`) is in the zoo as an
# addition (the paper uses it on the real robot only); to add it to the grid append it here:
#   pvrs: [..., r3m, dinov3]
pvrs: [mae, vc1, dino, ibot, dinov2, vit, clip, mocov2, densecl, swav, vicregl, vfs, vip, r3m]
poolings: [global, ss, tl, afa]
pooling_params:
  ss: {keypoints: 32, temperature: 1.0, learnable_temperature: false}
  tl: {num_tokens: 8, conv_layers: 4, out_dim: null}
  afa: {head_dim: 64}
seeds: [0, 1, 2, 3, 4]
weights_dir: resources/weights
features:
  batch_size: 64
  device: auto
train:
  steps: 80000
  batch_size: 128
  lr: 0.0001
  schedule: cosine
  warmup_steps: 1000
  warmup_poolings: [all]
  weight_decay: 0.0
  hidden: [256, 256, 256]
  action_std: 0.1
  multi_seed: true
  device: auto
evaluate:
  domains: [id, lighting, texture]
  n_rollouts: 25
  max_steps: 175
  n_envs: 25
  deterministic: false
  max_failed_fraction: 0.1
  device: auto
analysis:
  mask_source: simulator
  sam2_checkpoint: null
  frames_per_domain: 16
  bootstrap_reps: 2000
report:
  bootstrap_reps: 2000
# LeRobot's own policies beside the poolings (an addition: the paper has no such baseline). lerobot-train's own
# defaults (100,000 steps at batch 8) and each policy's LeRobot defaults (ACT: chunk 100, ResNet-18; Diffusion
# Policy: horizon 16, 8 action steps). Offline the ResNet-18 trains from scratch (labelled random-init); point
# backbone_weights at torchvision's resnet18-f37072fd.pth for LeRobot's ImageNet default.
baselines:
  policies: [act, diffusion]
  steps: 100000
  batch_size: 8
  backbone_weights: null
  device: auto
