# The simulated KUKA LBR iiwa 14 planar-pushing twin, Table II's second column (docs/kuka.md):
#   snakemake --cores 2 kuka --configfile config/kuka-push.yaml
# record (LeRobot's writer) -> import -> features -> training (action normalisation) -> closed-loop
# episodes through afa.robots.deploy driving afa.robots.kuka_twin -> reports/table_real_world_push.md


localrules:
    kuka,
    kuka_table,
    real_world,
    table_real_world_both,
    fig_push_rollouts,


rule kuka:
    """The pushing column of the Table II counterpart from closed-loop episodes on the KUKA twin, and Fig. 7's."""
    input:
        "reports/table_real_world_push.md",
        "reports/fig_push_rollouts.pdf",


rule real_world:
    """Table II with both columns, the SO-101 twin's pick and place and the KUKA twin's pushing:
    --configfile config/kuka-push.yaml config/so101-twin.yaml (the last file's recipe trains both).
    """
    input:
        "reports/table_real_world_both.md",
        "reports/fig_push_rollouts.pdf",
        "reports/fig_attention_twin.pdf",


rule kuka_record:
    """Expert pushing demonstrations as a LeRobot v3.0 dataset (both cameras, the arm's joint names, masks)."""
    output:
        f"results/kuka/{KUKA_NAME}/meta/info.json",
    log:
        "logs/kuka_record.log",
    benchmark:
        "benchmarks/kuka_record.tsv"
    conda:
        "../envs/afa.yaml"
    threads: 1
    resources:
        mem_mb=4000,
        runtime=60,
    params:
        code=code_hash("kuka_record.py"),
        root=lambda w, output: os.path.dirname(os.path.dirname(output[0])),
        kuka=kuka_keys("demos", "image_size", "demo_max_steps", "video"),
    script:
        "../scripts/kuka_record.py"


rule kuka_import:
    """The pushing twin's recorded episodes in the demos layout, through the real branch's importer."""
    input:
        f"results/kuka/{KUKA_NAME}/meta/info.json",
    output:
        "results/demos/{kuka_split}.h5",
    log:
        "logs/kuka_import/{kuka_split}.log",
    wildcard_constraints:
        kuka_split=KUKA_SPLIT_RE,
    conda:
        "../envs/afa.yaml"
    threads: 1
    resources:
        mem_mb=4000,
        runtime=30,
    params:
        code=code_hash("real_import.py"),
        real=kuka_import_params,
    script:
        "../scripts/real_import.py"


use rule features as kuka_features with:
    output:
        "results/features/{pvr}/{task}.h5",
    log:
        "logs/features/{pvr}/{task}.log",
    benchmark:
        "benchmarks/features/{pvr}/{task}.tsv"
    wildcard_constraints:
        task=KUKA_SPLIT_RE,


use rule real_train as kuka_train with:
    log:
        "logs/kuka_train/{pvr}/{pooling}/{real}.log",
    benchmark:
        "benchmarks/kuka_train/{pvr}/{pooling}/{real}.tsv"
    wildcard_constraints:
        real=KUKA_NAME,


rule kuka_eval:
    """Closed-loop episodes of every seed's policy in one domain, through the deploy loop."""
    input:
        policies=lambda wc: [
            f"results/policies/{wc.pvr}/{wc.pooling}/{KUKA_NAME}/seed{s}/policy.pt"
            for s in SEEDS
        ],
    output:
        csv="results/kuka/eval/{pvr}/{pooling}/{domain}.csv",
        strip="results/kuka/strips/{pvr}/{pooling}/{domain}.png",
    log:
        "logs/kuka_eval/{pvr}/{pooling}/{domain}.log",
    benchmark:
        "benchmarks/kuka_eval/{pvr}/{pooling}/{domain}.tsv"
    wildcard_constraints:
        domain="id|distractors|lighting|ood",
    conda:
        "../envs/afa.yaml"
    threads: 1
    resources:
        mem_mb=4000,
        runtime=120,
    params:
        code=pooling_code_hash("kuka_eval.py"),
        kuka=kuka_keys("image_size", "episodes", "max_steps"),
        weights_dir=config["weights_dir"],
    script:
        "../scripts/kuka_eval.py"


rule kuka_table:
    """Table II's pushing column from the twin's episodes, the paper's numbers beside."""
    input:
        kuka_eval_csvs(),
    output:
        md="reports/table_real_world_push.md",
        csv="reports/table_real_world_push.csv",
    log:
        "logs/kuka_table.log",
    conda:
        "../envs/afa.yaml"
    params:
        code=code_hash("kuka_table.py"),
        reps=KUKA["bootstrap_reps"],
    script:
        "../scripts/kuka_table.py"


rule table_real_world_both:
    """Table II's layout with both columns (pick and place, planar pushing), the paper's numbers beside."""
    input:
        pick="reports/table_real_world.csv",
        push="reports/table_real_world_push.csv",
    output:
        "reports/table_real_world_both.md",
    log:
        "logs/table_real_world_both.log",
    conda:
        "../envs/afa.yaml"
    params:
        code=code_hash("table_real_world_both.py"),
    script:
        "../scripts/table_real_world_both.py"


rule fig_push_rollouts:
    """The paper's Fig. 7 counterpart: a PVR and a PVR+AFA pushing episode under changed light, frame strips."""
    input:
        [strip for _, strip in kuka_fig_strips()[1]],
    output:
        report(
            "reports/fig_push_rollouts.pdf",
            caption="../report/fig_push_rollouts.rst",
            category="KUKA pushing twin",
        ),
    log:
        "logs/fig_push_rollouts.log",
    conda:
        "../envs/afa.yaml"
    params:
        code=code_hash("fig_push_rollouts.py"),
        labels=[label for label, _ in kuka_fig_strips()[1]],
        domain=kuka_fig_strips()[0],
    script:
        "../scripts/fig_push_rollouts.py"
