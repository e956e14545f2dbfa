# LeRobot's own policies (ACT, Diffusion Policy) as baselines: trained by lerobot-train on the exported
# dataset of a task, evaluated on the poolings' scenes (docs/paper-protocol.md, "LeRobot baselines").


rule baseline_train:
    """One LeRobot baseline trained by LeRobot's own trainer (lerobot-train) on a task's exported dataset."""
    input:
        "results/lerobot/{task}",
    output:
        directory("results/baselines/{baseline}/{task}/seed{seed}"),
    log:
        "logs/baseline_train/{baseline}/{task}/seed{seed}.log",
    benchmark:
        "benchmarks/baseline_train/{baseline}/{task}/seed{seed}.tsv"
    wildcard_constraints:
        baseline="|".join(BASELINE_NAMES) or "^$",
    conda:
        "../envs/afa.yaml"
    threads: 1
    resources:
        mem_mb=6000,
        runtime=240,
        gpu=1,
        cpus_per_task=CPUS,
        slurm_partition=GPU_PARTITION,
        slurm_account=slurm_account(),
    params:
        code=baseline_code_hash("baseline_train.py"),
        train=baseline_train_params,
    script:
        "../scripts/baseline_train.py"


rule baseline_evaluate:
    """Closed-loop rollouts of one LeRobot baseline on the scenes the poolings of its seed meet."""
    input:
        "results/baselines/{baseline}/{task}/seed{seed}",
    output:
        rollouts="results/eval/lerobot/{baseline}/{task}/seed{seed}/rollouts.csv",
        frames="results/eval/lerobot/{baseline}/{task}/seed{seed}/frames.png",
    log:
        "logs/baseline_evaluate/{baseline}/{task}/seed{seed}.log",
    benchmark:
        "benchmarks/baseline_evaluate/{baseline}/{task}/seed{seed}.tsv"
    wildcard_constraints:
        baseline="|".join(BASELINE_NAMES) or "^$",
    conda:
        "../envs/afa.yaml"
    threads: 1
    resources:
        mem_mb=EVAL_MEM_MB,
        runtime=EVAL_RUNTIME,
        gpu=1,
        cpus_per_task=CPUS,
        slurm_partition=GPU_PARTITION,
        slurm_account=slurm_account(),
    params:
        code=baseline_code_hash("baseline_evaluate.py"),
        env=env_params,
        evaluate=eval_params,
        device=config["baselines"]["device"],
    script:
        "../scripts/baseline_evaluate.py"
