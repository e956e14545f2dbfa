# SLURM cluster with GPUs, through Snakemake's SLURM executor plugin
# (pip install snakemake-executor-plugin-slurm; installed by tools/install.sh):
#   snakemake --profile workflow/profiles/slurm --configfile config/paper.yaml reports/fig_results.pdf
# Set your account/partition below or with --default-resources slurm_account=... slurm_partition=...
executor: slurm
jobs: 200
latency-wait: 60
retries: 1
printshellcmds: true
show-failed-logs: true
rerun-incomplete: true
default-resources:
  mem_mb: 4000
  runtime: 30
  slurm_partition: gpu
# GPU rules: features, train, evaluate, attention_metrics declare gpu=1 in the rules; CPU-only stages
# (demos, frames, reports) override it here so they never hold a GPU.
set-resources:
  demos:
    gpu: 0
    slurm_partition: cpu
    cpus_per_task: 2
  analysis_frames:
    gpu: 0
    slurm_partition: cpu
  fig_scenes:
    gpu: 0
    slurm_partition: cpu
  features:
    cpus_per_task: 8
    mem_mb: 32000
  train:
    cpus_per_task: 4
  evaluate:
    cpus_per_task: 8
    mem_mb: 16000
# The grid's many short jobs: group each task's evaluations and metric jobs per PVR so one allocation
# runs several (one GPU, eight CPUs, eight concurrent jobs).
groups:
  evaluate: eval_group
  attention_metrics: metrics_group
group-components:
  eval_group: 8
  metrics_group: 16
