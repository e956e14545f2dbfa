"""Reading Snakemake's dry-run output, shared by the workflow tests."""

from __future__ import annotations


def job_counts(stdout: str) -> dict[str, int]:
    """The "Job stats" table of a dry run: rule -> number of jobs (with "total")."""
    lines = stdout.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("Job stats"))
    counts = {}
    for line in lines[start + 3 :]:
        parts = line.split()
        if len(parts) != 2 or not parts[1].isdigit():
            break
        counts[parts[0]] = int(parts[1])
    return counts
