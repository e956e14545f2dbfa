"""AFA's hand-written kernels (``_QueryPool``) against the einsum formulation they replaced (issue 41).

The reference below is a verbatim copy of the module as it was before the kernels were rewritten (commit
02369cb): the same parameters, written with three einsums and autograd's own backward. The new module must
give the same pooled features, attention weights and parameter gradients at both token maps of the default
run's PVRs (EfficientNet-Lite0: C = 1280 on 7 x 7, 20 heads; ViT-Ti/16: C = 192 on 14 x 14, 3 heads), to
1e-5 relative in float32 and to 1e-12 in float64 (where only the summation order differs).
"""

from __future__ import annotations

import pytest
import torch

from afa.policy.pooling import AttentiveFeatureAggregation, create_pooling

MAPS = {"efficientnet_lite0": (1280, (7, 7)), "vit_t16": (192, (14, 14))}


def _einsum_reference(p: AttentiveFeatureAggregation, tokens: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """The formulation of commit 02369cb (``attention`` then ``pool``), copied."""
    nh, d, c = p.num_heads, p.head_dim, p.in_features
    q = p.query.view(nh, d)
    u = torch.einsum("hd,hdc->hc", q, p.key.weight.view(nh, d, c))
    qb = (q * p.key.bias.view(nh, d)).sum(-1)
    logits = (torch.einsum("...lc,hc->...hl", tokens, u) + qb[:, None]) * p.scale
    attn = torch.softmax(logits, dim=-1)
    pooled = torch.einsum("...hl,...lc->...hc", attn, tokens)
    out = torch.einsum("...hc,hdc->...hd", pooled, p.value.weight.view(nh, d, c)) + p.value.bias.view(nh, d)
    return out.flatten(-2), attn


def _loss(out: torch.Tensor, attn: torch.Tensor, target: torch.Tensor, attn_weight: float) -> torch.Tensor:
    # a loss through the pooled features, optionally through the attention weights too (the kernel's two outputs)
    return ((out - target) ** 2).mean() + attn_weight * (attn * torch.linspace(-1, 1, attn.shape[-1])).sum()


def _grads(p: torch.nn.Module, fn, tokens, target, attn_weight):
    p.zero_grad(set_to_none=True)
    out, attn = fn(p, tokens)
    _loss(out, attn, target, attn_weight).backward()
    return out.detach(), attn.detach(), {k: v.grad.clone() for k, v in p.named_parameters()}


@pytest.mark.parametrize("pvr", list(MAPS))
@pytest.mark.parametrize("dtype,tol", [(torch.float32, 1e-5), (torch.float64, 1e-12)])
@pytest.mark.parametrize("attn_weight", [0.0, 0.5])
def test_kernels_match_the_einsum_formulation(pvr, dtype, tol, attn_weight):
    c, grid = MAPS[pvr]
    torch.manual_seed(0)
    p = create_pooling("afa", c, grid, query_init_std=1.0).to(dtype)  # a peaked attention, not near uniform
    for prm in (p.key.bias, p.value.bias):
        torch.nn.init.normal_(prm, std=0.5)
    tokens = torch.randn(16, grid[0] * grid[1], c, dtype=dtype)
    target = torch.randn(16, p.out_features, dtype=dtype)
    new = _grads(p, lambda m, t: m.pool(t, t.mean(1)), tokens, target, attn_weight)
    ref = _grads(p, _einsum_reference, tokens, target, attn_weight)
    for got, want, what in ((new[0], ref[0], "pooled"), (new[1], ref[1], "attention")):
        torch.testing.assert_close(got, want, rtol=tol, atol=tol * float(want.abs().max()), msg=what)
    scale = max(float(g.abs().max()) for g in ref[2].values())
    for name, want in ref[2].items():
        # key.bias: its true gradient is 0 (q . b_K shifts every logit of a head alike); both are rounding noise
        atol = tol * (scale if name == "key.bias" else float(want.abs().max()))
        torch.testing.assert_close(new[2][name], want, rtol=tol, atol=atol, msg=name)
    assert float(ref[2]["query"].abs().max()) > 0  # the gradients compared are not all zero


def test_token_gradient_and_leading_dims():
    """Where the tokens do take a gradient (not in training), and tokens with extra leading dims or none."""
    torch.manual_seed(1)
    p = create_pooling("afa", 48, (3, 4), head_dim=16, query_init_std=1.0).double()
    tokens = torch.randn(2, 3, 12, 48, dtype=torch.float64, requires_grad=True)
    out, attn = p.pool(tokens, tokens.mean(-2))
    ref_out, ref_attn = _einsum_reference(p, tokens)
    torch.testing.assert_close(out, ref_out)
    torch.testing.assert_close(attn, ref_attn)
    (g_new,) = torch.autograd.grad(_loss(out, attn, torch.zeros_like(out), 0.3), tokens)
    (g_ref,) = torch.autograd.grad(_loss(ref_out, ref_attn, torch.zeros_like(out), 0.3), tokens)
    torch.testing.assert_close(g_new, g_ref)
    one, one_attn = p.pool(tokens[0, 0], tokens[0, 0].mean(0))  # (L, C): one frame, no batch dim
    torch.testing.assert_close(one, ref_out[0, 0])
    assert one_attn.shape == (p.num_heads, 12)


def test_stacked_seeds_vmap_through_the_kernels():
    """torch.func.vmap over stacked parameters (the stacked seed strategy) gives each seed's own gradient."""
    from torch.func import functional_call, grad, stack_module_state, vmap

    torch.manual_seed(2)
    mods = [create_pooling("afa", 32, (2, 4), head_dim=8, query_init_std=1.0).double() for _ in range(3)]
    params, buffers = stack_module_state(mods)
    base = mods[0]
    tokens = torch.randn(3, 5, 8, 32, dtype=torch.float64)

    def loss(prm, buf, tok):
        out = functional_call(base, (prm, buf), (tok, tok.mean(1)))
        return (out**2).mean()

    stacked = vmap(grad(loss))(params, buffers, tokens)
    for k, m in enumerate(mods):
        m.zero_grad(set_to_none=True)
        out, attn = _einsum_reference(m, tokens[k])
        (out**2).mean().backward()
        for name, prm in m.named_parameters():
            torch.testing.assert_close(stacked[name][k], prm.grad, atol=1e-12 * float(prm.grad.abs().max()) + 1e-15,
                                       rtol=1e-10)  # fmt: skip
