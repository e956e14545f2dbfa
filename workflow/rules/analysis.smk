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
        env=env_params,
        domains=["demo"] + DOMAINS,
        frames_per_domain=config["analysis"]["frames_per_domain"],
    script:
        "../scripts/analysis_frames.py"


rule attention_metrics:
    """Attention mass in the robot+object mask, entropy and top-90% Jaccard of every seed's policy."""
    input:
        frames="results/analysis/frames/{task}.h5",
        policies=expand(
            "results/policies/{{pvr}}/{{pooling}}/{{task}}/seed{seed}/policy.pt",
            seed=SEEDS,
        ),
        weights=weight_inputs,
    output:
        expand(
            "results/analysis/metrics/{{pvr}}/{{pooling}}/{{task}}/seed{seed}.csv",
            seed=SEEDS,
        ),
    log:
        "logs/analysis/metrics/{pvr}/{pooling}/{task}.log",
    benchmark:
        "benchmarks/analysis/metrics/{pvr}/{pooling}/{task}.tsv"
    conda:
        "../envs/afa.yaml"
    threads: 1
    resources:
        mem_mb=METRICS_MEM_MB,
        runtime=METRICS_RUNTIME,
        gpu=1,
        cpus_per_task=CPUS,
        slurm_partition=GPU_PARTITION,
        slurm_account=slurm_account(),
    params:
        mask_source=config["analysis"]["mask_source"],
        sam2_checkpoint=config["analysis"]["sam2_checkpoint"],
        weights_dir=config["weights_dir"],
    script:
        "../scripts/attention_metrics.py"


rule analysis_report:
    """Correlations of the attention metrics with OOD success (Fig. 6) and attention heatmaps (Figs. 1/7)."""
    input:
        metrics=all_metrics(),
        success="reports/table_success.csv",
        frames=expand("results/analysis/frames/{task}.h5", task=TASKS),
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
        reps=config["analysis"]["bootstrap_reps"],
        pvrs=PVRS,
        weights_dir=config["weights_dir"],
    script:
        "../scripts/analysis_report.py"


rule sam2_iou:
    """IoU of SAM2 masks (prompted from the simulator's robot/object masks) against the simulator's."""
    input:
        frames=expand("results/analysis/frames/{task}.h5", task=TASKS),
        checkpoint=SAM2_CHECKPOINT or [],
    output:
        "reports/table_sam2_iou.csv",
    log:
        "logs/analysis/sam2_iou.log",
    benchmark:
        "benchmarks/analysis/sam2_iou.tsv"
    conda:
        "../envs/afa.yaml"
    threads: 2
    resources:
        mem_mb=fixed_mem_mb(8000),
        runtime=fixed_runtime(60),
        gpu=1,
        cpus_per_task=CPUS,
        slurm_partition=GPU_PARTITION,
        slurm_account=slurm_account(),
    script:
        "../scripts/sam2_iou.py"
