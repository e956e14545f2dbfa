"""LeRobot baselines: the trainer's command line, the backbone file under torchvision's own name, clear errors."""

from __future__ import annotations

import pytest

from afa.baselines.policies import (
    BASELINES,
    RESNET18_FILE,
    _torch_home,
    load_baseline,
    train_baseline,
    train_command,
)


def test_train_command_is_lerobots_trainer_offline(tmp_path):
    cmd = train_command(tmp_path / "button-press-wall-v3", "act", tmp_path / "out", steps=50, batch_size=4, seed=3,
                        policy_args={"chunk_size": 10, "use_vae": False, "crop_shape": None})  # fmt: skip
    assert cmd[1:3] == ["-m", "lerobot.scripts.lerobot_train"]
    assert "--policy.type=act" in cmd and "--dataset.repo_id=afa/button-press-wall-v3" in cmd
    assert "--policy.pretrained_backbone_weights=null" in cmd  # offline: the backbone trains from scratch
    assert {"--steps=50", "--batch_size=4", "--seed=3", "--wandb.enable=false", "--policy.push_to_hub=false",
            "--policy.chunk_size=10", "--policy.use_vae=false", "--policy.crop_shape=null"} <= set(cmd)  # fmt: skip
    with_weights = train_command(tmp_path, "diffusion", tmp_path, steps=1, batch_size=1, seed=0, pretrained_backbone=True)
    assert "--policy.type=diffusion" in with_weights
    assert "--policy.pretrained_backbone_weights=ResNet18_Weights.IMAGENET1K_V1" in with_weights
    assert set(BASELINES) == {"act", "diffusion"}


def test_unknown_baseline_and_missing_inputs_say_what_to_do(tmp_path):
    with pytest.raises(ValueError, match="unknown LeRobot baseline 'pi0'.*act"):
        train_command(tmp_path, "pi0", tmp_path, steps=1, batch_size=1, seed=0)
    with pytest.raises(ValueError, match=r"baselines.act has keys .* \['chunk'\].*chunk_size"):
        train_baseline(tmp_path, "act", tmp_path / "out", steps=1, batch_size=1, seed=0, task="t",
                       policy_args={"chunk": 10})  # fmt: skip
    with pytest.raises(FileNotFoundError, match="not a LeRobot dataset.*lerobot_export"):
        train_baseline(tmp_path / "nothing", "act", tmp_path / "out", steps=1, batch_size=1, seed=0, task="t")
    with pytest.raises(FileNotFoundError, match="resnet18-f37072fd.pth.*null"):
        _torch_home(tmp_path / "missing.pth", tmp_path)
    with pytest.raises(FileNotFoundError, match="not a LeRobot checkpoint.*baseline_train"):
        load_baseline(tmp_path)


def test_backbone_file_is_what_torchvision_loads_for_lerobots_default(tmp_path, monkeypatch):
    """The user's file, placed by _torch_home, is what torchvision's ResNet18_Weights.IMAGENET1K_V1 loads."""
    import torch
    import torchvision

    ref = torchvision.models.resnet18(weights=None).state_dict()
    src = tmp_path / "my-resnet18.pth"
    torch.save(ref, src)
    home = _torch_home(src, tmp_path)
    assert (home / "hub" / "checkpoints" / RESNET18_FILE).resolve() == src.resolve()
    monkeypatch.setenv("TORCH_HOME", str(home))
    model = torchvision.models.resnet18(weights=torchvision.models.ResNet18_Weights.IMAGENET1K_V1)  # no download
    for k, v in model.state_dict().items():
        assert torch.equal(v, ref[k]), k
