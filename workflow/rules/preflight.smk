rule preflight:
    """The preflight on a node of the GPU partition (python -m afa.doctor): the stack, a rendered frame,
    CUDA and the EGL device the jobs see, the weights, the disk and the memory the run needs. The first
    job of a cluster run (cluster.preflight); a failure stops the run before any real job.
    """
    output:
        "results/preflight.txt",
    log:
        "logs/preflight.log",
    conda:
        "../envs/afa.yaml"
    threads: 1
    resources:
        mem_mb=fixed_mem_mb(4000),
        runtime=fixed_runtime(10),
        gpu=1,
        cpus_per_task=CPUS,
        slurm_partition=GPU_PARTITION,
        slurm_account=slurm_account(),
    params:
        config=lambda wildcards: json.dumps(config),  # the run's config, --config included
    script:
        "../scripts/preflight.py"
