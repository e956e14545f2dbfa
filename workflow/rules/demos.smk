rule demos:
    """Successful scripted-expert demonstrations of one task, with simulator masks per frame (split
    train; demos_val: the validation demonstrations on their own layouts)."""
    input:
        preflight_report(),
    output:
        "results/demos/{task}.h5",
    log:
        "logs/demos/{task}.log",
    benchmark:
        "benchmarks/demos/{task}.tsv"
    conda:
        "../envs/afa.yaml"
    threads: 1
    resources:
        mem_mb=DEMOS_MEM_MB,
        runtime=DEMOS_RUNTIME,
        cpus_per_task=CPUS,
        slurm_partition=CPU_PARTITION,
        slurm_account=slurm_account(),
    params:
        code=code_hash("demos.py"),
        env=env_params,
        demos=config["demos"],
        split="train",
    script:
        "../scripts/demos.py"


use rule demos as demos_val with:
    output:
        "results/demos/{task}-val.h5",
    log:
        "logs/demos/{task}-val.log",
    benchmark:
        "benchmarks/demos/{task}-val.tsv"
    params:
        env=env_params,
        demos=config["demos"],
        split="val",


rule fig_scenes:
    """The paper's Fig. 3 for every domain (seed 0's scenes), with simulator masks and a light sweep."""
    output:
        report(
            "reports/fig_scenes.pdf",
            caption="../report/fig_scenes.rst",
            category="Scenes",
        ),
    log:
        "logs/fig_scenes.log",
    benchmark:
        "benchmarks/fig_scenes.tsv"
    conda:
        "../envs/afa.yaml"
    threads: 1
    resources:
        mem_mb=fixed_mem_mb(4000),
        runtime=fixed_runtime(20),
        cpus_per_task=CPUS,
        slurm_partition=CPU_PARTITION,
        slurm_account=slurm_account(),
    params:
        code=code_hash("fig_scenes.py"),
        env=ENV,
        tasks=TASKS,
        n_per_domain=2,
        seed=0,
    script:
        "../scripts/fig_scenes.py"


rule textures:
    """Contact sheet of the 30 out-of-domain table textures."""
    output:
        report(
            "reports/textures.png", caption="../report/textures.rst", category="Scenes"
        ),
    log:
        "logs/textures.log",
    benchmark:
        "benchmarks/textures.tsv"
    conda:
        "../envs/afa.yaml"
    threads: 1
    resources:
        mem_mb=fixed_mem_mb(2000),
        runtime=fixed_runtime(10),
        cpus_per_task=CPUS,
        slurm_partition=CPU_PARTITION,
        slurm_account=slurm_account(),
    params:
        code=code_hash("textures.py"),
    script:
        "../scripts/textures.py"
