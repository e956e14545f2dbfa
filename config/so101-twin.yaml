# The SO-101 twin (docs/twin.md; results: docs/results/twin.md):
#   snakemake --cores 2 twin --configfile config/so101-twin.yaml               # Table II counterpart
#   snakemake --cores 2 twin_diagnostics --configfile config/so101-twin.yaml   # the diagnostic ladder
# 60 expert demonstrations without distractors (+10 held out for the curves and the ladder), the top-down camera,
# PVR (its own global feature) against PVR+AFA, 3 seeds, 20 closed-loop rollouts per (policy, domain, seed) (ID,
# and OOD = up to 7 of the 20 items + changed light). EfficientNet-Lite0 by default (its weights install from
# PyPI); the paper used DINOv3 ViT-B/16: on a machine that has its weights set pvrs: [dinov3].
# The recipe (4-layer MLP, 10,000 steps, visual inputs unscaled) is the diagnostic ladder's: docs/twin-run/.
pvrs: [efficientnet_lite0]
poolings: [global, afa]
seeds: [0, 1, 2]
features:
  batch_size: 32
  device: auto
train:
  steps: 10000        # the privileged rung of reports/twin_diagnostics.md: 3,000 steps underfit (docs/twin-run)
  batch_size: 64
  lr: 0.0003
  warmup_steps: 200
  weight_decay: 0.0
  hidden: [256, 256, 256]   # the paper's 4 Linear layers
  eval_every: 500
  feature_norm: false  # z-scoring the 1,280 channels made the held-out loss worse (docs/twin-run/README.md)
  action_std: 0.1
  multi_seed: true
  device: auto
twin:
  demos: 70           # 60 to train on (the paper's count) + test_demos held out for the curves and the ladder
  test_demos: 10
  image_size: [224, 224]
  camera: top
  poolings: [global, afa]
  domains: [id, ood]
  rollouts: 20
  max_steps: 60
  demo_max_steps: 80
  noise_deg: 0.0       # DART recording (1.0 with relative actions tried; docs/twin.md)
  video: false         # the cameras as lossless PNG frames: the policies train on the frames the twin renders
                       # (AV1, lerobot-record's default, moved the features further than a new layout does)
  actions: absolute    # or relative: offsets from the present joint state
  bootstrap_reps: 2000
