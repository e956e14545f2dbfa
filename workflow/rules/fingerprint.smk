localrules:
    fingerprint,


rule fingerprint:
    """The machine, numeric mode and library versions of this results tree (afa.core.fingerprint): the run's
    manifest results/fingerprint.json, and reports/fingerprint.md for the top of a snapshot's README. Written
    again when the machine key changes (another CPU, mode or package version); nothing depends on it.
    """
    output:
        json="results/fingerprint.json",
        md="reports/fingerprint.md",
    log:
        "logs/fingerprint.log",
    benchmark:
        "benchmarks/fingerprint.tsv"
    conda:
        "../envs/afa.yaml"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    params:
        code=code_hash("fingerprint.py"),
        mode=config["numerics"]["mode"],
        machine=machine_key(config["numerics"]["mode"]),
    script:
        "../scripts/fingerprint.py"
