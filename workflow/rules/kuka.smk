# The simulated KUKA LBR iiwa 14 planar-pushing twin, Table II's second column (docs/kuka.md):
#   snakemake --cores 2 kuka --configfile config/kuka-push.yaml
# The shared record -> import -> features -> train -> eval -> table rules are tabletop.smk's (world kuka);
# here: the targets, Table II with both columns and the Fig. 7 counterpart.


localrules:
    kuka,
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
