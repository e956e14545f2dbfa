"""What a rerun recomputes: code edits, added seeds, settings that change nothing, one PVR's partial rerun.

Every test dry-runs the real workflow (a copy of this repository, so its code can be edited) on the tiny
config against a completed run's metadata. The completed run is recorded with ``snakemake --touch``: every
output exists (empty) and every job's params, code and input are recorded exactly as after a real run, so
the job counts below are those a real run would rerun, in seconds instead of minutes.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from dry_run import job_counts

ROOT = Path(__file__).resolve().parents[1]
COPIED = ["Snakefile", "config.yaml", "afa", "workflow", "config", "resources", "profiles"]
TINY = ["--configfile", "tests/config/tiny.yaml"]
# each test plans or runs the tiny DAG in a copy of the repository: 10-50 s apiece on 2 cores
pytestmark = pytest.mark.slow


class Repo:
    """A copy of the repository with a run folder of the tiny config whose every job is recorded as done."""

    def __init__(self, root: Path):
        self.src = root / "repo"
        self.run_dir = root / "run"
        self.src.mkdir()
        for name in COPIED:
            path = ROOT / name
            if path.is_symlink():
                os.symlink(os.readlink(path), self.src / name)
            elif path.is_dir():
                shutil.copytree(path, self.src / name, ignore=shutil.ignore_patterns("__pycache__"))
            else:
                shutil.copy2(path, self.src / name)
        (self.src / "tests" / "config").mkdir(parents=True)
        shutil.copy2(ROOT / "tests/config/tiny.yaml", self.src / "tests/config/tiny.yaml")
        self.run_dir.mkdir()
        shutil.copytree(self.src / "tests", self.run_dir / "tests")

    def snakemake(self, *args: str, timeout: int = 180) -> subprocess.CompletedProcess:
        env = dict(os.environ, PYTHONPATH=str(self.src), MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"))
        env.pop("SNAKEMAKE_PROFILE", None)
        return subprocess.run(
            [sys.executable, "-m", "snakemake", "--snakefile", str(self.src / "Snakefile"), *args],
            cwd=self.run_dir,
            env=env,
            capture_output=True,
            text=True,
            timeout=timeout,
        )

    def complete(self, *config: str) -> None:
        """Record a finished run: create every output (empty), then --touch every job."""
        res = self.snakemake("--summary", *TINY, *config)
        assert res.returncode == 0, res.stderr[-3000:]
        for line in res.stdout.splitlines()[1:]:
            path = self.run_dir / line.split("\t")[0]
            path.parent.mkdir(parents=True, exist_ok=True)
            if path.suffix:
                path.touch()
            else:  # a directory() output (a LeRobot dataset or checkpoint folder): every file output has a suffix
                path.mkdir(exist_ok=True)
        res = self.snakemake("--touch", "--forceall", "--cores", "1", *TINY, *config)
        assert res.returncode == 0, res.stderr[-3000:]

    def planned(self, *args: str) -> dict[str, int]:
        """Job counts of a dry run (empty when nothing is to be done)."""
        res = self.snakemake("-n", *TINY, *args)
        assert res.returncode == 0, res.stderr[-3000:]
        if "Nothing to be done" in res.stdout + res.stderr:
            return {}
        return job_counts(res.stdout)

    def edit(self, rel: str, old: str, new: str) -> str:
        path = self.src / rel
        text = path.read_text()
        assert old in text, f"{old!r} not in {rel}"
        path.write_text(text.replace(old, new, 1))
        return text


@pytest.fixture(scope="module")
def repo(tmp_path_factory):
    r = Repo(tmp_path_factory.mktemp("rerun"))
    r.complete()
    assert r.planned() == {}
    return r


def _restore(repo: Repo, rel: str, text: str) -> None:
    (repo.src / rel).write_text(text)
    assert repo.planned() == {}


def test_comment_and_docstring_edits_rerun_nothing(repo):
    rel = "afa/evaluation/evaluate.py"
    text = repo.edit(
        rel,
        "\nfrom afa.core.config import EvalConfig\n",
        "\n# a new comment\n\n\nfrom afa.core.config import EvalConfig  # why\n",
    )
    try:
        assert repo.planned() == {}
        path = repo.src / rel
        first = path.read_text().index('"""', 10)  # a docstring of the module's body changed
        path.write_text(path.read_text()[:first] + " (reworded)" + path.read_text()[first:])
        assert repo.planned() == {}
    finally:
        _restore(repo, rel, text)


def test_editing_evaluate_reruns_evaluation_and_its_downstream_only(repo):
    text = repo.edit(
        "afa/evaluation/evaluate.py",
        "\nfrom afa.core.config import EvalConfig\n",
        "\nfrom afa.core.config import EvalConfig\n\nCHANGED = 1\n",
    )
    try:
        counts = repo.planned()
        # 2 PVRs x 4 poolings x 2 seeds, the LeRobot baseline's 2 seeds (its evaluation shares the failure check
        # and the frames strip of evaluate.py), then the success table/figure and the correlations that read it
        assert counts == {"evaluate": 16, "baseline_evaluate": 2, "report": 1, "analysis_report": 1, "all": 1,
                          "total": 21}
    finally:
        _restore(repo, "afa/evaluation/evaluate.py", text)


def test_editing_one_pooling_reruns_that_poolings_policies_only(repo):
    rel = "afa/policy/pooling/spatial_softmax.py"
    text = repo.edit(rel, "\nimport torch\n", "\nimport torch\n\nCHANGED = 1\n")
    try:
        counts = repo.planned()
        # ss: 2 PVRs x 2 seeds trained and evaluated; it has no attention, so no metrics job
        # (table_pvrs reads the pooling registry through afa.report.tables)
        assert counts == {
            "train": 4,
            "evaluate": 4,
            "report": 1,
            "analysis_report": 1,
            "table_pvrs": 1,
            "all": 1,
            "total": 12,
        }
    finally:
        _restore(repo, rel, text)


def test_editing_shared_training_code_reruns_every_policy(repo):
    text = repo.edit("afa/policy/seeds.py", "\nimport torch\n", "\nimport torch\n\nCHANGED = 1\n")
    try:
        counts = repo.planned()
        assert counts["train"] == 16 and counts["evaluate"] == 16 and "features" not in counts
        assert counts["attention_metrics"] == 4  # the afa policies' metrics read the retrained policies
    finally:
        _restore(repo, "afa/policy/seeds.py", text)


def test_adding_a_seed_trains_and_evaluates_that_seed_only(repo):
    counts = repo.planned("--config", "seeds=[0, 1, 2]")
    # the new seed of 2 PVRs x 4 poolings and of the LeRobot baseline; its metrics for global and afa; the reports
    assert counts["train"] == 8 and counts["evaluate"] == 8 and counts["attention_metrics"] == 4
    assert counts["baseline_train"] == 1 and counts["baseline_evaluate"] == 1
    assert counts["total"] == 8 + 8 + 4 + 2 + 3


def test_settings_that_change_no_output_rerun_nothing(repo):
    assert repo.planned("--config", "evaluate={n_envs: 3}") == {}
    assert repo.planned("--config", "train={multi_seed: false}") == {}
    # a setting that changes results does rerun
    assert repo.planned("--config", "evaluate={max_steps: 7}")["evaluate"] == 16


def test_rerun_one_pvr_leaves_the_other_pvrs_alone(repo):
    """README "Usage" (rerun everything of one PVR): everything of one PVR, then the reports over all PVRs."""
    # the README's command, with the shell's expansion of its globs written out
    forced = [
        "results/features/efficientnet_lite0/button-press-wall-v3.h5",
        "results/analysis/features/efficientnet_lite0/button-press-wall-v3.h5",
    ]
    res = repo.snakemake("-n", *TINY, "--forcerun", *forced)
    assert res.returncode == 0, res.stderr[-3000:]
    # 1 of 2 feature caches, 8 of 16 policies and evaluations, 4 of 8 metrics; the reports over both PVRs
    assert job_counts(res.stdout) == {
        "features": 1,
        "frame_features": 1,
        "train": 8,
        "evaluate": 8,
        "attention_metrics": 4,
        "report": 1,
        "analysis_report": 1,
        "all": 1,
        "total": 25,
    }
    assert "wildcards: pvr=random_vit_t16" not in res.stdout


def test_the_default_profile_loads(repo):
    res = repo.snakemake("-n", *TINY)
    assert (
        f"Using workflow specific profile {repo.src}/profiles/default for setting" in res.stdout + res.stderr
    )
    res = repo.snakemake("-n", *TINY, "--workflow-profile", "none")
    assert "profiles/default" not in res.stdout + res.stderr


def test_after_kill_9_unlock_then_the_same_command_finishes(repo):
    """docs/faults.md "After a kill": a killed run leaves a lock; --unlock once, then the same command."""
    import signal
    import time

    cmd = ["--cores", "1", *TINY, "--forcerun", "table_pvrs", "--", "reports/table_pvrs.md"]
    env = dict(os.environ, PYTHONPATH=str(repo.src), MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"))
    proc = subprocess.Popen(
        [sys.executable, "-m", "snakemake", "--snakefile", str(repo.src / "Snakefile"), *cmd],
        cwd=repo.run_dir,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    locks = repo.run_dir / ".snakemake" / "locks"
    deadline = time.monotonic() + 120
    while not (locks.is_dir() and any(locks.iterdir())) and time.monotonic() < deadline:
        time.sleep(0.2)
    os.killpg(proc.pid, signal.SIGKILL)  # the run and the job it started
    proc.wait(timeout=30)
    assert any(locks.iterdir()), "no lock to test: the run finished before it was killed"

    res = repo.snakemake(*cmd)
    assert res.returncode != 0 and "--unlock" in res.stdout + res.stderr
    assert repo.snakemake("--unlock", *TINY).returncode == 0
    res = repo.snakemake(*cmd)
    assert res.returncode == 0, res.stderr[-3000:]
    assert (repo.run_dir / "reports/table_pvrs.md").stat().st_size > 0  # written by the job, not empty
