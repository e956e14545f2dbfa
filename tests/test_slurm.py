"""The SLURM path for real: a one-node cluster (tools/slurm-local.sh) runs the smallest DAG that still has
every rule kind of the tiny config (one PVR, two poolings, one seed: SMALL) through workflow/profiles/slurm,
the preflight first, its evaluations and metrics grouped, a job killed by SLURM in the middle of training,
and gives the outputs of the session's local tiny run (tests/conftest.py); a Snakemake process killed while
its job runs leaves nothing half-made that the next run trusts.

Runs only with AFA_TEST_SLURM=1 (it changes the system: as root it installs and starts SLURM's daemons and
munge and links /etc/slurm/slurm.conf; .ci/run opts in), and needs root (apt-get, the daemons) or a machine
where tools/slurm-local.sh can already start the cluster.
"""

from __future__ import annotations

import math
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from dry_run import job_counts

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "tools" / "slurm-local.sh"
PROFILE = ROOT / "workflow" / "profiles" / "slurm"
TINY = ROOT / "tests" / "config" / "tiny.yaml"
SNAKEMAKE = [sys.executable, "-m", "snakemake", "--snakefile", str(ROOT / "Snakefile")]
TASK = "button-press-wall-v3"
# The smallest sub-grid of the tiny config with every rule kind (attention metrics need global and afa):
# 22 jobs instead of 61; each of its jobs is one of the tiny run's, with the same wildcards and params.
SMALL = {"pvrs": ["random_vit_t16"], "poolings": ["global", "afa"], "seeds": [0]}

# Opt-in: as root, tools/slurm-local.sh installs Debian's slurmctld, slurmd, slurm-client and munge, starts the
# daemons and links /etc/slurm/slurm.conf, so the suite does that only when asked (.ci/run asks).
OPT_IN = "AFA_TEST_SLURM"
pytestmark = [
    pytest.mark.slurm,
    pytest.mark.skipif(
        os.environ.get(OPT_IN) != "1",
        reason=f"SLURM tests change the system (they install and start slurmctld, slurmd and munge and link "
        f"/etc/slurm/slurm.conf): opt in with {OPT_IN}=1",
    ),
    pytest.mark.skipif(
        os.geteuid() != 0 and shutil.which("sbatch") is None,
        reason="SLURM cannot run here: not root (tools/slurm-local.sh installs and starts it as root) "
        "and no SLURM binaries",
    ),
]


def _node_caps() -> str:
    """The profile's cluster= line with the caps set to this machine (the node of the local cluster)."""
    mem_mb = int(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2**20 * 0.9)
    return (
        f"cluster={{cpu_partition: cpu, gpu_partition: gpu, max_cpus: {os.cpu_count()}, max_mem_mb: {mem_mb}, "
        "preflight: true}"
    )


def _env() -> dict[str, str]:
    return dict(os.environ, MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"))


def _slurm(*args: str) -> str:
    return subprocess.run(args, capture_output=True, text=True, check=True, timeout=60).stdout


@pytest.fixture(scope="module")
def cluster():
    was_up = subprocess.run([str(SCRIPT), "status"], capture_output=True).returncode == 0
    res = subprocess.run([str(SCRIPT), "start"], capture_output=True, text=True, timeout=900)
    assert res.returncode == 0, res.stderr
    yield
    if not was_up:
        subprocess.run([str(SCRIPT), "stop"], capture_output=True, timeout=120)


@pytest.fixture(scope="module")
def local_run(tiny_run) -> Path:
    """The tiny config run locally: the session's shared run (tests/conftest.py)."""
    workdir, res = tiny_run
    assert res.returncode == 0, res.stderr[-4000:]
    return workdir


@pytest.fixture(scope="module")
def small_config(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("small") / "small.yaml"
    path.write_text(yaml.safe_dump(SMALL))
    return path


def _local_small_report(local_run: Path, small_config: Path, workdir: Path) -> Path:
    """The SMALL config's success table computed locally from the local run's own rollouts (a copy of the
    run with its times; only the report reruns)."""
    shutil.copytree(local_run / "results", workdir / "results", symlinks=True)
    res = subprocess.run(
        [*SNAKEMAKE, "--cores", "1", "--configfile", str(TINY), str(small_config), "--directory", str(workdir),
         "--rerun-triggers", "mtime", "--allowed-rules", "report", "--", "reports/table_success.csv"],
        capture_output=True, text=True, env=_env(), timeout=600,
    )  # fmt: skip
    assert res.returncode == 0, (res.stdout[-3000:], res.stderr[-3000:])
    return workdir


def _start_slurm_run(
    workdir: Path, *targets: str, small: Path | None = None
) -> tuple[subprocess.Popen, Path]:
    workdir.mkdir(parents=True, exist_ok=True)
    log = workdir / "snakemake.log"
    configs = [str(TINY), *([str(small)] if small else [])]
    proc = subprocess.Popen(
        [*SNAKEMAKE, "--profile", str(PROFILE), "--configfile", *configs, "--config", _node_caps(),
         "--directory", str(workdir), *targets],
        stdout=log.open("w"), stderr=subprocess.STDOUT, env=_env(), start_new_session=True,
    )  # fmt: skip
    return proc, log


def _run_id(log: Path, proc: subprocess.Popen, timeout: float = 300) -> str:
    """The SLURM run ID the executor gives every job as its name (squeue --name)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        m = re.search(r"SLURM run ID: (\S+)", log.read_text())
        if m:
            return m.group(1)
        assert proc.poll() is None, log.read_text()[-4000:]
        time.sleep(0.5)
    raise AssertionError(f"no SLURM run ID after {timeout} s:\n{log.read_text()[-4000:]}")


def _jobs(run_id: str) -> list[tuple[str, str, str]]:
    """(job id, state, comment) of this run's SLURM jobs; the comment names the rule or group."""
    out = _slurm("squeue", "--states=all", "--noheader", "--name", run_id, "--format=%i|%T|%k")
    return [tuple(line.split("|", 2)) for line in out.splitlines() if line.strip()]


def _wait_for_job(run_id, proc, log, comment_prefix, state="RUNNING", timeout=900):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        for job_id, job_state, comment in _jobs(run_id):
            if comment.startswith(comment_prefix) and job_state == state:
                return job_id
        assert proc.poll() is None, log.read_text()[-4000:]
        time.sleep(0.5)
    raise AssertionError(f"no {state} {comment_prefix} job after {timeout} s:\n{log.read_text()[-4000:]}")


def expected_slurm_jobs(workdir: Path, small: Path) -> tuple[int, dict[str, int]]:
    """(SLURM jobs of the SMALL run, its job counts), from its dry run: every cluster job outside a group
    is one, and the grouped ones go group-components to a job (the profile's groups)."""
    res = subprocess.run(
        [*SNAKEMAKE, "-n", "--forceall", "--configfile", str(TINY), str(small), "--config", _node_caps(),
         "--directory", str(workdir)],
        capture_output=True, text=True, env=_env(), timeout=300,
    )  # fmt: skip
    assert res.returncode == 0, res.stderr[-3000:]
    counts = job_counts(res.stdout)  # the Job stats table only (a job's "jobid: N" line is no rule)
    profile = yaml.safe_load((PROFILE / "config.yaml").read_text())
    local = {"all", "report", "table_pvrs", "analysis_report", "weights", "fetch_weight", "fingerprint"}
    groups: dict[str, int] = {}
    n = 0
    for rule, count in counts.items():
        if rule in local or rule == "total":
            continue
        group = profile["groups"].get(rule)
        if group is None:
            n += count
        else:
            groups[group] = groups.get(group, 0) + count
    return n + sum(math.ceil(c / profile["group-components"][g]) for g, c in groups.items()), counts


def _same_outputs(a: Path, b: Path, report: Path) -> None:
    """The SLURM run a's outputs are the local run b's: every policy, curve and rollout file, byte for byte
    (or tensor for tensor), and the success table that the same rollouts give locally (report)."""
    import torch

    assert (a / "reports/table_success.csv").read_bytes() == (
        report / "reports/table_success.csv"
    ).read_bytes()
    rollouts = sorted(p.relative_to(a) for p in (a / "results/eval").rglob("rollouts.csv"))
    assert len(rollouts) == 1 * 2 * 1 + 1  # PVRs x poolings x seeds of SMALL, and the LeRobot baseline's seed
    for rel in rollouts:
        assert (a / rel).read_bytes() == (b / rel).read_bytes(), rel
    baselines = sorted(p.relative_to(a) for p in (a / "results/baselines").rglob("model.safetensors"))
    assert len(baselines) == 1
    for rel in baselines:  # LeRobot's trainer, seeded, on one CPU thread: the same weights on the cluster
        assert (a / rel).read_bytes() == (b / rel).read_bytes(), rel
    policies = sorted(p.relative_to(a) for p in (a / "results/policies").rglob("policy.pt"))
    assert len(policies) == 1 * 2 * 1
    for rel in policies:
        sa = torch.load(a / rel, weights_only=True, map_location="cpu")["state_dict"]
        sb = torch.load(b / rel, weights_only=True, map_location="cpu")["state_dict"]
        assert sa.keys() == sb.keys(), rel
        for key in sa:
            assert torch.equal(sa[key], sb[key]), (rel, key)
        curve = rel.with_name("train_curve.csv")
        assert (a / curve).read_bytes() == (b / curve).read_bytes(), curve


def test_tiny_run_through_the_slurm_profile_equals_the_local_run(cluster, small_config, tmp_path, request):
    """Every rule kind of the tiny DAG through the profile, the preflight first; one training job is
    scancelled while it runs and the profile's retry reruns it; the outputs equal the local run's, and the
    grouping gives the expected number of SLURM jobs. The local run is asked for only at the end: another
    worker makes it meanwhile (tests/conftest.py ranks its users right after this file)."""
    expected, counts = expected_slurm_jobs(tmp_path / "dry", small_config)
    res = subprocess.run([*SNAKEMAKE, "-n", "--forceall", "--configfile", str(TINY), "--config", _node_caps(),
                          "--directory", str(tmp_path / "dry")], capture_output=True, text=True, env=_env(), timeout=300)  # fmt: skip
    assert (
        set(counts) == set(job_counts(res.stdout)) and "preflight" in counts
    )  # every rule kind of the tiny DAG
    proc, log = _start_slurm_run(tmp_path / "run", small=small_config)
    try:
        run_id = _run_id(log, proc)
        killed = _wait_for_job(run_id, proc, log, "rule_train")
        time.sleep(2)  # into the training loop
        _slurm("scancel", killed)
        proc.wait(timeout=3000)  # minutes on 2 idle cores; room for a shared machine
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGTERM)
            proc.wait(timeout=60)
    text = log.read_text()
    assert proc.returncode == 0, text[-6000:]
    jobs = _jobs(run_id)
    states = {job_id: state for job_id, state, _ in jobs}
    assert states[killed] == "CANCELLED", jobs
    # every job once, plus the resubmission of the cancelled one
    submitted = re.findall(r"has been submitted with SLURM jobid (\d+)", text)
    assert len(submitted) == len(jobs) == expected + 1, (expected, jobs)
    assert sum(comment.startswith("rule_assess") for _, _, comment in jobs) >= 1  # group jobs ran
    assert all(state == "COMPLETED" for job_id, state in states.items() if job_id != killed), jobs
    # the preflight ran on the cluster before the demos (its report is their input) and passed
    # (the profile's log names a cluster job by its submission and its end, not by a "rule x:" header)
    preflight_done = re.search(r"Finished jobid: \d+ \(Rule: preflight\)", text)
    first_demos = re.search(r"slurm_logs/rule_demos(_val)?/", text)
    assert preflight_done and first_demos and preflight_done.start() < first_demos.start(), text[-6000:]
    assert "6 of 6 checks passed" in (tmp_path / "run/results/preflight.txt").read_text()
    local_run = request.getfixturevalue("local_run")
    _same_outputs(
        tmp_path / "run", local_run, _local_small_report(local_run, small_config, tmp_path / "report")
    )
    assert not list((tmp_path / "run").rglob("*.tmp*"))


def _kill_snakemake_while(workdir: Path, target: str, rule: str) -> tuple[str, str]:
    """Start a profile run of target, SIGKILL Snakemake once rule's SLURM job runs; (run id, job id)."""
    proc, log = _start_slurm_run(workdir, target)
    try:
        run_id = _run_id(log, proc)
        job = _wait_for_job(run_id, proc, log, f"rule_{rule}")
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=60)
    return run_id, job


def _job_state(run_id: str, job: str) -> str:
    return {j: state for j, state, _ in _jobs(run_id)}[job]


def _wait_until_done(run_id: str, job: str, timeout: float = 300) -> str:
    deadline = time.monotonic() + timeout
    while (state := _job_state(run_id, job)) in ("PENDING", "RUNNING", "COMPLETING"):
        assert time.monotonic() < deadline, _jobs(run_id)
        time.sleep(0.5)
    return state


def _dry_run(workdir: Path, target: str, *args: str) -> str:
    res = subprocess.run(
        [*SNAKEMAKE, "-n", "--profile", str(PROFILE), "--configfile", str(TINY), "--config", _node_caps(),
         "--directory", str(workdir), target, *args],
        capture_output=True, text=True, env=_env(), timeout=300,
    )  # fmt: skip
    assert res.returncode == 0, res.stderr[-3000:]
    return res.stdout


def test_killed_snakemake_then_killed_job_leaves_nothing_the_next_run_trusts(cluster, tmp_path):
    """SIGKILL Snakemake while its demos job writes, then scancel the orphaned job (what the README says
    to do): no demos file exists under its real name; after `--unlock` (the killed process left its lock)
    the next run schedules the job and completes it."""
    target = f"results/demos/{TASK}.h5"
    run_id, job = _kill_snakemake_while(tmp_path, target, "demos")
    time.sleep(5)  # the orphan writes its episodes to a temporary file meanwhile
    _slurm("scancel", job)
    assert _wait_until_done(run_id, job) == "CANCELLED"
    assert not (tmp_path / target).exists()
    assert "rule demos:" in _dry_run(tmp_path, target)
    _dry_run(tmp_path, target, "--unlock")
    proc, log = _start_slurm_run(tmp_path, target)
    assert proc.wait(timeout=900) == 0, log.read_text()[-4000:]
    assert (tmp_path / target).stat().st_size > 0


def test_killed_snakemake_orphan_that_finishes_wrote_the_uninterrupted_output(cluster, local_run, tmp_path):
    """SIGKILL Snakemake while its job runs and let the orphaned job finish: the file it leaves is whole
    (written under a temporary name, then renamed) and equals the uninterrupted local run's, so the next
    run may trust it."""
    target = "reports/textures.png"
    run_id, job = _kill_snakemake_while(tmp_path, target, "textures")
    assert _wait_until_done(run_id, job) == "COMPLETED"
    assert (tmp_path / target).read_bytes() == (local_run / target).read_bytes()
    assert "Nothing to be done" in _dry_run(tmp_path, target)
