$schema: "https://json-schema.org/draft/2020-12/schema"
description: >-
  Configuration of the afa pipeline. Every key has a default and a description; unknown keys are
  rejected (a typo'd key is an error, not a silent default).
type: object
additionalProperties: false
properties:
  tasks:
    description: MetaWorld v3 tasks to run (the paper's ten are in config/paper.yaml).
    type: array
    minItems: 1
    uniqueItems: true
    items:
      type: string
      enum: [box-close-v3, disassemble-v3, shelf-place-v3, peg-insert-side-v3, bin-picking-v3,
             coffee-pull-v3, assembly-v3, drawer-open-v3, pick-place-wall-v3, button-press-wall-v3]
    default: [button-press-wall-v3]
  camera:
    description: MuJoCo camera that renders the policy's image (corner cameras are rotated upright).
    type: string
    enum: [topview, corner, corner2, corner3, corner4, behindGripper, gripperPOV]
    default: corner
  image_size:
    description: Side of the square rendered image in pixels (MuJoCo's default offscreen buffer allows up to 480); each PVR resizes to its own input size.
    type: integer
    minimum: 16
    maximum: 480
    default: 224
  render:
    description: Render quality of the simulator's camera.
    type: object
    additionalProperties: false
    default: {}
    properties:
      shadows:
        description: Cast shadows (most of what a lighting perturbation changes); ~4x the render cost.
        type: boolean
        default: true
      multisample:
        description: Multisample anti-aliasing of the offscreen buffer.
        type: boolean
        default: false
  demos:
    description: Expert demonstrations (scripted MetaWorld policies on the goal-observable env).
    type: object
    additionalProperties: false
    default: {}
    properties:
      n_episodes:
        description: Successful expert episodes kept per task (the paper uses 25).
        type: integer
        minimum: 1
        default: 25
      max_steps:
        description: Maximum steps of an episode (the paper uses 175).
        type: integer
        minimum: 1
        maximum: 500
        default: 175
      max_tries_factor:
        description: At most n_episodes * max_tries_factor expert episodes are tried before giving up.
        type: integer
        minimum: 1
        default: 3
  pvrs:
    description: Frozen pre-trained visual representations (registry names; `python -m afa.pvr list`).
    type: array
    minItems: 1
    uniqueItems: true
    items:
      type: string
      enum: [mae, vc1, dino, ibot, dinov2, vit, clip, mocov2, densecl, swav, vicregl, vfs, vip, r3m,
             dinov3, efficientnet_lite0, random_vit_t16, random_resnet50]
    default: [efficientnet_lite0, random_vit_t16]
  poolings:
    description: "Poolings of the PVR's tokens (registry names, `afa.pooling.list_poolings()`): global (the PVR's global feature, 'PVR' in tables), ss (Spatial Softmax), tl (TokenLearner), afa. The old name 'pvr' is accepted for 'global' with a deprecation warning."
    type: array
    minItems: 1
    uniqueItems: true
    items: {type: string}
    default: [global, ss, tl, afa]
  pooling_params:
    description: "Hyper-parameters of each pooling, keyed by its registry name; each entry maps one to one onto the pooling's constructor arguments (checked at start-up against the constructor). A new pooling adds its own entry."
    type: object
    additionalProperties: {type: object}
    default: {}
    properties:
      global: {description: "The PVR's global feature: no hyper-parameters.", type: object, default: {}}
      ss: {description: "Spatial Softmax: keypoints (1x1 projection to K maps before the softmax; robomimic and diffusion_policy use 32; the paper does not say), temperature, learnable_temperature.", type: object, default: {keypoints: 32}}
      tl: {description: "TokenLearner v1.0: num_tokens (M; 8 as in the TokenLearner paper's ViT experiments; the paper does not say), conv_layers, out_dim.", type: object, default: {num_tokens: 8}}
      afa: {description: "Attentive Feature Aggregation: head_dim (64: 12 heads for ViT-B, 32 for ResNet-50, as the paper), num_heads, query_init_std.", type: object, default: {head_dim: 64}}
  seeds:
    description: Training seeds; each gives its own policy folder (the paper uses 5).
    type: array
    minItems: 1
    uniqueItems: true
    items: {type: integer, minimum: 0}
    default: [0, 1, 2, 3, 4]
  weights_dir:
    description: Folder holding the PVR weight files named in resources/weights/manifest.yaml.
    type: string
    default: resources/weights
  features:
    description: Feature extraction (frozen PVR forward over the demonstration frames).
    type: object
    additionalProperties: false
    default: {}
    properties:
      batch_size:
        description: "Frames per PVR forward. Changes the features in the last floating-point bits only (batched kernels sum in another order); it is a rerun trigger."
        type: integer
        minimum: 1
        default: 32
      device:
        description: "Torch device: auto (GPU when there is one), cpu, cuda, cuda:N. A GPU and a CPU give slightly different features (floating-point kernels), and so slightly different policies downstream; 'auto' resolves on the machine that runs the job, so a run is reproducible bit for bit only on the same kind of device."
        type: string
        pattern: "^(auto|cpu|cuda(:[0-9]+)?)$"
        default: auto
  train:
    description: Behaviour cloning of the policy (MLP on the pooled feature and proprioception).
    type: object
    additionalProperties: false
    default: {}
    properties:
      steps: {description: Optimiser steps (the paper uses 80K)., type: integer, minimum: 1, default: 80000}
      batch_size: {description: "Mini-batch size (the paper uses 128). Changes the training itself (which frames each step sees), so it changes the policies.", type: integer, minimum: 1, default: 128}
      lr: {description: Peak learning rate of Adam., type: number, exclusiveMinimum: 0, default: 0.0001}
      warmup_steps: {description: Linear warm-up steps before the cosine decay., type: integer, minimum: 0, default: 1000}
      weight_decay: {description: Adam weight decay., type: number, minimum: 0, default: 0.0}
      hidden:
        description: Hidden widths of the MLP (three hidden layers make the paper's 4 layers).
        type: array
        minItems: 1
        items: {type: integer, minimum: 1}
        default: [256, 256, 256]
      action_std: {description: Fixed standard deviation of the Gaussian policy., type: number, exclusiveMinimum: 0, default: 0.1}
      val_fraction: {description: Fraction of demonstration episodes held out for the validation loss., type: number, minimum: 0, exclusiveMaximum: 1, default: 0.1}
      multi_seed: {description: "No effect on the workflow, kept so older configs load: every train job owns one seed, so adding a seed trains that seed only and a seed's policy does not depend on which seeds are configured. Not a rerun trigger.", type: boolean, default: true}
      eval_every: {description: Steps between rows of the training curve (validation and mean training loss)., type: integer, minimum: 1, default: 1000}
      device: {description: "Torch device for training (auto, cpu, cuda, cuda:N). CPU and GPU give slightly different policies (floating-point kernels); bit-identical only on the same kind of device.", type: string, pattern: "^(auto|cpu|cuda(:[0-9]+)?)$", default: auto}
  evaluate:
    description: Closed-loop evaluation in-domain and out-of-domain.
    type: object
    additionalProperties: false
    default: {}
    properties:
      domains:
        description: "Evaluation domains: id (training scene), lighting (randomised spot lights), texture (30 table textures), distractors (1-4 visual objects on the table), camera (camera moved by up to 3 cm and 3 degrees), combined (lighting + texture + distractors)."
        type: array
        minItems: 1
        uniqueItems: true
        items: {type: string, enum: [id, lighting, texture, distractors, camera, combined]}
        default: [id, lighting, texture]
      n_rollouts: {description: Rollouts per domain and policy., type: integer, minimum: 1, default: 25}
      max_steps: {description: Maximum steps of a rollout (the paper uses 175)., type: integer, minimum: 1, maximum: 500, default: 175}
      n_envs: {description: "Environments stepped in lockstep with one batched PVR forward. Changes no output (each rollout is seeded by (seed, domain, rollout); tested) and is not a rerun trigger.", type: integer, minimum: 1, default: 8}
      deterministic: {description: Act with the Gaussian mean instead of sampling the truncated Gaussian., type: boolean, default: false}
      max_failed_fraction: {description: Fail the job when more rollouts than this fraction raise inside the simulator., type: number, minimum: 0, maximum: 1, default: 0.1}
      device: {description: "Torch device for evaluation (auto, cpu, cuda, cuda:N). CPU and GPU can differ slightly (floating-point kernels), which can flip a borderline rollout.", type: string, pattern: "^(auto|cpu|cuda(:[0-9]+)?)$", default: auto}
  analysis:
    description: Attention analysis (masks, attention mass and entropy, correlation with OOD success).
    type: object
    additionalProperties: false
    default: {}
    properties:
      mask_source:
        description: "Masks of robot and task objects: simulator (exact segmentation) or sam2 (needs sam2_checkpoint)."
        type: string
        enum: [simulator, sam2]
        default: simulator
      sam2_checkpoint:
        description: Local SAM2 checkpoint file (sam2.1_hiera_tiny.pt); required when mask_source is sam2.
        type: [string, "null"]
        default: null
      frames_per_domain: {description: Frames per domain and task on which attention is measured., type: integer, minimum: 1, default: 16}
      n_rollouts: {description: "Expert rollouts (layouts and scenes) per domain that the frames are taken from; null: ceil(frames_per_domain / 8).", type: ["integer", "null"], minimum: 1, default: null}
      max_steps: {description: Steps of each expert rollout of the analysis frames (frames are evenly spaced over them)., type: integer, minimum: 1, maximum: 500, default: 150}
      bootstrap_reps: {description: Bootstrap resamples of the correlation intervals., type: integer, minimum: 100, default: 2000}
  report:
    description: Aggregation of the success tables and figures.
    type: object
    additionalProperties: false
    default: {}
    properties:
      bootstrap_reps: {description: Stratified-bootstrap resamples of the 95% IQM intervals., type: integer, minimum: 100, default: 2000}
  real_datasets:
    description: >-
      Real-robot LeRobot datasets (format v3.0) to train and evaluate offline on (README "Real robots").
      Each is imported per split as results/demos/{name}.h5 (train), {name}-test.h5 and {name}-ood.h5;
      the target `real` builds their offline tables and figures. Checked against meta/ before any job.
    type: array
    default: []
    items:
      type: object
      additionalProperties: false
      required: [name, camera, train_episodes]
      properties:
        name: {description: "Pipeline name (file and folder name): letters, digits, '_' and '.'.", type: string, pattern: "^[A-Za-z0-9][A-Za-z0-9_.]*$"}
        root: {description: Local folder of the dataset (holds meta/info.json); null uses LeRobot's cache of repo_id., type: [string, "null"], default: null}
        repo_id: {description: "Dataset id (user/name), opened from $HF_LEROBOT_HOME/<repo_id> when root is null.", type: [string, "null"], default: null}
        camera: {description: "Image feature the policy sees, e.g. observation.images.front.", type: string}
        state_key: {description: Proprioception feature (1-D float)., type: string, default: observation.state}
        action_key: {description: Action feature (1-D float; joint targets on an SO-101)., type: string, default: action}
        fps: {description: Frame rate the entry expects; null takes the dataset's., type: [integer, "null"], minimum: 1, default: null}
        masks: {description: Read segmentation masks from <root>/afa_masks.h5 (datasets exported by the lerobot_export rule)., type: boolean, default: false}
        train_episodes: {description: Episode indices that train the policy., type: array, minItems: 1, uniqueItems: true, items: {type: integer, minimum: 0}}
        test_episodes: {description: Held-out in-domain episode indices (offline evaluation)., type: array, uniqueItems: true, items: {type: integer, minimum: 0}, default: []}
        ood_episodes: {description: Out-of-domain episode indices (distractors, lighting; offline evaluation)., type: array, uniqueItems: true, items: {type: integer, minimum: 0}, default: []}
  lerobot:
    description: LeRobot export of the sim demos and offline evaluation of the real datasets.
    type: object
    additionalProperties: false
    default: {}
    properties:
      export_fps: {description: Frame rate recorded in exported sim datasets (MetaWorld's control rate is 80)., type: integer, minimum: 1, default: 80}
      export_preset: {description: "SVT-AV1 preset of exported videos (LeRobot's default skips small motion between frames: afa/lerobot/export.py).", type: integer, minimum: 0, maximum: 13, default: 8}
      export_crf: {description: SVT-AV1 quality of exported videos (lower is better)., type: integer, minimum: 0, maximum: 63, default: 20}
      tolerance: {description: "Offline evaluation: a step is within tolerance when every action dimension is within this many normalised units (the training range is [-1, 1]) of the recorded action.", type: number, exclusiveMinimum: 0, default: 0.1}
      bootstrap_reps: {description: Stratified-bootstrap resamples of the offline table's intervals., type: integer, minimum: 100, default: 2000}
      attention_frames: {description: Frames per held-out split in fig_attention_real.pdf., type: integer, minimum: 1, default: 4}
