# A tiny end-to-end run of the whole DAG (tests/test_workflow.py): every rule, minutes on 2 cores.
tasks: [button-press-wall-v3]
camera: corner
image_size: 64
render: {shadows: false, multisample: false}
demos: {n_episodes: 2, max_steps: 175, max_tries_factor: 3, n_val_episodes: 1}
pvrs: [efficientnet_lite0, random_vit_t16]
poolings: [global, ss, tl, afa]
pooling_params: {ss: {keypoints: 8}, tl: {num_tokens: 4}, afa: {head_dim: 64}}
seeds: [0, 1]
weights_dir: resources/weights
features: {batch_size: 16, device: cpu}
train: {steps: 20, batch_size: 32, lr: 0.001, warmup_steps: 5, hidden: [32, 32, 32],
        multi_seed: true, device: cpu}
evaluate: {domains: [id, lighting, texture, distractors], n_rollouts: 1, max_steps: 6, n_envs: 1, max_failed_fraction: 0.0,
           device: cpu}
analysis: {mask_source: simulator, frames_per_domain: 1, bootstrap_reps: 100}
report: {bootstrap_reps: 100}
# LeRobot's ACT for 2 steps, small: the baseline's train and evaluate rules end to end (not a result)
baselines: {policies: [act], steps: 2, batch_size: 4, device: cpu,
            act: {chunk_size: 10, n_action_steps: 10, dim_model: 64, dim_feedforward: 128, n_heads: 2,
                  n_encoder_layers: 1, n_vae_encoder_layers: 1}}
