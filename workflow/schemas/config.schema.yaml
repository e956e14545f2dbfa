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
    description: Side of the square rendered image in pixels; each PVR resizes to its own input size.
    type: integer
    minimum: 32
    maximum: 1024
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
    description: "Poolings of the PVR's tokens: pvr (global feature), ss (Spatial Softmax), tl (TokenLearner), afa."
    type: array
    minItems: 1
    uniqueItems: true
    items: {type: string, enum: [pvr, ss, tl, afa]}
    default: [pvr, ss, tl, afa]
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
        description: Frames per PVR forward.
        type: integer
        minimum: 1
        default: 32
      device:
        description: "Torch device: auto (GPU when there is one), cpu, cuda, cuda:N."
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
      batch_size: {description: Mini-batch size (the paper uses 128)., type: integer, minimum: 1, default: 128}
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
      multi_seed: {description: "Train all seeds of a (PVR, pooling, task) in one job: stacked parameters (vmap) on a GPU, one after another on a CPU, where that is faster.", type: boolean, default: true}
      tl_tokens: {description: Number of TokenLearner tokens M., type: integer, minimum: 1, default: 8}
      ss_keypoints: {description: Keypoints of Spatial Softmax (1x1 projection before the softmax)., type: integer, minimum: 1, default: 32}
      device: {description: "Torch device for training (auto, cpu, cuda, cuda:N).", type: string, pattern: "^(auto|cpu|cuda(:[0-9]+)?)$", default: auto}
  evaluate:
    description: Closed-loop evaluation in-domain and out-of-domain.
    type: object
    additionalProperties: false
    default: {}
    properties:
      domains:
        description: "Evaluation domains: id (training scene), lighting (randomised lights), texture (30 table textures)."
        type: array
        minItems: 1
        uniqueItems: true
        items: {type: string, enum: [id, lighting, texture]}
        default: [id, lighting, texture]
      n_rollouts: {description: Rollouts per domain and policy., type: integer, minimum: 1, default: 25}
      max_steps: {description: Maximum steps of a rollout (the paper uses 175)., type: integer, minimum: 1, maximum: 500, default: 175}
      n_envs: {description: Environments stepped in lockstep with one batched PVR forward., type: integer, minimum: 1, default: 8}
      deterministic: {description: Act with the Gaussian mean instead of sampling the truncated Gaussian., type: boolean, default: false}
      max_failed_fraction: {description: Fail the job when more rollouts than this fraction raise inside the simulator., type: number, minimum: 0, maximum: 1, default: 0.1}
      device: {description: "Torch device for evaluation (auto, cpu, cuda, cuda:N).", type: string, pattern: "^(auto|cpu|cuda(:[0-9]+)?)$", default: auto}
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
      bootstrap_reps: {description: Bootstrap resamples of the correlation intervals., type: integer, minimum: 100, default: 2000}
  report:
    description: Aggregation of the success tables and figures.
    type: object
    additionalProperties: false
    default: {}
    properties:
      bootstrap_reps: {description: Stratified-bootstrap resamples of the 95% IQM intervals., type: integer, minimum: 100, default: 2000}
  cluster:
    description: >-
      Where jobs go on a SLURM cluster, and the most any one job may ask for (workflow/rules/resources.smk).
      Used by the resources of every rule, so the caps hold on a local run too. The SLURM profile sets this
      section (workflow/profiles/slurm/config.yaml, `config:`); numbers may come as digit strings, which is
      how Snakemake passes nested --config values.
    type: object
    additionalProperties: false
    default: {}
    properties:
      cpu_partition: {description: SLURM partition of the jobs that need no GPU., type: string, default: cpu}
      gpu_partition: {description: "SLURM partition of the jobs that ask for a GPU (features, train, evaluate, attention metrics, SAM2).", type: string, default: gpu}
      account: {description: "SLURM account charged for every job; null submits without one (clusters without accounting).", type: [string, "null"], default: null}
      max_cpus:
        description: "Most CPUs one job asks for (the CPUs of your smallest node); null: no cap."
        anyOf: [{type: integer, minimum: 1}, {type: string, pattern: "^[1-9][0-9]*$"}, {type: "null"}]
        default: null
      max_mem_mb:
        description: "Most memory in MB one job asks for (below the RealMemory of your smallest node); null: no cap."
        anyOf: [{type: integer, minimum: 100}, {type: string, pattern: "^[1-9][0-9]{2,}$"}, {type: "null"}]
        default: null
      max_runtime:
        description: "Most minutes one job asks for (your partitions' MaxTime); null: no cap."
        anyOf: [{type: integer, minimum: 1}, {type: string, pattern: "^[1-9][0-9]*$"}, {type: "null"}]
        default: null
