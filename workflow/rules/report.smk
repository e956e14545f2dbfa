localrules:
    report,
    table_pvrs,


rule report:
    """Success per (PVR, pooling, domain): IQM per task averaged across tasks (the paper's) with 95%
    stratified-bootstrap intervals, the pooled IQM beside it; paired differences AFA - raw PVR, SS, TL; the
    averages over PVRs; the capacity of each policy; Fig. 4; the raw per-run results (reports/runs.csv), from
    which `python -m afa.report rerender` re-renders the success tables and Fig. 4 of a snapshot.
    """
    input:
        rollouts=all_rollouts(),
        policies=report_policies(),
    output:
        table="reports/table_success.csv",
        table_md="reports/table_success.md",
        per_task="reports/table_success_per_task.csv",
        per_task_md="reports/table_success_per_task.md",
        paired="reports/table_success_paired.csv",
        averages="reports/table_success_averages.csv",
        runs="reports/runs.csv",
        capacity="reports/table_capacity.md",
        capacity_csv="reports/table_capacity.csv",
        fig=report(
            "reports/fig_results.pdf",
            caption="../report/fig_results.rst",
            category="Results",
        ),
    log:
        "logs/report.log",
    benchmark:
        "benchmarks/report.tsv"
    conda:
        "../envs/afa.yaml"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        code=code_hash("report.py"),
        bootstrap_reps=config["report"]["bootstrap_reps"],
    script:
        "../scripts/report.py"


rule table_pvrs:
    """The paper's Table I, generated from the PVR registry."""
    output:
        "reports/table_pvrs.md",
    log:
        "logs/table_pvrs.log",
    benchmark:
        "benchmarks/table_pvrs.tsv"
    conda:
        "../envs/afa.yaml"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    params:
        code=code_hash("table_pvrs.py"),
    script:
        "../scripts/table_pvrs.py"
