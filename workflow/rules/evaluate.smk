rule evaluate:
    """Closed-loop rollouts of every seed's policy of a (PVR, pooling, task), in-domain and
    out-of-domain: lockstep envs, one batched PVR forward per step, the PVR built once per job.
    """
    input:
        policies=seed_paths(
            "results/policies/{pvr}/{pooling}/{task}/seed{seed}/policy.pt"
        ),
        weights=weight_inputs,
    output:
        rollouts=expand(
            "results/eval/{{pvr}}/{{pooling}}/{{task}}/seed{seed}/rollouts.csv",
            seed=SEEDS,
        ),
        frames=[
            report(
                path,
                caption="../report/frames.rst",
                category="Rollouts",
                subcategory="{pvr} + {pooling}",
            )
            for path in expand(
                "results/eval/{{pvr}}/{{pooling}}/{{task}}/seed{seed}/frames.png",
                seed=SEEDS,
            )
        ],
    log:
        "logs/evaluate/{pvr}/{pooling}/{task}.log",
    benchmark:
        "benchmarks/evaluate/{pvr}/{pooling}/{task}.tsv"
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
        env=env_params,
        evaluate=config["evaluate"],
        weights_dir=config["weights_dir"],
    script:
        "../scripts/evaluate.py"
