# SLURM cluster, through Snakemake's SLURM executor plugin (snakemake-executor-plugin-slurm, installed by
# tools/install.sh):
#   snakemake --profile workflow/profiles/slurm --configfile config/paper.yaml
# What you set for your cluster is the `cluster=` line below, and only there: the partitions, the account
# (add `account: NAME`; without it jobs go without -A) and the size of your smallest node, to which every
# job's request is capped (add `max_cpus: N, max_mem_mb: MB, max_runtime: MINUTES`; see
# workflow/rules/resources.smk and the `cluster` section of workflow/schemas/config.schema.yaml).
# --config on the command line replaces this line: put other config keys in a --configfile instead.
# `preflight: true` makes the run's first job `python -m afa.doctor` on a GPU-partition node (rule preflight,
# workflow/rules/preflight.smk): the demos wait for it, and a failure names its fix before any real job.
config:
  - "cluster={cpu_partition: cpu, gpu_partition: gpu, preflight: true}"
executor: slurm
jobs: 200
# Job status without an accounting database: `squeue` sees finished jobs for MinJobAge seconds (set it to
# >= 3600 in slurm.conf; the plugin falls back to sacct below 120 s). With slurmdbd, `sacct` is the more
# robust choice (it keeps every job): change this to sacct.
slurm-status-command: squeue
# first status poll after 5 s instead of the plugin's 40 s (the dead time at start and at shutdown)
slurm-init-seconds-before-status-checks: 5
latency-wait: 60
# a job killed by SLURM (node failure, scancel, time or memory limit) is resubmitted once, with more memory
# and minutes (workflow/rules/resources.smk)
retries: 1
printshellcmds: true
show-failed-logs: true
rerun-incomplete: true
rerun-triggers: [mtime, params, input, code]
# The grid's many short jobs: the evaluations and attention metrics of every (PVR, pooling, task, seed)
# form the group `assess`, and eight of them share one allocation, run one after another. Snakemake sizes a
# group job by summing the requests of the jobs it may run side by side and capping them by the `resources`
# below: every grouped job asks one `group_slot` (and the evaluations one `gpu`), so a group job asks for
# the CPUs and memory of its largest member, one GPU, and the sum of its members' minutes. Without the
# slot, the metrics (no GPU) would all run beside one evaluation and the group would ask for their summed
# CPUs and memory, more than one node has (sbatch refuses it). Both resources are local: they limit what
# runs at once inside one group job, never how many jobs the cluster runs.
groups:
  evaluate: assess
  attention_metrics: assess
group-components:
  assess: 8
set-resource-scopes:
  gpu: local
  group_slot: local
resources:
  gpu: 1
  group_slot: 1
