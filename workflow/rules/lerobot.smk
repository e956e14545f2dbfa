# LeRobot: sim demos exported as LeRobot datasets; real LeRobot datasets imported, trained on and
# evaluated offline (docs/robots.md). Deployment on the arm is `python -m afa.robots.deploy`.


localrules:
    real,
    lerobot_datasets,
    real_table,


rule lerobot_datasets:
    """Every task's demos as a LeRobot dataset (results/lerobot/{task}/)."""
    input:
        expand("results/lerobot/{task}", task=TASKS),


rule real:
    """Offline evaluation of the real datasets: table, figure, AFA attention on real frames."""
    input:
        real_reports(),


rule lerobot_export:
    """A task's demos through LeRobot's writer: video, observation.state, action, masks beside it."""
    input:
        "results/demos/{task}.h5",
    output:
        directory("results/lerobot/{task}"),
    log:
        "logs/lerobot_export/{task}.log",
    benchmark:
        "benchmarks/lerobot_export/{task}.tsv"
    conda:
        "../envs/afa.yaml"
    threads: 1
    resources:
        mem_mb=4000,
        runtime=30,
    params:
        code=code_hash("lerobot_export.py"),
        fps=config["lerobot"]["export_fps"],
        preset=config["lerobot"]["export_preset"],
        crf=config["lerobot"]["export_crf"],
    script:
        "../scripts/lerobot_export.py"


rule real_import:
    """One split of a real LeRobot dataset in the demos layout (train, -test, -ood)."""
    input:
        lambda wc: f"{REAL[wc.real_split.partition('-')[0]].path}/meta/info.json",
    output:
        "results/demos/{real_split}.h5",
    log:
        "logs/real_import/{real_split}.log",
    benchmark:
        "benchmarks/real_import/{real_split}.tsv"
    wildcard_constraints:
        real_split=REAL_SPLIT_RE,
    conda:
        "../envs/afa.yaml"
    threads: 1
    resources:
        mem_mb=8000,
        runtime=120,
    params:
        code=code_hash("real_import.py"),
        real=real_import_params,
    script:
        "../scripts/real_import.py"


use rule features as real_features with:
    output:
        "results/features/{pvr}/{task}.h5",
    log:
        "logs/features/{pvr}/{task}.log",
    benchmark:
        "benchmarks/features/{pvr}/{task}.tsv"
    wildcard_constraints:
        task=REAL_SPLIT_RE,


rule real_train:
    """Behaviour cloning on a real dataset's training split, actions normalised to [-1, 1] per joint."""
    input:
        features="results/features/{pvr}/{real}.h5",
        demos="results/demos/{real}.h5",
    output:
        policies=expand(
            "results/policies/{{pvr}}/{{pooling}}/{{real}}/seed{seed}/policy.pt",
            seed=SEEDS,
        ),
    log:
        "logs/real_train/{pvr}/{pooling}/{real}.log",
    benchmark:
        "benchmarks/real_train/{pvr}/{pooling}/{real}.tsv"
    wildcard_constraints:
        real=REAL_NAME_RE,
    conda:
        "../envs/afa.yaml"
    # one worker process per seed, one torch thread each (afa.policy.parallel_seeds: the same bits at any
    # thread count); Snakemake caps it at --cores
    threads: len(SEEDS)
    resources:
        mem_mb=8000,
        runtime=240,
        gpu=1,
    params:
        code=pooling_code_hash("train.py"),
        seeds=SEEDS,
        train=config["train"],
        pooling_params=pooling_params,
        action_norm=real_action_norm,
        stacked="on_cuda",
    script:
        "../scripts/train.py"


rule real_offline:
    """Action error of every seed's policy on one held-out split (test or ood)."""
    input:
        policies=real_policy_paths,
        features="results/features/{pvr}/{real}-{split}.h5",
        demos="results/demos/{real}-{split}.h5",
    output:
        "results/real/{pvr}/{pooling}/{real}/{split}.csv",
    log:
        "logs/real_offline/{pvr}/{pooling}/{real}/{split}.log",
    wildcard_constraints:
        real=REAL_NAME_RE,
        split="test|ood",
    conda:
        "../envs/afa.yaml"
    threads: 1
    resources:
        mem_mb=4000,
        runtime=30,
    params:
        code=pooling_code_hash("real_offline.py"),
        tolerance=config["lerobot"]["tolerance"],
    script:
        "../scripts/real_offline.py"


rule real_table:
    """IQM over seeds of the offline action error, with intervals; its figure."""
    input:
        real_offline_csvs(),
    output:
        table="reports/table_real_offline.csv",
        table_md="reports/table_real_offline.md",
        fig=report(
            "reports/fig_real_offline.pdf",
            caption="../report/fig_real_offline.rst",
            category="Real robots",
        ),
    log:
        "logs/real_table.log",
    conda:
        "../envs/afa.yaml"
    params:
        code=code_hash("real_table.py"),
        reps=config["lerobot"]["bootstrap_reps"],
    script:
        "../scripts/real_table.py"


rule fig_attention_real:
    """AFA query attention on held-out real frames."""
    input:
        **real_attention_inputs(),
    output:
        report(
            "reports/fig_attention_real.pdf",
            caption="../report/fig_attention_real.rst",
            category="Real robots",
        ),
    log:
        "logs/fig_attention_real.log",
    conda:
        "../envs/afa.yaml"
    params:
        code=code_hash("fig_attention_real.py"),
        frames=config["lerobot"]["attention_frames"],
    script:
        "../scripts/fig_attention_real.py"
