"""Registry, token layouts, preprocessing, attention maths and the random-init controls."""

from __future__ import annotations

import pytest
import torch

from afa.pvr import create_pvr, get_spec, list_pvrs
from afa.pvr.base import CLIP_MEAN, CLIP_STD, IMAGENET_MEAN, IMAGENET_STD

# name -> (embed_dim, grid, prefix tokens, heads); heads 0 = CNN (no attention)
LAYOUT = {
    **{n: (768, (14, 14), 1, 12) for n in ("mae", "vc1", "dino", "ibot", "vit", "clip")},
    "dinov2": (768, (16, 16), 1, 12),
    "dinov3": (768, (14, 14), 5, 12),
    **{n: (2048, (7, 7), 0, 0) for n in ("mocov2", "densecl", "swav", "vicregl", "vfs", "vip", "r3m")},
    "random_resnet50": (2048, (7, 7), 0, 0),
    "efficientnet_lite0": (1280, (7, 7), 0, 0),
    "efficientnet_lite1": (1280, (8, 8), 0, 0),  # 240 px, TF-"same" padding rounds 7.5 up
    "efficientnet_lite2": (1280, (9, 9), 0, 0),  # 260 px
    "random_vit_t16": (192, (14, 14), 1, 3),
}


def test_registry_has_the_papers_zoo():
    assert set(list_pvrs()) == set(LAYOUT)
    for name in list_pvrs():
        s = get_spec(name)
        assert s.label and s.arch and s.objective and s.data and s.source and s.licence
    assert get_spec("vip").robotics and get_spec("r3m").robotics and get_spec("vc1").robotics
    assert not get_spec("dino").robotics


# the paper's Table I: seven ViTs and seven ResNet-50s
PAPER_14 = ["mae", "vc1", "dino", "ibot", "dinov2", "vit", "clip",
            "mocov2", "densecl", "swav", "vicregl", "vfs", "vip", "r3m"]


def test_table_one_entries_additions_and_controls():
    assert [n for n in list_pvrs() if get_spec(n).in_paper == "Table I"] == PAPER_14
    assert get_spec("dinov3").in_paper == "addition"  # the paper uses it on the real robot only
    assert all(get_spec(f"efficientnet_lite{k}").in_paper == "addition" for k in range(3))
    assert get_spec("random_vit_t16").in_paper == "control"
    assert get_spec("ibot").data == "ImageNet-22k (14M)"  # Table I: "IN (14M)"


def test_paper_config_lists_the_papers_14():
    import yaml

    from afa.pvr.weights import MANIFEST

    cfg = yaml.safe_load((MANIFEST.parents[2] / "config" / "paper.yaml").read_text())
    assert cfg["pvrs"] == PAPER_14


def test_zoo_table_marks_additions():
    from afa.pvr import zoo_table_markdown

    rows = {line.split(" | ")[1]: line for line in zoo_table_markdown().splitlines()[2:]}
    assert "| addition |" in rows["`dinov3`"] and "| Table I |" in rows["`ibot`"]
    assert "| control |" in rows["`random_resnet50`"]
    assert "CenterCrop(224x224), always" in rows["`vc1`"]


def test_unknown_name_lists_known_ones():
    with pytest.raises(KeyError) as e:
        create_pvr("dinov9")
    assert "dinov9" in str(e.value) and "dinov2" in str(e.value) and "efficientnet_lite0" in str(e.value)


def test_duplicate_registration_raises():
    from afa.pvr import register_pvr

    with pytest.raises(ValueError, match="already registered"):
        register_pvr(get_spec("mae"))


@pytest.mark.parametrize("name", list(LAYOUT))
def test_token_layout(name, image, built):
    C, grid, prefix, heads = LAYOUT[name]
    pvr = built(name)
    assert (pvr.embed_dim, pvr.grid, pvr.num_prefix_tokens, pvr.num_heads) == (C, grid, prefix, heads)
    assert pvr.num_tokens == grid[0] * grid[1]
    assert pvr.has_attention == (heads > 0)
    assert not pvr.training and not any(p.requires_grad for p in pvr.parameters())
    out = pvr.encode(image[:, :112, :96])  # any input size: the PVR resizes to its own
    L = grid[0] * grid[1]
    assert out.global_feat.shape == (1, C) and out.tokens.shape == (1, L, C)
    assert torch.isfinite(out.tokens).all() and torch.isfinite(out.global_feat).all()
    if heads:
        assert out.attention.shape == (1, heads, L)
        # prefix tokens removed: what is left of the CLS row sums to at most 1
        assert (out.attention >= 0).all() and (out.attention.sum(-1) <= 1 + 1e-5).all()
    else:
        assert out.attention is None
        torch.testing.assert_close(out.global_feat, out.tokens.mean(1))  # channel average of the map


@pytest.mark.parametrize(
    "name,mean,std,scale",
    [("dino", IMAGENET_MEAN, IMAGENET_STD, 255.0), ("vit", (0.5,) * 3, (0.5,) * 3, 255.0),
     ("clip", CLIP_MEAN, CLIP_STD, 255.0), ("vip", None, None, 1.0), ("r3m", None, None, 1.0),
     ("mocov2", IMAGENET_MEAN, IMAGENET_STD, 255.0)],
)
def test_preprocessing(name, mean, std, scale, image, built):
    pvr = built(name)
    x = pvr.preprocess(image)
    ref = image.permute(0, 3, 1, 2).float() / scale
    if mean is not None:
        ref = (ref - torch.tensor(mean).view(1, 3, 1, 1)) / torch.tensor(std).view(1, 3, 1, 1)
    torch.testing.assert_close(x, ref)
    assert pvr.preprocessing["value_range"] == (255.0 if scale == 1.0 else 1.0)


@pytest.mark.parametrize("name", ["vip", "r3m"])
def test_0_255_models_receive_0_255(name, image, built):
    """R3M / VIP take 0-255 images; their own forward divides by 255 and normalises (ImageNet)."""
    pvr = built(name)
    seen = {}
    h = pvr.model.net.conv1.register_forward_pre_hook(lambda m, a: seen.setdefault("x", a[0].clone()))
    try:
        pvr.encode(image)
    finally:
        h.remove()
    m, s = torch.tensor(IMAGENET_MEAN).view(1, 3, 1, 1), torch.tensor(IMAGENET_STD).view(1, 3, 1, 1)
    torch.testing.assert_close(seen["x"], (image.permute(0, 3, 1, 2).float() / 255 - m) / s)
    assert pvr.preprocess(image).max() > 1.0


def test_attention_matches_explicit_softmax(image, built):
    """CLS-to-patch attention of the last block against q k^T / sqrt(d) computed by hand."""
    pvr = built("random_vit_t16")
    blk = pvr.model.blocks[-1]
    got = {}
    h = blk.norm1.register_forward_hook(lambda m, a, o: got.setdefault("h", o.clone()))
    try:
        out = pvr.encode(image)
    finally:
        h.remove()
    x = got["h"]  # (1, N, C) input of the last attention
    B, N, C = x.shape
    H = blk.attn.num_heads
    qkv = torch.nn.functional.linear(x, blk.attn.qkv.weight, blk.attn.qkv.bias).reshape(B, N, 3, H, C // H)
    q, k = qkv[:, :, 0].transpose(1, 2), qkv[:, :, 1].transpose(1, 2)  # (B, H, N, d)
    a = torch.softmax(q @ k.transpose(-1, -2) / (C // H) ** 0.5, dim=-1)
    torch.testing.assert_close(out.attention, a[:, :, 0, 1:], rtol=1e-4, atol=1e-6)


def test_vit_tokens_are_final_norm_outputs(image, built):
    pvr = built("random_vit_t16")
    with torch.inference_mode():
        feats = pvr.model.forward_features(pvr.preprocess(image))
    out = pvr.encode(image)
    assert torch.equal(out.global_feat, feats[:, 0]) and torch.equal(out.tokens, feats[:, 1:])


@pytest.mark.parametrize("name", ["random_vit_t16", "random_resnet50"])
def test_random_controls_are_labelled_and_deterministic(name, image, built):
    a, b = create_pvr(name), create_pvr(name, pretrained=False)
    assert a.random_init and "(random init)" in a.label and a.weights_sha256 is None
    assert torch.equal(a.encode(image).tokens, b.encode(image).tokens)


def test_any_entry_can_be_built_as_random_control():
    pvr = create_pvr("mocov2", pretrained=False)
    assert pvr.random_init and pvr.label == "MoCo v2 ResNet-50 (random init)"


def _tv_resize_crop(x, short, crop, interpolation):
    """torchvision's own Resize(short) + CenterCrop(crop) on a float (B, 3, H, W) tensor."""
    from torchvision.transforms import InterpolationMode
    from torchvision.transforms.v2 import functional as TF

    mode = {"bilinear": InterpolationMode.BILINEAR, "bicubic": InterpolationMode.BICUBIC}[interpolation]
    return TF.center_crop(TF.resize(x, [short], interpolation=mode, antialias=True), list(crop))


@pytest.mark.parametrize("hw", [(224, 224), (200, 300), (331, 257), (480, 480)])
def test_vc1_resize256_centercrop224_matches_torchvision(hw, built):
    """VC-1 (eai-vc vit_transforms): Resize(256, bicubic) + CenterCrop(224) always, then ImageNet mean/std."""
    g = torch.Generator().manual_seed(hw[0] * 1000 + hw[1])
    images = torch.randint(0, 256, (2, *hw, 3), dtype=torch.uint8, generator=g)
    pvr = built("vc1")
    ref = _tv_resize_crop(images.permute(0, 3, 1, 2).float(), 256, (224, 224), "bicubic") / 255.0
    ref = (ref - torch.tensor(IMAGENET_MEAN).view(1, 3, 1, 1)) / torch.tensor(IMAGENET_STD).view(1, 3, 1, 1)
    torch.testing.assert_close(pvr.preprocess(images), ref, rtol=1e-4, atol=1e-4)
    assert pvr.preprocessing["resize_short"] == 256 and pvr.preprocessing["resize_when"] == "always"


@pytest.mark.parametrize("name", ["vip", "r3m"])
@pytest.mark.parametrize("hw", [(224, 224), (240, 320), (480, 480)])
def test_r3m_vip_resize_only_non_224_input(name, hw, built):
    """R3M / VIP forward: Resize(256) + CenterCrop(224) unless the input already is 224 x 224."""
    g = torch.Generator().manual_seed(hw[1])
    images = torch.randint(0, 256, (2, *hw, 3), dtype=torch.uint8, generator=g)
    x = images.permute(0, 3, 1, 2).float()
    ref = x if hw == (224, 224) else _tv_resize_crop(x, 256, (224, 224), "bilinear")
    torch.testing.assert_close(built(name).preprocess(images), ref, rtol=1e-4, atol=1e-3)


def test_vip_divides_by_255_only_above_2_and_r3m_always(built):
    """VIP: ``if torch.max(obs) > 2.0: obs = obs / 255.0``; R3M divides always."""
    m, s = torch.tensor(IMAGENET_MEAN).view(1, 3, 1, 1), torch.tensor(IMAGENET_STD).view(1, 3, 1, 1)
    dark = torch.full((1, 3, 224, 224), 2.0)  # a batch whose maximum is 2
    for name, scaled in (("vip", False), ("r3m", True)):
        scaled_input = built(name).model
        seen = {}
        h = scaled_input.net.conv1.register_forward_pre_hook(lambda mod, a, seen=seen: seen.setdefault("x", a[0].clone()))
        try:
            scaled_input.forward_features(dark)
        finally:
            h.remove()
        expected = ((dark / 255.0 if scaled else dark) - m) / s
        torch.testing.assert_close(seen["x"], expected)
    assert built("vip").preprocessing["scale_rule"] == "if_max_above_2"
    assert built("r3m").preprocessing["scale_rule"] == "always"


@pytest.mark.parametrize("name,size", [("efficientnet_lite1", 240), ("efficientnet_lite2", 260)])
def test_efficientnet_lite_input_size_matches_torchvision_resize(name, size, image, built):
    from torchvision.transforms import InterpolationMode
    from torchvision.transforms.v2 import functional as TF

    pvr = built(name)
    ref = TF.resize(image.permute(0, 3, 1, 2).float(), [size, size], interpolation=InterpolationMode.BILINEAR,
                    antialias=True) / 255.0
    ref = (ref - 0.5) / 0.5  # TF's EfficientNet-Lite normalisation (timm tf_efficientnet_lite cfgs)
    torch.testing.assert_close(pvr.preprocess(image), ref, rtol=1e-4, atol=1e-4)


def test_preprocessing_is_recorded_for_the_feature_cache(built):
    d = built("vc1").preprocessing
    assert d["interpolation"] == "bicubic" and "eai-vc" in d["reference"] and "Resize(256)" in d["resize"]
    assert built("dino").preprocessing["resize_short"] is None  # whole frame at 224, no crop


def test_bad_preprocessing_is_refused():
    from afa.pvr import Preprocessing

    with pytest.raises(ValueError, match="interpolation"):
        Preprocessing(interpolation="nearest")
    with pytest.raises(ValueError, match="resize_short"):
        Preprocessing(resize_short=200)
