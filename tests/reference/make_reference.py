#!/usr/bin/python3
"""Reference loss and gradients for the whole-model tests of core/nn.

Builds a small pre-norm transformer and a small Perceiver out of torch.nn.functional
calls, with parameters named exactly as wla3::nn names them, runs forward + backward in
float64 on float32-representable inputs, and writes every input, parameter and gradient
to a text file that tests/unit/core/nn/reference_model_test.cc reads.

Regenerate with Debian's PyTorch (python3-torch):
    /usr/bin/python3 tests/reference/make_reference.py tests/reference

File format, one tensor per record:
    tensor <name> <rank> <dim0> ... <dimN-1>
    <numel values, space separated>
Parameters are named as in the C++ model; their gradients are "grad:<name>"; "loss" is
a rank-0 tensor.
"""
import sys

import torch
import torch.nn.functional as F

torch.manual_seed(20261212)
DT = torch.float64


def f32(t):
    # Values exactly representable in float32, so both sides start from equal inputs.
    return t.to(torch.float32).to(DT)


class Params:
    def __init__(self):
        self.tensors = {}

    def add(self, name, shape, kind="normal", scale=0.2):
        if kind == "ones":
            v = 1.0 + 0.1 * torch.randn(*shape)
        elif kind == "zeros":
            v = 0.05 * torch.randn(*shape)
        else:
            v = scale * torch.randn(*shape)
        t = f32(v).requires_grad_(True)
        self.tensors[name] = t
        return t

    def __getitem__(self, name):
        return self.tensors[name]


def linear(p, prefix, inp, out):
    p.add(prefix + ".weight", (out, inp))
    p.add(prefix + ".bias", (out,), "zeros")


def layer_norm_params(p, prefix, d):
    p.add(prefix + ".weight", (d,), "ones")
    p.add(prefix + ".bias", (d,), "zeros")


def ln(p, prefix, x):
    return F.layer_norm(x, (x.shape[-1],), p[prefix + ".weight"], p[prefix + ".bias"], 1e-5)


def lin(p, prefix, x):
    return F.linear(x, p[prefix + ".weight"], p[prefix + ".bias"])


def attention(q, k, v, heads, keep):
    b, sq, d = q.shape
    sk = k.shape[1]
    dh = d // heads
    q = q.view(b, sq, heads, dh).transpose(1, 2)
    k = k.view(b, sk, heads, dh).transpose(1, 2)
    v = v.view(b, sk, heads, dh).transpose(1, 2)
    scores = q @ k.transpose(-1, -2) / dh ** 0.5
    if keep is not None:  # keep: [B, 1, Sk]
        scores = scores.masked_fill(keep[:, None, :, :] == 0, float("-inf"))
    out = torch.softmax(scores, dim=-1) @ v
    return out.transpose(1, 2).reshape(b, sq, d)


def block_params(p, prefix, d, ratio):
    layer_norm_params(p, prefix + ".ln1", d)
    linear(p, prefix + ".attn.qkv", d, 3 * d)
    linear(p, prefix + ".attn.out", d, d)
    layer_norm_params(p, prefix + ".ln2", d)
    linear(p, prefix + ".mlp.fc1", d, ratio * d)
    linear(p, prefix + ".mlp.fc2", ratio * d, d)


def block(p, prefix, x, heads, keep=None):
    qkv = lin(p, prefix + ".attn.qkv", ln(p, prefix + ".ln1", x))
    q, k, v = qkv.chunk(3, dim=-1)
    h = x + lin(p, prefix + ".attn.out", attention(q, k, v, heads, keep))
    m = F.gelu(lin(p, prefix + ".mlp.fc1", ln(p, prefix + ".ln2", h)))
    return h + lin(p, prefix + ".mlp.fc2", m)


def transformer_case():
    b, s, d, heads, ratio, out = 2, 5, 16, 4, 4, 3
    p = Params()
    for i in range(2):
        block_params(p, f"blocks.{i}", d, ratio)
    layer_norm_params(p, "ln_f", d)
    linear(p, "head", d, out)
    x = f32(torch.randn(b, s, d)).requires_grad_(True)
    target = f32(torch.randn(b, s, out))
    keep = torch.tensor([[[1, 1, 1, 1, 1]], [[1, 1, 1, 0, 0]]], dtype=DT)
    h = x
    for i in range(2):
        h = block(p, f"blocks.{i}", h, heads, keep)
    y = lin(p, "head", ln(p, "ln_f", h))
    loss = F.mse_loss(y, target)
    loss.backward()
    inputs = {"input:x": x, "input:target": target, "input:keep": keep}
    return p, inputs, loss, {"grad:input:x": x.grad}


def perceiver_case():
    b, s, dc, d, heads, ratio, latents, out = 2, 7, 12, 16, 2, 2, 4, 2
    p = Params()
    p.add("p.latents", (latents, d))
    layer_norm_params(p, "p.ln_q", d)
    layer_norm_params(p, "p.ln_kv", dc)
    linear(p, "p.cross.q", d, d)
    linear(p, "p.cross.kv", dc, 2 * d)
    linear(p, "p.cross.out", d, d)
    layer_norm_params(p, "p.ln_mlp", d)
    linear(p, "p.mlp.fc1", d, ratio * d)
    linear(p, "p.mlp.fc2", ratio * d, d)
    block_params(p, "p.self.0", d, ratio)
    linear(p, "head", d, out)
    context = f32(torch.randn(b, s, dc)).requires_grad_(True)
    keep = torch.tensor([[[1, 1, 1, 1, 1, 1, 1]], [[1, 1, 1, 1, 0, 0, 0]]], dtype=DT)
    target = f32(torch.randn(b, latents, out))
    mask = torch.tensor([[[1.0], [1.0], [0.0], [1.0]], [[1.0], [0.0], [1.0], [1.0]]], dtype=DT)

    lat = p["p.latents"].unsqueeze(0).expand(b, latents, d)
    q = lin(p, "p.cross.q", ln(p, "p.ln_q", lat))
    kv = lin(p, "p.cross.kv", ln(p, "p.ln_kv", context))
    k, v = kv.chunk(2, dim=-1)
    h = lat + lin(p, "p.cross.out", attention(q, k, v, heads, keep))
    h = h + lin(p, "p.mlp.fc2", F.gelu(lin(p, "p.mlp.fc1", ln(p, "p.ln_mlp", h))))
    h = block(p, "p.self.0", h, heads)
    y = lin(p, "head", h)
    # Masked MSE: masked squared-error sum over the broadcast mask count.
    loss = ((y - target) ** 2 * mask).sum() / (mask.expand_as(y).sum())
    loss.backward()
    inputs = {"input:context": context, "input:target": target, "input:keep": keep,
              "input:mask": mask}
    return p, inputs, loss, {"grad:input:context": context.grad}


def write(path, p, inputs, loss, extra_grads):
    def record(f, name, t):
        t = t.detach().to(DT)
        dims = " ".join(str(n) for n in t.shape)
        f.write(f"tensor {name} {t.dim()} {dims}".rstrip() + "\n")
        f.write(" ".join(repr(float(v)) for v in t.reshape(-1).tolist()) + "\n")

    with open(path, "w") as f:
        f.write("# generated by tests/reference/make_reference.py (torch "
                f"{torch.__version__}, float64)\n")
        record(f, "loss", loss)
        for name, t in inputs.items():
            record(f, name, t)
        for name, t in extra_grads.items():
            record(f, name, t)
        for name, t in p.tensors.items():
            record(f, name, t)
            record(f, "grad:" + name, t.grad)


def main():
    out_dir = sys.argv[1] if len(sys.argv) > 1 else "."
    write(f"{out_dir}/transformer.txt", *transformer_case())
    write(f"{out_dir}/perceiver.txt", *perceiver_case())


if __name__ == "__main__":
    main()
