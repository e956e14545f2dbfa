"""The numeric mode (afa.core.numerics) and the fingerprint (afa.core.fingerprint)."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from afa.core.fingerprint import fingerprint_markdown, golden_key, machine_key
from afa.core.numerics import PINNED, REQUIRED_FLAGS, apply_numeric_mode, cpu_flags, cpu_model, numeric_env

AVX2_CPU = frozenset({"sse4_2", *REQUIRED_FLAGS})
CPUINFO = (
    "processor\t: 0\nmodel name\t: AMD EPYC 7B13\nflags\t\t: fpu sse4_2 avx avx2 fma f16c\n\nprocessor\t: 1\n"
)


def test_cpuinfo_is_parsed():
    assert cpu_model(CPUINFO) == "AMD EPYC 7B13"
    assert cpu_flags(CPUINFO) == {"fpu", "sse4_2", "avx", "avx2", "fma", "f16c"}
    assert cpu_flags("") == frozenset()


def test_pinned_mode_sets_the_avx2_paths_of_every_library():
    nm = numeric_env("avx2", machine="x86_64", flags=AVX2_CPU, environ={})
    assert nm.pinned and nm.env == PINNED and not nm.notes
    assert nm.env["ATEN_CPU_CAPABILITY"] == "avx2" and nm.env["MKL_CBWR"] == "AVX2,STRICT"
    assert nm.env["ONEDNN_MAX_CPU_ISA"] == "AVX2" and "AVX512F" in nm.env["NPY_DISABLE_CPU_FEATURES"].split()
    assert "pinned (ATEN_CPU_CAPABILITY=avx2" in nm.summary()


def test_pinned_mode_replaces_the_shell_s_values_and_says_so():
    env = {"ATEN_CPU_CAPABILITY": "default", "MKL_CBWR": "AVX2,STRICT", "HOME": "/h"}
    nm = apply_numeric_mode("avx2", env) if numeric_env("avx2", environ={}).pinned else None
    if nm is None:
        pytest.skip("this machine cannot run the pinned mode")
    assert env["ATEN_CPU_CAPABILITY"] == "avx2" and env["HOME"] == "/h"
    assert nm.notes == ("ATEN_CPU_CAPABILITY=default in the environment replaced by avx2",)


def test_auto_leaves_the_environment_alone():
    env = {"ATEN_CPU_CAPABILITY": "default"}
    nm = apply_numeric_mode("auto", env)
    assert env == {"ATEN_CPU_CAPABILITY": "default"} and not nm.pinned and not nm.env


@pytest.mark.parametrize(
    ("machine", "flags", "why"),
    [("aarch64", frozenset({"asimd"}), "not x86-64"), ("x86_64", frozenset({"sse4_2", "avx"}), "lacks avx2")],
)
def test_pinned_mode_does_not_apply_where_the_cpu_cannot_run_it(machine, flags, why):
    nm = numeric_env("avx2", machine=machine, flags=flags, environ={})
    assert not nm.pinned and not nm.env and why in nm.summary()


def test_unknown_mode_names_the_valid_ones():
    with pytest.raises(ValueError, match=r"'avx512' is not valid; valid values: \['avx2', 'auto'\]"):
        numeric_env("avx512")


def test_machine_key_is_torch_free():
    code = "import sys; from afa.core.fingerprint import machine_key; machine_key('avx2'); print('torch' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"
    key = machine_key("avx2")
    assert {"machine", "cpu", "isa", "numerics", "packages"} <= set(key) and key["packages"]["torch"]


def test_pinned_variables_reach_torch_in_a_new_process():
    """What a job sees: the pinned environment decides ATen's kernels even where the shell asked for others."""
    if not numeric_env("avx2", environ={}).pinned:
        pytest.skip("this machine cannot run the pinned mode")
    env = dict(os.environ, ATEN_CPU_CAPABILITY="default")
    apply_numeric_mode("avx2", env)
    code = "import torch; print(torch.backends.cpu.get_cpu_capability())"
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "AVX2"


def test_fingerprint_of_a_job_names_what_decides_the_bits(tmp_path):
    env = dict(os.environ)
    apply_numeric_mode("avx2", env)
    code = (
        "import json, sys; from afa.core.fingerprint import write_fingerprint; "
        "write_fingerprint(sys.argv[1], sys.argv[2], 'avx2')"
    )
    subprocess.run(
        [sys.executable, "-c", code, str(tmp_path / "fp.json"), str(tmp_path / "fp.md")], env=env, check=True
    )
    fp = json.loads((tmp_path / "fp.json").read_text())
    assert fp["torch"] and fp["mkl"] and fp["onednn"] and fp["numpy"] and fp["mujoco"] and fp["hdf5"]
    assert set(golden_key(fp)) == {
        "machine",
        "pinned",
        "torch",
        "mkl",
        "onednn",
        "numpy",
        "mujoco",
        "mesa",
        "hdf5",
    }
    if fp["pinned"]:
        assert fp["aten_cpu_capability"] == "AVX2" and fp["env"]["MKL_CBWR"] == "AVX2,STRICT"
        assert "AVX512F" not in fp["numpy_simd_used"]
    md = (tmp_path / "fp.md").read_text()
    assert md == fingerprint_markdown(fp) and md.startswith("- Machine: ") and "Numeric mode" in md
    assert not list(tmp_path.glob("*.part"))
