"""The EGL device a job renders on (afa.sim.egl): the mapping from its allocation, case by case, and the
error when the chosen device cannot make a context."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from afa.sim.egl import EGLDeviceError, devices_constrained, egl_device_id, ensure_egl_device

UUIDS = {"GPU-1111aaaa-0000-0000-0000-000000000000": 0, "GPU-2222bbbb-0000-0000-0000-000000000000": 1,
         "GPU-3333cccc-0000-0000-0000-000000000000": 2, "MIG-4444dddd-0000-0000-0000-000000000000": 2}  # fmt: skip


def _id(env, constrained=False, uuids=UUIDS):
    return egl_device_id(env, constrained=constrained, uuids=uuids)[0]


def test_no_gpu_leaves_the_default():
    assert _id({}) is None
    assert _id({"CUDA_VISIBLE_DEVICES": ""}) is None
    assert _id({"CUDA_VISIBLE_DEVICES": "-1"}) is None
    assert _id({"CUDA_VISIBLE_DEVICES": "NoDevFiles"}) is None  # SLURM's value for a job without GPUs
    assert "no GPU" in egl_device_id({}, constrained=False)[1]


def test_one_gpu_is_its_physical_index_unless_constrained():
    assert _id({"CUDA_VISIBLE_DEVICES": "3"}) == 3
    assert _id({"CUDA_VISIBLE_DEVICES": "3"}, constrained=True) == 0
    # SLURM without ConstrainDevices: CUDA_VISIBLE_DEVICES and SLURM_JOB_GPUS are the physical index
    assert _id({"SLURM_JOB_GPUS": "2", "CUDA_VISIBLE_DEVICES": "2"}) == 2
    # with ConstrainDevices SLURM renumbers CUDA_VISIBLE_DEVICES from 0 and the EGL list holds only the job's GPU
    assert _id({"SLURM_JOB_GPUS": "2", "CUDA_VISIBLE_DEVICES": "0"}, constrained=True) == 0


def test_several_gpus_render_on_the_first():
    assert _id({"CUDA_VISIBLE_DEVICES": "5,2,7"}) == 5
    assert _id({"CUDA_VISIBLE_DEVICES": "5,2,7"}, constrained=True) == 0
    # a step's own GPUs come before the job's
    assert (
        _id({"SLURM_STEP_GPUS": "6,7", "SLURM_JOB_GPUS": "4,5,6,7", "CUDA_VISIBLE_DEVICES": "4,5,6,7"}) == 6
    )


def test_uuids_are_looked_up_in_the_node_table():
    assert _id({"CUDA_VISIBLE_DEVICES": "GPU-2222bbbb-0000-0000-0000-000000000000"}) == 1
    assert _id({"CUDA_VISIBLE_DEVICES": "GPU-3333"}) == 2  # a unique prefix, as CUDA accepts
    assert _id({"CUDA_VISIBLE_DEVICES": "MIG-4444dddd-0000-0000-0000-000000000000"}) == 2  # its parent GPU
    assert _id({"CUDA_VISIBLE_DEVICES": "GPU-2222bbbb-0000-0000-0000-000000000000"}, constrained=True) == 0
    with pytest.raises(EGLDeviceError, match="not the UUID of a GPU of this node"):
        _id({"CUDA_VISIBLE_DEVICES": "GPU-9999"})
    with pytest.raises(EGLDeviceError, match="neither a GPU index nor"):
        _id({"CUDA_VISIBLE_DEVICES": "gpu0"})


def test_an_explicit_choice_wins():
    assert _id({"MUJOCO_EGL_DEVICE_ID": "4", "CUDA_VISIBLE_DEVICES": "1"}, constrained=True) == 4


def test_constrained_is_a_device_file_that_cannot_be_opened(tmp_path):
    for name in ("nvidia0", "nvidia1", "nvidiactl", "nvidia-uvm"):
        (tmp_path / name).touch()
    pattern = str(tmp_path / "nvidia[0-9]*")
    assert not devices_constrained(pattern, can_open=lambda p: True)
    assert devices_constrained(pattern, can_open=lambda p: not p.endswith("nvidia1"))
    assert not devices_constrained(str(tmp_path / "none[0-9]*"))  # no GPU device files: nothing hidden


def test_ensure_sets_the_variable_only_for_egl():
    env = {"MUJOCO_GL": "egl", "CUDA_VISIBLE_DEVICES": "0"}
    assert ensure_egl_device(env) == 0 and env["MUJOCO_EGL_DEVICE_ID"] == "0"
    assert "CUDA_VISIBLE_DEVICES=0" in env["AFA_EGL_DEVICE_SOURCE"]
    env = {"MUJOCO_GL": "osmesa", "CUDA_VISIBLE_DEVICES": "1"}
    assert ensure_egl_device(env) is None and "MUJOCO_EGL_DEVICE_ID" not in env
    env = {"MUJOCO_GL": "egl"}
    assert ensure_egl_device(env) is None and "MUJOCO_EGL_DEVICE_ID" not in env


SCRIPT = """
import os
from afa.sim.metaworld import EnvConfig
import mujoco  # after afa.sim: the device is chosen
print("EGL", os.environ.get("MUJOCO_EGL_DEVICE_ID"))
from afa.sim.metaworld.env import VisuomotorEnv
env = VisuomotorEnv(EnvConfig(task="button-press-wall-v3", image_size=32))
env.reset("train", 0)
"""


def _run(**env):
    base = {
        k: v
        for k, v in os.environ.items()
        if not k.startswith(("MUJOCO_EGL", "AFA_EGL", "SLURM_", "CUDA_VIS"))
    }
    return subprocess.run([sys.executable, "-c", SCRIPT], env={**base, "MUJOCO_GL": "egl", **env},
                          capture_output=True, text=True, timeout=180)  # fmt: skip


def test_a_job_maps_its_allocation_before_mujoco_and_a_missing_device_is_a_clear_error():
    # a physical index this node does not have (Mesa's one EGL device here): mapped, then refused clearly
    res = _run(SLURM_JOB_GPUS="7", CUDA_VISIBLE_DEVICES="7")
    assert res.returncode != 0 and "EGL 7" in res.stdout, res.stderr[-3000:]
    lines = [ln for ln in res.stderr.splitlines() if ln.startswith("afa.sim.gl.GLBackendError")]
    assert lines and "EGL device 7 does not exist" in lines[0], res.stderr[-3000:]
    assert "MUJOCO_EGL_DEVICE_ID=7, from SLURM_JOB_GPUS=7 (physical index)" in res.stderr
    assert "AttributeError" not in res.stderr  # refused before a half-built renderer's destructor runs
