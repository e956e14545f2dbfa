# The simulated KUKA LBR iiwa 14 planar-pushing twin, Table II's second column (docs/kuka.md):
#   snakemake --cores 2 kuka --configfile config/kuka-push.yaml
# 60 expert demonstrations without distractors, the top-down camera, PVR (its own global feature) against
# PVR+AFA, one seed, 20 closed-loop episodes per domain (ID, and OOD = up to 7 of the SO-101 twin's 20 items +
# a changed key light). EfficientNet-Lite0 by default (its weights install from PyPI), as the SO-101 twin's config.
# The training recipe is the SO-101 twin's (config/so101-twin.yaml).
pvrs: [efficientnet_lite0]
poolings: [global, afa]
seeds: [0]
features:
  batch_size: 32
  device: auto
train:
  steps: 3000
  batch_size: 64
  lr: 0.0003
  warmup_steps: 200
  weight_decay: 0.0
  hidden: [256, 256]
  action_std: 0.1
  multi_seed: true
  device: auto
kuka:
  demos: 60
  test_demos: 0
  image_size: [224, 224]
  camera: top
  poolings: [global, afa]
  domains: [id, ood]
  rollouts: 20
  max_steps: 150
  demo_max_steps: 150
  video: false         # lossless PNG frames: the policies train on the frames the twin renders
  bootstrap_reps: 2000
