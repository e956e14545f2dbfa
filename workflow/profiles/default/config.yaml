# Local runs (picked up automatically by Snakemake). Resources live in the rules; this sets behaviour.
printshellcmds: true
show-failed-logs: true
rerun-incomplete: true
rerun-triggers: [mtime, params, input, code]
default-resources:
  mem_mb: 2000
  runtime: 30
