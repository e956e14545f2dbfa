# The simulated SO-101 twin of the paper's real-world study (Table II in closed loop; docs/twin.md):
#   snakemake --cores 2 twin --configfile config/so101-twin.yaml
# record (LeRobot's writer) -> import -> features -> training (action normalisation) -> closed-loop
# rollouts through afa.robots.deploy driving afa.robots.twin -> reports/table_real_world.md


localrules:
    twin,
    twin_table,


rule twin:
    """The Table II counterpart from closed-loop rollouts on the twin, and the attention figure."""
    input:
        "reports/table_real_world.md",
        "reports/fig_attention_twin.pdf",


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
        twin=twin_keys("demos", "image_size", "demo_max_steps", "noise_deg", "video"),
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
        task=f"({TWIN_SPLIT_RE})|({TWIN_SCENES_RE})",


use rule real_train as twin_train with:
    input:
        unpack(twin_train_inputs),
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
        twin=twin_keys("image_size", "rollouts", "max_steps"),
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


rule twin_scenes:
    """The expert's frames in rollout 0 of a domain at the first seed (the strips' scene), as a demos file."""
    output:
        f"results/demos/{TWIN_NAME}-scenes-{{domain}}.h5",
    log:
        "logs/twin_scenes/{domain}.log",
    wildcard_constraints:
        domain="id|distractors|lighting|ood",
    conda:
        "../envs/afa.yaml"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        code=code_hash("twin_scenes.py"),
        twin=twin_keys("image_size", "camera", "attention_frames"),
        seed=SEEDS[0],
    script:
        "../scripts/twin_scenes.py"


rule fig_attention_twin:
    """PVR and PVR+AFA attention on the twin's scene frames (the paper's Fig. 6; a CNN PVR has no row of its own)."""
    input:
        policies=[
            f"results/policies/{pvr}/{pooling}/{TWIN_NAME}/seed{SEEDS[0]}/policy.pt"
            for pvr in PVRS
            for pooling in TWIN["poolings"]
        ],
        demos=[f"results/demos/{TWIN_NAME}-scenes-{d}.h5" for d in TWIN["domains"]],
        features=[
            f"results/features/{pvr}/{TWIN_NAME}-scenes-{d}.h5"
            for pvr in PVRS
            for d in TWIN["domains"]
        ],
    output:
        report(
            "reports/fig_attention_twin.pdf",
            caption="../report/fig_attention_twin.rst",
            category="SO-101 twin",
        ),
    log:
        "logs/fig_attention_twin.log",
    conda:
        "../envs/afa.yaml"
    params:
        code=code_hash("fig_attention_twin.py"),
        frames=TWIN["attention_frames"],
    script:
        "../scripts/fig_attention_twin.py"


rule twin_diagnostics:
    """The twin's diagnostic ladder (fit, closed loop on training layouts, privileged and proprioception-only
    policies, probes, sensitivity to the image): reports/twin_diagnostics.md."""
    input:
        unpack(twin_diagnostics_inputs),
    output:
        md="reports/twin_diagnostics.md",
        csv="reports/twin_diagnostics.csv",
        png="reports/twin_diagnostics.png",
    log:
        "logs/twin_diagnostics.log",
    benchmark:
        "benchmarks/twin_diagnostics.tsv"
    conda:
        "../envs/afa.yaml"
    threads: 1
    resources:
        mem_mb=8000,
        runtime=120,
    params:
        code=code_hash("twin_diagnostics.py"),
        train=config["train"],
        poolings=TWIN["poolings"],
        twin=twin_keys(
            "image_size", "max_steps", "demo_max_steps", "diagnostics_layouts"
        ),
        weights_dir=config["weights_dir"],
    script:
        "../scripts/twin_diagnostics.py"
