rule train:
    """Behaviour cloning of one seed of a (PVR, pooling, task). One job per seed, so adding a seed trains
    that seed only; a seed's policy does not depend on which other seeds are configured.
    """
    input:
        unpack(val_inputs),
        features="results/features/{pvr}/{task}.h5",
        demos="results/demos/{task}.h5",
    output:
        policies=["results/policies/{pvr}/{pooling}/{task}/seed{seed}/policy.pt"],
        curves=["results/policies/{pvr}/{pooling}/{task}/seed{seed}/train_curve.csv"],
        plots=["results/policies/{pvr}/{pooling}/{task}/seed{seed}/train_curve.png"],
    log:
        "logs/train/{pvr}/{pooling}/{task}/seed{seed}.log",
    benchmark:
        "benchmarks/train/{pvr}/{pooling}/{task}/seed{seed}.tsv"
    conda:
        "../envs/afa.yaml"
    threads: 1
    resources:
        mem_mb=TRAIN_MEM_MB,
        runtime=TRAIN_RUNTIME,
        gpu=1,
        cpus_per_task=CPUS,
        slurm_partition=GPU_PARTITION,
        slurm_account=slurm_account(),
    params:
        code=pooling_code_hash("train.py"),
        seeds=lambda wc: [int(wc.seed)],
        train=train_params,
        pooling_params=pooling_params,
        action_norm="none",
        stacked="never",
    script:
        "../scripts/train.py"
