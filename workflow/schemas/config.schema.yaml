$schema: "https://json-schema.org/draft/2020-12/schema"
description: >-
  Configuration of the afa pipeline. Every key has a default and a description; unknown keys are
  rejected (a typo'd key is an error, not a silent default).
type: object
additionalProperties: false
$defs:
  world:
    description: >-
      The keys every simulated tabletop world's section shares (afa.sim.tabletop; docs/design.md): `twin:` and
      `kuka:` merge these (a YAML merge key, so every reader of the schema sees them under each section's
      `properties`) and add their own cameras, step limits, storage default and world-only keys.
    type: object
    properties: &world_keys
      demos: {description: "Expert demonstrations recorded, in domain (no distractors, the default light; the paper: 60).", type: integer, minimum: 1, default: 60}
      test_demos: {description: "Of those, the last ones held out of training: their loss is the training curve's val_loss (and for the SO-101 twin reports/twin_diagnostics.md, which needs >= 1, measures on them).", type: integer, minimum: 0, default: 0}
      image_size: {description: "Every camera's frame size [height, width] (the PVR resizes to its input).", type: array, items: {type: integer, minimum: 16}, minItems: 2, maxItems: 2, default: [224, 224]}
      poolings: {description: "Poolings compared (Table II: the PVR's own feature, global, against afa).", type: array, items: {type: string}, default: [global, afa]}
      domains: {description: "Evaluation domains: id, distractors, lighting, ood (distractors + lighting).", type: array, items: {type: string, enum: [id, distractors, lighting, ood]}, default: [id, ood]}
      rollouts: {description: "Closed-loop rollouts per (policy seed, domain) (the paper: 20 for pick and place; 10 in domain, 16 out of domain for pushing).", type: integer, minimum: 1, default: 20}
      episodes: {description: "Renamed `rollouts` (one name for every world, docs/design.md): a value here is refused with a message naming it.", type: [integer, "null"], default: null}
      noise_deg: {description: "While recording, the arm executes the expert's targets plus Gaussian noise of this standard deviation (degrees, the arm's joints, not a gripper) until the expert is done; the labels stay the clean targets, so the demonstrations show recoveries (DART). 0: none. Failed episodes are discarded and more layouts tried.", type: number, minimum: 0, default: 0}
      bootstrap_reps: {description: Stratified-bootstrap resamples of the table's intervals., type: integer, minimum: 100, default: 2000}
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
    description: "MuJoCo camera that renders the policy's image (corner cameras are rotated upright). The paper names no camera (its figures show a low view of the table with the arm entering from the top); corner is MetaWorld's usual policy camera and matches those figures best."
    type: string
    enum: [topview, corner, corner2, corner3, corner4, behindGripper, gripperPOV]
    default: corner
  image_size:
    description: "Side of the square rendered image in pixels (MuJoCo's default offscreen buffer allows up to 480); each PVR resizes to its own input size. The paper does not give it; 224 is every studied PVR's input size (no resampling) and that of the closest peer (Hu et al. 2023)."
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
        description: Successful expert episodes kept per task; training uses all of them (the paper uses 25).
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
        description: At most n * max_tries_factor expert episodes are tried before giving up (n the episodes wanted of the split).
        type: integer
        minimum: 1
        default: 3
      n_val_episodes:
        description: "Extra successful expert episodes on their own layouts (split 'val', disjoint from the training and evaluation layouts), written to results/demos/{task}-val.h5; they give the training curve's validation loss and are never trained on. 0: no validation loss (the paper reports none)."
        type: integer
        minimum: 0
        default: 0
  pvrs:
    description: Frozen pre-trained visual representations (registry names; `python -m afa.pvr list`).
    type: array
    minItems: 1
    uniqueItems: true
    items:
      type: string
      enum: [mae, vc1, dino, ibot, dinov2, vit, clip, mocov2, densecl, swav, vicregl, vfs, vip, r3m,
             dinov3, efficientnet_lite0, efficientnet_lite1, efficientnet_lite2, random_vit_t16,
             random_resnet50]
    default: [efficientnet_lite0, random_vit_t16]
  poolings:
    description: "Poolings of the PVR's tokens (registry names, `afa.policy.pooling.list_poolings()`): global (the PVR's global feature, 'PVR' in tables), ss (Spatial Softmax), tl (TokenLearner), afa. The old name 'pvr' is accepted for 'global' with a deprecation warning."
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
      ss: {description: "Spatial Softmax: keypoints (1x1 projection to K maps before the softmax; robomimic and diffusion_policy use 32; the paper does not say), temperature (1.0: the paper's softmax has none, i.e. 1), learnable_temperature (false: the paper's formula has a fixed temperature; robomimic's default is false too).", type: object, default: {keypoints: 32, temperature: 1.0, learnable_temperature: false}}
      tl: {description: "TokenLearner v1.0 as the paper writes it (convolutions, sigmoid maps, spatial mean as the read-out of each map): num_tokens (M; 8 as in the TokenLearner paper's ViT experiments; the paper does not say), conv_layers, conv_layers (4, the v1.0 reference's), out_dim (read-out: the M tokens, each the spatial mean of its map times the features, concatenated into M x C for the policy; null: no projection; the paper does not say how they are read out).", type: object, default: {num_tokens: 8, conv_layers: 4, out_dim: null}}
      afa: {description: "Attentive Feature Aggregation: head_dim (64: 12 heads for ViT-B, 32 for ResNet-50, as the paper), num_heads (null: in_features / head_dim), query_init_std (0.02, timm's; the paper does not say).", type: object, default: {head_dim: 64}}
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
  numerics:
    description: >-
      Which CPU code paths every job's numeric libraries may pick (afa.core.numerics; docs/reproducibility.md).
      Set in the jobs' environment when the workflow is parsed, before any job imports torch or numpy.
    type: object
    additionalProperties: false
    default: {}
    properties:
      mode:
        description: "avx2 (pinned): torch (ATEN_CPU_CAPABILITY), MKL (MKL_CBWR=AVX2,STRICT), oneDNN, numpy, OpenBLAS and Mesa's llvmpipe run their AVX2 paths on every x86-64 CPU that has AVX2, so an AVX-512 machine computes the bits an AVX2 machine does; replaces any of these variables set in the shell; on a CPU without AVX2 or not x86-64 it cannot apply, and the run says so. auto: each library's own choice for this CPU (the environment left as it is), possibly faster, not comparable bit for bit across machines. Changing it reruns nothing: rerun with --forceall to remake a tree under the other mode."
        type: string
        enum: [avx2, auto]
        default: avx2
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
      steps: {description: "Optimiser steps (the paper uses 80K). The policy evaluated is the one after the last step (the paper does not say which checkpoint it evaluates; the last one needs no held-out data and avoids CortexBench's max-over-checkpoints optimism).", type: integer, minimum: 1, default: 80000}
      batch_size: {description: "Mini-batch size (the paper uses 128). Changes the training itself (which frames each step sees), so it changes the policies.", type: integer, minimum: 1, default: 128}
      lr: {description: "Peak learning rate of Adam (the optimiser of the closest peer, Hu et al. 2023, whose lr 1e-4 is the default; the paper names neither optimiser nor rate).", type: number, exclusiveMinimum: 0, default: 0.0001}
      schedule:
        description: "Learning-rate schedule after the warm-up: cosine (decay to 0 at the last step) or constant. The paper: 'we employ a cosine learning rate scheduler with a warm-up phase' (its AFA paragraph)."
        type: string
        enum: [cosine, constant]
        default: cosine
      warmup_steps: {description: "Linear warm-up steps before the schedule (the paper gives no length; 1000 of 80K steps).", type: integer, minimum: 0, default: 1000}
      warmup_poolings:
        description: "Poolings trained with the warm-up and schedule; the others train at the constant lr. [all] (default): every pooling, so that the poolings differ only in the pooling (the paper states the schedule in its AFA paragraph and says nothing of the others); [afa] is the narrow reading of that sentence."
        type: array
        minItems: 1
        uniqueItems: true
        items: {type: string}
        default: [all]
      weight_decay: {description: "Adam weight decay (0: the paper mentions no regularisation).", type: number, minimum: 0, default: 0.0}
      hidden:
        description: "Hidden widths of the MLP: three hidden layers make the paper's '4 layers, separated by ReLUs, with a tanh activation at the end'; the paper gives no widths (256 each: chosen)."
        type: array
        minItems: 1
        items: {type: integer, minimum: 1}
        default: [256, 256, 256]
      action_std: {description: "Fixed standard deviation sigma of the truncated Gaussian policy (the paper gives no value; 0.1 as the closest peer, Hu et al. 2023).", type: number, exclusiveMinimum: 0, default: 0.1}
      multi_seed: {description: "No effect on the workflow, kept so older configs load: every train job owns one seed, so adding a seed trains that seed only and a seed's policy does not depend on which seeds are configured. Not a rerun trigger.", type: boolean, default: true}
      eval_every: {description: Steps between rows of the training curve (validation and mean training loss)., type: integer, minimum: 1, default: 1000}
      feature_norm: {description: "Standardise the visual inputs (the global feature and the local tokens) per channel with the training split's mean and std, as proprioception always is; stored in the checkpoint. Off: the paper says nothing of it (the SO-101 twin turns it on: reports/twin_diagnostics.md).", type: boolean, default: false}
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
      n_rollouts: {description: "Rollouts per domain, task and policy seed (the paper does not say for simulation; 25, one per evaluation layout).", type: integer, minimum: 1, default: 25}
      max_steps: {description: "Maximum steps of a rollout. The paper gives 175 for the demonstrations only ('a maximum of 175 rollout steps'); the evaluation horizon is the same 175 so that a policy has the expert's time budget.", type: integer, minimum: 1, maximum: 500, default: 175}
      n_envs: {description: "Environments stepped in lockstep. Each rollout is seeded by (seed, domain, rollout) and on the CPU each environment's PVR and policy forward runs alone (CPU kernels round differently at other batch sizes), so it changes no output (tested) and is not a rerun trigger; on a GPU one batched forward for all.", type: integer, minimum: 1, default: 8}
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
      Real-robot LeRobot datasets (format v3.0) to train and evaluate offline on (docs/robots.md).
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
        camera: {description: "Image feature the policy sees, e.g. observation.images.front; or a list of several, placed side by side and each encoded on its own (afa.pvr.views).", oneOf: [{type: string}, {type: array, items: {type: string}, minItems: 1}]}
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
      export_preset: {description: "SVT-AV1 preset of exported videos (LeRobot's default skips small motion between frames: afa/robots/export.py).", type: integer, minimum: 0, maximum: 13, default: 8}
      export_crf: {description: SVT-AV1 quality of exported videos (lower is better)., type: integer, minimum: 0, maximum: 63, default: 20}
      tolerance: {description: "Offline evaluation: a step is within tolerance when every action dimension is within this many normalised units (the training range is [-1, 1]) of the recorded action.", type: number, exclusiveMinimum: 0, default: 0.1}
      bootstrap_reps: {description: Stratified-bootstrap resamples of the offline table's intervals., type: integer, minimum: 100, default: 2000}
      attention_frames: {description: Frames per held-out split in fig_attention_real.pdf., type: integer, minimum: 1, default: 4}
  baselines:
    description: >-
      LeRobot's own policies as baselines (docs/paper-protocol.md, "LeRobot baselines"): trained by lerobot-train on the exported
      dataset of each task (results/lerobot/{task}) per configured seed, evaluated on the poolings' scenes, and
      reported as rows beside them. Empty `policies` runs none.
    type: object
    additionalProperties: false
    default: {}
    properties:
      policies: {description: "Baselines to run: act (ACT), diffusion (Diffusion Policy).", type: array, uniqueItems: true, items: {type: string, enum: [act, diffusion]}, default: []}
      steps: {description: lerobot-train optimisation steps per (baseline, task, seed)., type: integer, minimum: 1, default: 20000}
      batch_size: {description: lerobot-train batch size., type: integer, minimum: 1, default: 8}
      backbone_weights: {description: "torchvision's ResNet-18 ImageNet file (resnet18-f37072fd.pth) for the policies' backbone; null trains it from scratch (offline; labelled random-init in every table).", type: [string, "null"], default: null}
      device: {description: "Training and evaluation device of the baselines: cpu, cuda, cuda:N or auto.", type: string, default: auto}
      act: {description: "ACT's config keys passed to lerobot-train as --policy.<key>=<value> (e.g. chunk_size, n_action_steps, dim_model).", type: object, default: {}}
      diffusion: {description: "Diffusion Policy's config keys passed as --policy.<key>=<value> (e.g. horizon, n_action_steps, num_inference_steps).", type: object, default: {}}
  twin:
    description: >-
      The simulated SO-101 twin of the paper's real-world study (docs/twin.md; target `twin`): expert
      demonstrations recorded through LeRobot's writer, trained on through the real branch, evaluated in closed
      loop through afa.robots.deploy. The keys every tabletop world shares are defined once (`$defs.world`).
    type: object
    additionalProperties: false
    default: {}
    properties:
      <<: *world_keys
      camera: {description: "The cameras the policies see: top (the paper's top-down view), wrist, or both (the paper's two views: side by side, each encoded by the PVR on its own, the two token grids one token set; docs/paper-protocol.md).", type: string, enum: [top, wrist, both], default: top}
      max_steps: {description: Control steps per rollout at 10 fps (the expert needs ~40)., type: integer, minimum: 1, default: 60}
      demo_max_steps: {description: Control steps an expert episode may take before it is discarded., type: integer, minimum: 10, default: 80}
      video: {description: "How the dataset stores the cameras: true, AV1 videos as lerobot-record does by default; false, lossless PNG frames (lerobot-record --dataset.video=false), so that the policies train on the frames the twin renders when deployed (docs/twin.md: the codec moves frozen features of clean renders further than a change of layout does).", type: boolean, default: true}
      actions: {description: "What the policies predict: the joint targets (absolute, normalised per joint to [-1, 1]) or each target's offset from the present joint state (relative; deployment adds the state back and clamps to the targets' range).", type: string, enum: [absolute, relative], default: absolute}
      attention_frames: {description: "Frames of the expert's trajectory in one evaluation scene per domain (rollout 0 at the first seed) on which reports/fig_attention_twin.pdf draws each policy's attention.", type: integer, minimum: 1, default: 4}
      diagnostics_layouts: {description: "Training layouts on which reports/twin_diagnostics.md (target twin_diagnostics) re-runs each pooling's seed-0 policy in closed loop, and the privileged and proprioception-only policies.", type: integer, minimum: 1, default: 10}
  kuka:
    description: >-
      The simulated KUKA LBR iiwa 14 planar-pushing twin, Table II's second column (docs/kuka.md; target `kuka`):
      expert demonstrations recorded through LeRobot's writer, trained on through the real branch, evaluated in
      closed loop through afa.robots.deploy (--robot kuka). The keys every tabletop world shares are defined
      once (`$defs.world`).
    type: object
    additionalProperties: false
    default: {}
    properties:
      <<: *world_keys
      camera: {description: "The cameras the policies see: top (top-down), front (across the table), or both side by side.", type: string, enum: [top, front, both], default: top}
      max_steps: {description: Control steps per rollout at 10 fps (the expert needs ~70)., type: integer, minimum: 1, default: 150}
      demo_max_steps: {description: Control steps an expert episode may take before it is discarded., type: integer, minimum: 10, default: 150}
      video: {description: "How the dataset stores the cameras: true, AV1 videos (lerobot-record's default); false, lossless PNG frames (the frames the twin renders when deployed).", type: boolean, default: false}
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
      preflight:
        description: "Run the preflight (python -m afa.doctor, rule preflight) on a GPU-partition node as the run's first job: the demos wait for its results/preflight.txt. The SLURM profile turns it on."
        type: boolean
        default: false
      max_runtime:
        description: "Most minutes one job asks for (your partitions' MaxTime); null: no cap."
        anyOf: [{type: integer, minimum: 1}, {type: string, pattern: "^[1-9][0-9]*$"}, {type: "null"}]
        default: null
