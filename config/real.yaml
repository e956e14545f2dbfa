# The paper's real-world protocol (its Sec. IV-D, Table II) on LeRobot datasets:
#   snakemake --cores 2 real --configfile config/real.yaml        (offline evaluation; docs/robots.md)
#   python -m afa.robots.deploy --policy results/policies/dinov3/afa/so101_pick_place/seed0/policy.pt --port ...
# DINOv3 ViT-B/16 features, the PVR's own global feature ("pvr", raw) against AFA, behaviour cloning as in
# simulation. --configfile merges over config.yaml; every key that matters is set here.
#
# Record the datasets with LeRobot (lerobot-record) and point `root` at them (or set repo_id and download them
# into LeRobot's cache). The episode lists below follow the paper: 60 in-domain demonstrations without
# distractors (here 54 train, 6 held out), and out-of-domain episodes recorded with distractors (the paper
# placed up to 7 of 20 everyday items at random) or changed lighting. The paper evaluated OOD by rollouts only;
# recorded OOD episodes are what the offline action error needs. The paper's SO-101 policy saw a wrist camera
# and a top-down ZED2i; this pipeline's policies see one camera: the top-down one here.
# The planar-pushing task ran on a KUKA IIWA 14, not an SO-101: its dataset trains and evaluates offline the
# same way (any LeRobot v3.0 dataset does), but afa.robots.deploy drives SO-101 followers only.
pvrs: [dinov3]
poolings: [global, afa]
seeds: [0, 1, 2, 3, 4]
weights_dir: resources/weights
features:
  batch_size: 64
  device: auto
train:
  steps: 80000
  batch_size: 128
  lr: 0.0001
  warmup_steps: 1000
  weight_decay: 0.0
  hidden: [256, 256, 256]
  action_std: 0.1
  multi_seed: true
  device: auto
real_datasets:
  - name: so101_pick_place
    root: data/lerobot/so101_pick_place
    repo_id: null
    camera: observation.images.top
    state_key: observation.state
    action_key: action
    fps: 30        # lerobot-record's default; the check refuses a dataset recorded at another rate
    train_episodes: [0, 1, 2, 3, 4, 5, 6, 7, 8, 10, 11, 12, 13, 14, 15, 16, 17, 18, 20, 21, 22, 23, 24, 25, 26,
                     27, 28, 30, 31, 32, 33, 34, 35, 36, 37, 38, 40, 41, 42, 43, 44, 45, 46, 47, 48, 50, 51, 52,
                     53, 54, 55, 56, 57, 58]
    test_episodes: [9, 19, 29, 39, 49, 59]
    ood_episodes: [60, 61, 62, 63, 64, 65, 66, 67, 68, 69, 70, 71, 72, 73, 74, 75, 76, 77, 78, 79]
  - name: kuka_planar_push
    root: data/lerobot/kuka_planar_push
    repo_id: null
    camera: observation.images.top
    state_key: observation.state
    action_key: action
    fps: null      # take the dataset's
    train_episodes: [0, 1, 2, 3, 4, 5, 6, 7, 8, 10, 11, 12, 13, 14, 15, 16, 17, 18]
    test_episodes: [9, 19]
    ood_episodes: [20, 21, 22, 23, 24, 25, 26, 27, 28, 29, 30, 31, 32, 33, 34, 35]
lerobot:
  tolerance: 0.1
  bootstrap_reps: 2000
  attention_frames: 4
