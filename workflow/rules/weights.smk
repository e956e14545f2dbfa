localrules:
    weights,
    fetch_weight,


rule weights:
    """Fetch, verify and lock the weights of every configured PVR (needs internet): `snakemake weights`; sha256, size and revision go to resources/weights/weights.lock.yaml."""
    input:
        all_weight_files(),


rule fetch_weight:
    """Download one weight file to a temporary name, verify it (manifest or lock), rename it, record it in the lock."""
    output:
        protected(weights_target()),
    log:
        "logs/weights/{filename}.log",
    benchmark:
        "benchmarks/weights/{filename}.tsv"
    conda:
        "../envs/afa.yaml"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=60,
    params:
        code=code_hash("fetch_weight.py"),
        pvr=pvr_of_weight_file,
    script:
        "../scripts/fetch_weight.py"
