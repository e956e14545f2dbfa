localrules:
    analysis_report,


rule analysis_frames:
    """Frames of every domain (expert rollouts in evaluation layouts) with simulator masks."""
    output:
        "results/analysis/frames/{task}.h5",
    log:
        "logs/analysis/frames/{task}.log",
    benchmark:
        "benchmarks/analysis/frames/{task}.tsv"
    conda:
        "../envs/afa.yaml"
    threads: 1
    resources:
        mem_mb=fixed_mem_mb(4000),
        runtime=fixed_runtime(30),
        cpus_per_task=CPUS,
        slurm_partition=CPU_PARTITION,
        slurm_account=slurm_account(),
    params:
        code=code_hash("analysis_frames.py"),
        env=env_params,
        domains=["demo"] + DOMAINS,
        frames_per_domain=config["analysis"]["frames_per_domain"],
        n_rollouts=config["analysis"]["n_rollouts"],
        max_steps=config["analysis"]["max_steps"],
    script:
        "../scripts/analysis_frames.py"


rule frame_features:
    """Frozen PVR features (global, local tokens, ViT attention) of a task's analysis frames."""
    input:
        frames="results/analysis/frames/{task}.h5",
        weights=weight_inputs,
    output:
        "results/analysis/features/{pvr}/{task}.h5",
    log:
        "logs/analysis/features/{pvr}/{task}.log",
    benchmark:
        "benchmarks/analysis/features/{pvr}/{task}.tsv"
    conda:
        "../envs/afa.yaml"
    threads: 2
    resources:
        mem_mb=fixed_mem_mb(4000),
        runtime=fixed_runtime(30),
        gpu=1,
        cpus_per_task=CPUS,
        slurm_partition=GPU_PARTITION,
        slurm_account=slurm_account(),
    params:
        code=code_hash("features.py"),
        weights_dir=config["weights_dir"],
        batch_size=config["features"]["batch_size"],
        device=config["features"]["device"],
        source_rule="analysis_frames",
    script:
        "../scripts/features.py"


rule masks:
    """Robot and task-object masks of a task's analysis frames, from the simulator or from SAM2."""
    input:
        frames="results/analysis/frames/{task}.h5",
        checkpoint=lambda wc: [SAM2_CHECKPOINT] if wc.source == "sam2" else [],
    output:
        "results/analysis/masks/{source}/{task}.h5",
    log:
        "logs/analysis/masks/{source}/{task}.log",
    benchmark:
        "benchmarks/analysis/masks/{source}/{task}.tsv"
    conda:
        "../envs/afa.yaml"
    threads: 2
    resources:
        mem_mb=fixed_mem_mb(8000),
        runtime=fixed_runtime(60),
        cpus_per_task=CPUS,
        slurm_partition=CPU_PARTITION,
        slurm_account=slurm_account(),
    params:
        code=code_hash("masks.py"),
    script:
        "../scripts/masks.py"


rule attention_metrics:
    """Attention mass in the robot+object mask, entropy and top-90% Jaccard of one seed's policy."""
    input:
        frames="results/analysis/frames/{task}.h5",
        features="results/analysis/features/{pvr}/{task}.h5",
        masks=f"results/analysis/masks/{MASK_SOURCE}/{{task}}.h5",
        policies=metrics_policies,
    output:
        "results/analysis/metrics/{pvr}/{pooling}/{task}/seed{seed}.csv",
    log:
        "logs/analysis/metrics/{pvr}/{pooling}/{task}/seed{seed}.log",
    benchmark:
        "benchmarks/analysis/metrics/{pvr}/{pooling}/{task}/seed{seed}.tsv"
    conda:
        "../envs/afa.yaml"
    threads: 1
    resources:
        mem_mb=METRICS_MEM_MB,
        runtime=METRICS_RUNTIME,
        group_slot=1,
        cpus_per_task=CPUS,
        # no GPU asked (the metrics read cached features), but the GPU partition: the SLURM profile groups
        # these jobs with the evaluations (group assess), and a group's jobs must share one partition
        slurm_partition=GPU_PARTITION,
        slurm_account=slurm_account(),
    params:
        code=pooling_code_hash("attention_metrics.py"),
    script:
        "../scripts/attention_metrics.py"


rule analysis_report:
    """Correlations of the attention metrics with OOD success (Fig. 5; ViT PVRs, then all) and heatmaps (Fig. 1)."""
    input:
        metrics=all_metrics(),
        success="reports/table_success.csv",
        frames=expand("results/analysis/frames/{task}.h5", task=TASKS),
        features=frame_features(),
        policies=attention_figure_policies(),
    output:
        table="reports/table_correlations.csv",
        table_md="reports/table_correlations.md",
        fig=report(
            "reports/fig_correlations.pdf",
            caption="../report/fig_correlations.rst",
            category="Attention",
        ),
        fig_attention=report(
            "reports/fig_attention.pdf",
            caption="../report/fig_attention.rst",
            category="Attention",
        ),
    log:
        "logs/analysis/report.log",
    benchmark:
        "benchmarks/analysis/report.tsv"
    conda:
        "../envs/afa.yaml"
    threads: 1
    resources:
        mem_mb=4000,
        runtime=30,
    params:
        code=code_hash("analysis_report.py"),
        bootstrap_reps=config["analysis"]["bootstrap_reps"],
    script:
        "../scripts/analysis_report.py"


rule sam2_iou:
    """IoU of SAM2 masks (prompted from the simulator's robot/object masks) against the simulator's."""
    input:
        frames=expand("results/analysis/frames/{task}.h5", task=TASKS),
        masks=expand("results/analysis/masks/sam2/{task}.h5", task=TASKS),
    output:
        "reports/table_sam2_iou.csv",
    log:
        "logs/analysis/sam2_iou.log",
    benchmark:
        "benchmarks/analysis/sam2_iou.tsv"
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
        code=code_hash("sam2_iou.py"),
    script:
        "../scripts/sam2_iou.py"
