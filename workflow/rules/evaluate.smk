rule evaluate:
    """Closed-loop rollouts of one seed's policy of a (PVR, pooling, task), in-domain and
    out-of-domain: lockstep envs (one PVR forward per env on the CPU, batched on a GPU). One job per seed.
    """
    input:
        policies=["results/policies/{pvr}/{pooling}/{task}/seed{seed}/policy.pt"],
        weights=weight_inputs,
    output:
        rollouts=["results/eval/{pvr}/{pooling}/{task}/seed{seed}/rollouts.csv"],
        frames=[
            report(
                path,
                caption="../report/frames.rst",
                category="Rollouts",
                subcategory="{pvr} + {pooling}",
            )
            for path in ["results/eval/{pvr}/{pooling}/{task}/seed{seed}/frames.png"]
        ],
    log:
        "logs/evaluate/{pvr}/{pooling}/{task}/seed{seed}.log",
    benchmark:
        "benchmarks/evaluate/{pvr}/{pooling}/{task}/seed{seed}.tsv"
    conda:
        "../envs/afa.yaml"
    threads: 1
    resources:
        mem_mb=EVAL_MEM_MB,
        runtime=EVAL_RUNTIME,
        gpu=1,
        group_slot=1,
        cpus_per_task=CPUS,
        slurm_partition=GPU_PARTITION,
        slurm_account=slurm_account(),
    params:
        code=pooling_code_hash("evaluate.py"),
        env=env_params,
        evaluate=eval_params,
        weights_dir=config["weights_dir"],
    script:
        "../scripts/evaluate.py"
