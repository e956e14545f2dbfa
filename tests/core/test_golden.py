"""Golden hashes per stage (afa.core.golden): the comparison's logic, and the suite's tiny run against
tests/golden/tiny.json."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from afa.core.golden import STAGES, compare, read_golden, stage_hashes, write_golden

ROOT = Path(__file__).resolve().parents[2]
GOLDEN = ROOT / "tests" / "golden" / "tiny.json"
KEY = {"machine": "x86_64", "pinned": True, "torch": "2.11.0", "mkl": "2024.2", "onednn": "3.10.2",
       "numpy": "2.2.6", "mujoco": "3.3.0", "mesa": "22.3.6", "hdf5": "2.0.0"}  # fmt: skip
TABLE = "pvr,pooling,domain,iqm,ci_low,ci_high\nvit,afa,id,0.5,0.25,0.75\nvit,afa,lighting,0,0,0\n"


def _fake_run(root: Path, key: dict = KEY, table: str = TABLE) -> Path:
    files = {
        "results/demos/t.h5": b"demos",
        "results/features/vit/t.h5": b"features",
        "results/policies/vit/afa/t/seed0/policy.pt": b"policy",
        "results/policies/vit/afa/t/seed1/policy.pt": b"another seed: not a golden file",
        "results/eval/vit/afa/t/seed0/rollouts.csv": b"rollouts",
        "reports/table_success.csv": table.encode(),
        "reports/fig_results.pdf": b"%PDF stamped with a date",
    }
    for rel, data in files.items():
        (root / rel).parent.mkdir(parents=True, exist_ok=True)
        (root / rel).write_bytes(data)
    (root / "results/fingerprint.json").write_text(json.dumps(dict(key, cpu="some CPU")))
    return root


def test_stage_hashes_follow_the_dag_and_leave_out_figures(tmp_path):
    hashes = stage_hashes(_fake_run(tmp_path))
    assert list(hashes) == [s for s, _ in STAGES]
    assert list(hashes["policies"]) == ["results/policies/vit/afa/t/seed0/policy.pt"]  # the first seed only
    assert list(hashes["tables"]) == ["reports/table_success.csv"]


def test_the_first_stage_that_differs_is_named(tmp_path):
    golden = write_golden(_fake_run(tmp_path / "a"), tmp_path / "golden.json")
    assert compare(tmp_path / "a", golden).ok
    b = _fake_run(tmp_path / "b")
    (b / "results/features/vit/t.h5").write_bytes(b"other bits")
    (b / "results/eval/vit/afa/t/seed0/rollouts.csv").write_bytes(b"other rollouts")  # downstream: not named
    result = compare(b, read_golden(tmp_path / "golden.json"))
    assert result.exact and not result.ok and result.first_stage == "features"
    assert result.differing == {"results/features/vit/t.h5": "differs"}
    assert "first stage that differs: features" in result.message()


def test_another_golden_key_falls_back_to_the_intervals(tmp_path):
    golden = write_golden(_fake_run(tmp_path / "a"), tmp_path / "golden.json")
    other = dict(KEY, machine="aarch64", pinned=False)
    inside = _fake_run(tmp_path / "b", other, TABLE.replace("0.5,0.25,0.75", "0.7,0.5,0.9"))
    (inside / "results/features/vit/t.h5").write_bytes(b"other bits")  # not compared: another machine
    result = compare(inside, golden)
    assert not result.exact and result.ok and set(result.key_diff) == {"machine", "pinned"}
    assert "not comparable bit for bit (machine 'x86_64' (golden) vs 'aarch64' (this run)" in result.message()
    outside = _fake_run(tmp_path / "c", other, TABLE.replace("0.5,0.25,0.75", "1,1,1"))
    result = compare(outside, golden)
    assert not result.ok and result.cells_outside == {"vit/afa/id": "IQM 1 outside the golden [0.25, 0.75]"}


def test_golden_file_covers_every_stage():
    golden = read_golden(GOLDEN)
    assert set(golden["stages"]) == {s for s, _ in STAGES} and all(golden["stages"].values())
    assert golden["key"]["pinned"] is True and golden["cells"]


@pytest.mark.e2e
def test_tiny_run_is_the_golden_run(tiny_run):
    """The suite's tiny run against tests/golden/tiny.json: byte for byte, stage by stage, where the machine's
    golden key matches (x86-64 with AVX2 under the pinned mode, the same library versions); elsewhere each
    success cell within the golden interval. A change meant to move the bits remakes the file:
    `python -m afa.core.golden write RUN_DIR tests/golden/tiny.json` on a tiny run."""
    run, res = tiny_run
    assert res.returncode == 0, res.stderr[-3000:]
    result = compare(run, read_golden(GOLDEN))
    print(result.message())
    assert result.ok, result.message()
