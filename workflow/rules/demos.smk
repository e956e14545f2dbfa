rule demos:
    """Successful scripted-expert demonstrations of one task, with simulator masks per frame."""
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
        mem_mb=4000,
        runtime=60,
    params:
        code=code_hash("demos.py"),
        env=env_params,
        demos=config["demos"],
    script:
        "../scripts/demos.py"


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
        mem_mb=4000,
        runtime=20,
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
        mem_mb=2000,
        runtime=10,
    params:
        code=code_hash("textures.py"),
    script:
        "../scripts/textures.py"
