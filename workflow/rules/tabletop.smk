# The six rules every simulated tabletop twin shares (afa.sim.tabletop; docs/design.md "Tabletop worlds"),
# over the {world} wildcard (twin: the SO-101 pick and place, docs/twin.md; kuka: the KUKA pushing twin,
# docs/kuka.md): record (LeRobot's writer) -> import -> features -> training (the real branch's) -> closed-loop
# rollouts through afa.robots.deploy driving afa.robots.twin -> the world's Table II counterpart.


localrules:
    twin_table,


wildcard_constraints:
    world=WORLD_RE,


rule twin_record:
    """A world's expert demonstrations as a LeRobot v3.0 dataset (its cameras, its joint names, masks)."""
    output:
        "results/{world}/{dataset}/meta/info.json",
    log:
        "logs/{world}_record/{dataset}.log",
    benchmark:
        "benchmarks/{world}_record/{dataset}.tsv"
    wildcard_constraints:
        dataset=WORLD_DATASET_RE,
    conda:
        "../envs/afa.yaml"
    threads: 1
    resources:
        mem_mb=4000,
        runtime=60,
    params:
        code=code_hash("twin_record.py"),
        world=lambda w: w.world,
        root=lambda w, output: os.path.dirname(os.path.dirname(output[0])),
        cfg=world_keys("demos", "image_size", "demo_max_steps", "noise_deg", "video"),
    script:
        "../scripts/twin_record.py"


rule twin_import:
    """A world's recorded episodes in the demos layout, through the real branch's importer."""
    input:
        world_record_output,
    output:
        "results/demos/{split}.h5",
    log:
        "logs/twin_import/{split}.log",
    wildcard_constraints:
        split=WORLD_SPLIT_RE,
    conda:
        "../envs/afa.yaml"
    threads: 1
    resources:
        mem_mb=4000,
        runtime=30,
    params:
        code=code_hash("real_import.py"),
        real=world_import_params,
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
        task=f"({WORLD_SPLIT_RE})|({TWIN_SCENES_RE})",


use rule real_train as twin_train with:
    input:
        unpack(world_train_inputs),
    log:
        "logs/twin_train/{pvr}/{pooling}/{real}.log",
    benchmark:
        "benchmarks/twin_train/{pvr}/{pooling}/{real}.tsv"
    wildcard_constraints:
        real=WORLD_DATASET_RE,


rule twin_eval:
    """Closed-loop rollouts of every seed's policy in one domain, through the deploy loop."""
    input:
        policies=world_policies,
    output:
        csv="results/{world}/eval/{pvr}/{pooling}/{domain}.csv",
        strip="results/{world}/strips/{pvr}/{pooling}/{domain}.png",
    log:
        "logs/{world}_eval/{pvr}/{pooling}/{domain}.log",
    benchmark:
        "benchmarks/{world}_eval/{pvr}/{pooling}/{domain}.tsv"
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
        world=lambda w: w.world,
        cfg=world_keys("image_size", "rollouts", "max_steps"),
        weights_dir=config["weights_dir"],
    script:
        "../scripts/twin_eval.py"


rule twin_table:
    """A world's Table II counterpart from its rollouts, the paper's numbers beside."""
    input:
        world_table_inputs,
    output:
        md="reports/{table}.md",
        csv="reports/{table}.csv",
    log:
        "logs/{table}.log",
    wildcard_constraints:
        table="|".join(w["table"] for w in WORLDS.values()),
    conda:
        "../envs/afa.yaml"
    params:
        code=code_hash("twin_table.py"),
        world=lambda w: world_of_table(w.table),
        reps=lambda w: config[world_of_table(w.table)]["bootstrap_reps"],
    script:
        "../scripts/twin_table.py"
