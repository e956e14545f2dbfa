# The simulated SO-101 twin of the paper's real-world study (Table II in closed loop; README "SO-101 twin"):
#   snakemake --cores 2 twin --configfile config/so101-twin.yaml
# record (LeRobot's writer) -> import -> features -> training (action normalisation) -> closed-loop
# rollouts through afa.robots.deploy driving afa.robots.twin -> reports/table_real_world.md


localrules:
    twin,
    twin_table,


rule twin:
    """The Table II counterpart from closed-loop rollouts on the twin."""
    input:
        "reports/table_real_world.md",


rule twin_record:
    """Expert demonstrations of the twin as a LeRobot v3.0 dataset (both cameras, follower names, masks)."""
    output:
        "results/twin/so101_twin/meta/info.json",
    log:
        "logs/twin_record.log",
    benchmark:
        "benchmarks/twin_record.tsv"
    conda:
        "../envs/afa.yaml"
    threads: 1
    resources:
        mem_mb=4000,
        runtime=60,
    params:
        code=code_hash("twin_record.py"),
        root=lambda w, output: os.path.dirname(os.path.dirname(output[0])),
        twin=config["twin"],
    script:
        "../scripts/twin_record.py"


rule twin_import:
    """The twin's recorded episodes in the demos layout, through the real branch's importer."""
    input:
        "results/twin/so101_twin/meta/info.json",
    output:
        "results/demos/{twin_split}.h5",
    log:
        "logs/twin_import/{twin_split}.log",
    wildcard_constraints:
        twin_split=TWIN_SPLIT_RE,
    conda:
        "../envs/afa.yaml"
    threads: 1
    resources:
        mem_mb=4000,
        runtime=30,
    params:
        code=code_hash("real_import.py"),
        real=twin_import_params,
    script:
        "../scripts/real_import.py"


use rule features as twin_features with:
    output:
        "results/features/{pvr}/{task}.h5",
    log:
        "logs/features/{pvr}/{task}.log",
    benchmark:
        "benchmarks/features/{pvr}/{task}.tsv"
    wildcard_constraints:
        task=TWIN_SPLIT_RE,


use rule real_train as twin_train with:
    log:
        "logs/twin_train/{pvr}/{pooling}/{real}.log",
    benchmark:
        "benchmarks/twin_train/{pvr}/{pooling}/{real}.tsv"
    wildcard_constraints:
        real=TWIN_NAME,


rule twin_eval:
    """Closed-loop rollouts of every seed's policy in one domain, through the deploy loop."""
    input:
        policies=lambda wc: [
            f"results/policies/{wc.pvr}/{wc.pooling}/{TWIN_NAME}/seed{s}/policy.pt"
            for s in SEEDS
        ],
    output:
        csv="results/twin/eval/{pvr}/{pooling}/{domain}.csv",
        strip="results/twin/strips/{pvr}/{pooling}/{domain}.png",
    log:
        "logs/twin_eval/{pvr}/{pooling}/{domain}.log",
    benchmark:
        "benchmarks/twin_eval/{pvr}/{pooling}/{domain}.tsv"
    wildcard_constraints:
        domain="id|distractors|lighting|ood",
    conda:
        "../envs/afa.yaml"
    threads: 1
    resources:
        mem_mb=4000,
        runtime=120,
    params:
        code=pooling_code_hash("twin_eval.py"),
        twin=config["twin"],
        weights_dir=config["weights_dir"],
    script:
        "../scripts/twin_eval.py"


rule twin_table:
    """Table II's layout from the twin's rollouts, the paper's numbers beside."""
    input:
        twin_eval_csvs(),
    output:
        md="reports/table_real_world.md",
        csv="reports/table_real_world.csv",
    log:
        "logs/twin_table.log",
    conda:
        "../envs/afa.yaml"
    params:
        code=code_hash("twin_table.py"),
        reps=config["twin"]["bootstrap_reps"],
    script:
        "../scripts/twin_table.py"
