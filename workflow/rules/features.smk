rule features:
    """Frozen PVR features (global, local tokens, ViT attention) of a task's demonstration frames."""
    input:
        demos="results/demos/{task}.h5",
        weights=weight_inputs,
    output:
        "results/features/{pvr}/{task}.h5",
    log:
        "logs/features/{pvr}/{task}.log",
    benchmark:
        "benchmarks/features/{pvr}/{task}.tsv"
    conda:
        "../envs/afa.yaml"
    threads: 2
    resources:
        mem_mb=FEATURES_MEM_MB,
        runtime=FEATURES_RUNTIME,
        gpu=1,
        cpus_per_task=CPUS,
        slurm_partition=GPU_PARTITION,
        slurm_account=slurm_account(),
    params:
        code=code_hash("features.py"),
        weights_dir=config["weights_dir"],
        batch_size=config["features"]["batch_size"],
        device=config["features"]["device"],
        source_rule="demos",
    script:
        "../scripts/features.py"


use rule features as features_val with:
    input:
        demos="results/demos/{task}-val.h5",
        weights=weight_inputs,
    output:
        "results/features/{pvr}/{task}-val.h5",
    log:
        "logs/features/{pvr}/{task}-val.log",
    benchmark:
        "benchmarks/features/{pvr}/{task}-val.tsv"
