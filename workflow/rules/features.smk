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
        mem_mb=8000,
        runtime=60,
        gpu=1,
    params:
        code=code_hash("features.py"),
        weights_dir=config["weights_dir"],
        batch_size=config["features"]["batch_size"],
        device=config["features"]["device"],
    script:
        "../scripts/features.py"
