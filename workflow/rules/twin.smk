# The simulated SO-101 twin of the paper's real-world study (Table II in closed loop; docs/twin.md):
#   snakemake --cores 2 twin --configfile config/so101-twin.yaml
# The shared record -> import -> features -> train -> eval -> table rules are tabletop.smk's (world twin);
# here: the targets, the attention figure's scenes and figure, and the diagnostic ladder.


include: "tabletop.smk"


localrules:
    twin,


rule twin:
    """The Table II counterpart from closed-loop rollouts on the twin, and the attention figure."""
    input:
        "reports/table_real_world.md",
        "reports/fig_attention_twin.pdf",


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
