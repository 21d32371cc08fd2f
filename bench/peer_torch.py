#!/usr/bin/env python3
"""The peer comparison: what a user would do instead of asnde-audit.

Loads the networks of an asnde-checkpoint/1 file into PyTorch (float64), and
evaluates r = lambda_max(S) on points with functorch's vmap + jacrev: A = df/dx
and dM/dx, dM/du by reverse-mode Jacobians, Mdot by contraction with (f, udot),
S assembled and its eigenvalues by torch.linalg.eigvalsh, batched. It checks its
r against `asnde-audit eval` on a subset of the points and prints points per
second for several batch sizes (the best is the figure to compare).

usage: peer_torch.py CKPT [--exe build/asnde-audit] [--points N] [--threads T]
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np
import torch
from functorch import jacrev, vmap

torch.set_default_dtype(torch.float64)

ACTS = {"identity": lambda z: z, "tanh": torch.tanh, "sigmoid": torch.sigmoid,
        "softplus": torch.nn.functional.softplus}


class Net(torch.nn.Module):
    def __init__(self, spec, width):
        super().__init__()
        self.mean = torch.tensor(spec.get("input_mean", [0.0] * width))
        self.std = torch.tensor(spec.get("input_std", [1.0] * width))
        self.linears = torch.nn.ModuleList()
        self.acts = []
        for layer in spec["layers"]:
            W = torch.tensor(layer["weight"])
            lin = torch.nn.Linear(W.shape[1], W.shape[0])
            with torch.no_grad():
                lin.weight.copy_(W)
                lin.bias.copy_(torch.tensor(layer["bias"]))
            self.linears.append(lin)
            self.acts.append(ACTS[layer["activation"]])
        k = spec["layers"][-1]["bias"].__len__() if spec["layers"] else 0
        self.scale = torch.tensor(spec.get("output_scale", [1.0] * k))
        self.offset = torch.tensor(spec.get("output_offset", [0.0] * k))

    def forward(self, v):
        z = (v - self.mean) / self.std
        for lin, act in zip(self.linears, self.acts):
            z = act(lin(z))
        return self.offset + self.scale * z


def build(ck):
    n, m = ck["state_dim"], ck["input_dim"]
    vf, met = ck["vector_field"], ck["metric"]
    prior = vf.get("prior", {})
    A0 = torch.tensor(prior.get("A", np.zeros((n, n)).tolist()))
    B0 = torch.tensor(prior["B"]) if m and "B" in prior else torch.zeros(n, m)
    c = torch.tensor(prior.get("c", [0.0] * n))
    fnet = Net(vf, n + m if vf["inputs"] == "xu" else n)
    mnet = Net(met, n + m if met["inputs"] == "xu" else n)
    rows, cols = torch.tril_indices(n, n)
    diag = rows == cols
    eps = met["eps"]
    lam = ck["certificate"]["lambda"]

    def f(x, u):
        v = torch.cat([x, u]) if vf["inputs"] == "xu" else x
        return A0 @ x + B0 @ u + c + fnet(v)

    def M(x, u):
        v = torch.cat([x, u]) if met["inputs"] == "xu" else x
        l = mnet(v)
        L = torch.zeros(n, n).index_put((rows, cols), torch.where(diag, torch.nn.functional.softplus(l) + eps, l))
        return L @ L.T + eps * torch.eye(n)

    A_fn = vmap(jacrev(f, argnums=0))
    dM_fn = vmap(jacrev(M, argnums=(0, 1)))
    f_b, M_b = vmap(f), vmap(M)

    @torch.no_grad()
    def residual(x, u, ud):
        fx = f_b(x, u)
        A = A_fn(x, u)
        Mv = M_b(x, u)
        dMx, dMu = dM_fn(x, u)
        Mdot = torch.einsum("bijk,bk->bij", dMx, fx) + torch.einsum("bijk,bk->bij", dMu, ud)
        MA = Mv @ A
        S = Mdot + MA.transpose(1, 2) + MA + 2 * lam * Mv
        return torch.linalg.eigvalsh(S)[:, -1]

    return residual


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("checkpoint")
    ap.add_argument("--exe", default=os.path.join(os.path.dirname(__file__), "..", "build", "asnde-audit"))
    ap.add_argument("--points", type=int, default=200000)
    ap.add_argument("--threads", type=int, default=2)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    with open(args.checkpoint) as fh:
        ck = json.load(fh)
    n, m = ck["state_dim"], ck["input_dim"]
    dom = ck["domain"]
    lo = np.array([p[0] for p in dom["x"] + dom["u"] + dom["udot"]])
    hi = np.array([p[1] for p in dom["x"] + dom["u"] + dom["udot"]])
    rng = np.random.default_rng(0)
    Z = torch.tensor(lo + (hi - lo) * rng.random((args.points, n + 2 * m)))
    residual = build(ck)

    # Agreement with asnde-audit on the first 200 points.
    k = 200
    with tempfile.TemporaryDirectory() as tmp:
        pcsv = os.path.join(tmp, "p.csv")
        names = [f"x{i+1}" for i in range(n)] + [f"u{j+1}" for j in range(m)] + [f"udot{j+1}" for j in range(m)]
        np.savetxt(pcsv, Z[:k].numpy(), delimiter=",", header=",".join(names), comments="", fmt="%.17g")
        out = os.path.join(tmp, "v.csv")
        subprocess.run([args.exe, "eval", args.checkpoint, "--points", pcsv, "--out", out], check=True,
                       stderr=subprocess.DEVNULL)
        ours = np.genfromtxt(out, delimiter=",", names=True)["r"]
    theirs = residual(Z[:k, :n], Z[:k, n:n + m], Z[:k, n + m:]).numpy()
    err = np.max(np.abs(ours - theirs) / (1 + np.abs(theirs)))
    print(f"agreement with asnde-audit on {k} points: max |r diff| / (1 + |r|) = {err:.3g}")
    if err > 1e-9:
        print("DISAGREEMENT", file=sys.stderr)
        return 1

    best = 0.0
    for batch in [1024, 4096, 16384, 65536]:
        t0 = time.perf_counter()
        done = 0
        while done < args.points:
            sl = slice(done, min(done + batch, args.points))
            residual(Z[sl, :n], Z[sl, n:n + m], Z[sl, n + m:])
            done = sl.stop
        dt = time.perf_counter() - t0
        rate = args.points / dt
        best = max(best, rate)
        print(f"torch vmap+jacrev, batch {batch:6d}, {args.threads} threads: {rate:10.0f} points/s")
    print(f"best: {best:.0f} points/s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
