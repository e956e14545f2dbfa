# afa: robust visuomotor policies from frozen vision models (Attentive Feature Aggregation).
#   snakemake --cores 2                       default config.yaml, end to end (offline, laptop CPU)
#   snakemake -n --configfile config/paper.yaml   the paper's full grid
from snakemake.utils import min_version

min_version("9.0")


configfile: "config.yaml"


report: "workflow/report/workflow.rst"


include: "workflow/rules/common.smk"
include: "workflow/rules/resources.smk"
include: "workflow/rules/preflight.smk"
include: "workflow/rules/demos.smk"
include: "workflow/rules/weights.smk"
include: "workflow/rules/features.smk"
include: "workflow/rules/train.smk"
include: "workflow/rules/evaluate.smk"
include: "workflow/rules/analysis.smk"
include: "workflow/rules/report.smk"
include: "workflow/rules/lerobot.smk"
include: "workflow/rules/baselines.smk"
include: "workflow/rules/twin.smk"
include: "workflow/rules/kuka.smk"
include: "workflow/rules/fingerprint.smk"


rule all:
    default_target: True
    input:
        final_targets(),
