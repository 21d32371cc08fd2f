#!/usr/bin/env python3
"""Round trip of the PyTorch exporter: random nn.Sequential vector fields and
metrics of every activation and metric kind are exported with
examples/python/asnde_export.py; r, the metric eigenvalues, b_u and the rate are
computed by PyTorch autograd directly from the modules (not from the file) at
random points and compared with `asnde-audit eval` on the exported file, to 1e-9
relative (for r and the rate: relative to the size of S).

usage: test_exporter.py PATH/TO/asnde-audit
"""
import os
import subprocess
import sys
import tempfile

import numpy as np
import torch
from torch import nn

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "examples", "python"))
from asnde_export import export_checkpoint  # noqa: E402

torch.set_default_dtype(torch.float64)
ACT = {"tanh": nn.Tanh, "sigmoid": nn.Sigmoid, "softplus": nn.Softplus, "identity": nn.Identity}


def mlp(k_in, k_out, act, hidden=8):
    return nn.Sequential(nn.Linear(k_in, hidden), ACT[act](), nn.Linear(hidden, hidden), ACT[act](),
                         nn.Linear(hidden, k_out))


def main():
    exe = sys.argv[1]
    torch.manual_seed(5)
    rng = np.random.default_rng(5)
    worst, fails, checked = 0.0, 0, 0
    with tempfile.TemporaryDirectory() as tmp:
        case = 0
        for act in ACT:
            for kind in ["identity", "constant", "network", "network_full"]:
                for mi in (["x", "xu"] if kind.startswith("network") else ["xu"]):
                    n, m, lam = 2, 1, 0.3
                    fi = "xu"
                    fnet = mlp(n + m, n, act)
                    fmean, fstd = torch.randn(n + m) * 0.2, torch.rand(n + m) + 0.5
                    fscale, foffset = torch.rand(n) + 0.5, torch.randn(n) * 0.1
                    k_in = n + (m if mi == "xu" else 0)
                    k_out = n * (n + 1) // 2 if kind == "network" else n * n
                    mnet = mlp(k_in, k_out, act) if kind.startswith("network") else None
                    mmean, mstd = torch.randn(k_in) * 0.2, torch.rand(k_in) + 0.5
                    Mc = torch.tensor([[2.0, 0.3], [0.3, 1.0]])
                    metric = mnet if mnet is not None else ("identity" if kind == "identity" else Mc)
                    path = os.path.join(tmp, f"c{case}.json")
                    export_checkpoint(path, name=f"rt-{act}-{kind}-{mi}", state_dim=n, input_dim=m,
                                      vector_field=fnet, field_inputs=fi, field_mean=fmean, field_std=fstd,
                                      field_scale=fscale, field_offset=foffset, metric=metric, metric_kind=kind,
                                      metric_inputs=mi, metric_eps=1e-3, metric_mean=mmean, metric_std=mstd,
                                      lam=lam, domain={"x": [[-1, 1]] * n, "u": [[-1, 1]] * m, "udot": [[-2, 2]] * m})

                    def f(x, u):
                        return foffset + fscale * fnet((torch.cat([x, u]) - fmean) / fstd)

                    def M(x, u):
                        if kind == "identity":
                            return torch.eye(n) + 0 * x.sum()
                        if kind == "constant":
                            return Mc + 0 * x.sum()
                        v = torch.cat([x, u]) if mi == "xu" else x
                        l = mnet((v - mmean) / mstd)
                        if kind == "network":
                            L = torch.stack([torch.stack([nn.functional.softplus(l[0]) + 1e-3, torch.zeros(())]),
                                             torch.stack([l[1], nn.functional.softplus(l[2]) + 1e-3])])
                        else:
                            L = l.reshape(n, n)
                        return L @ L.T + 1e-3 * torch.eye(n)

                    pts = rng.uniform(-1, 1, size=(5, n + 2 * m))
                    pcsv = os.path.join(tmp, f"p{case}.csv")
                    np.savetxt(pcsv, pts, delimiter=",", header="x1,x2,u1,udot1", comments="", fmt="%.17g")
                    vcsv = os.path.join(tmp, f"v{case}.csv")
                    subprocess.run([exe, "eval", path, "--points", pcsv, "--out", vcsv], check=True,
                                   stderr=subprocess.DEVNULL)
                    got = np.genfromtxt(vcsv, delimiter=",", names=True)
                    for i, p in enumerate(pts):
                        x, u, ud = (torch.tensor(p[:n]), torch.tensor(p[n:n + m]), torch.tensor(p[n + m:]))
                        with torch.no_grad():
                            fx = f(x, u)
                        A, B = torch.autograd.functional.jacobian(f, (x, u))
                        Mv = M(x, u).detach()
                        dMx, dMu = torch.autograd.functional.jacobian(M, (x, u))
                        Mdot = (dMx * fx).sum(-1) + (dMu * ud).sum(-1)
                        T = Mdot + A.T @ Mv + Mv @ A
                        S = T + 2 * lam * Mv
                        Li = torch.linalg.inv(torch.linalg.cholesky(Mv))
                        ref = {"r": torch.linalg.eigvalsh(S)[-1].item(),
                               "rate": -torch.linalg.eigvalsh(Li @ T @ Li.T)[-1].item() / 2,
                               "metric_eig_min": torch.linalg.eigvalsh(Mv)[0].item(),
                               "metric_eig_max": torch.linalg.eigvalsh(Mv)[-1].item(),
                               "b_u": torch.sqrt(torch.linalg.eigvalsh(B.T @ Mv @ B)[-1]).item()}
                        scale = float(S.abs().max()) + 1.0
                        for key, want in ref.items():
                            den = scale if key in ("r", "rate") else max(abs(want), 1e-300)
                            err = abs(got[key][i] - want) / den
                            worst = max(worst, err)
                            if err > 1e-9:
                                fails += 1
                                print("MISMATCH", act, kind, mi, key, got[key][i], want)
                        checked += 1
                    case += 1
    print(f"exporter round trip: {case} exported checkpoints, {checked} points, worst relative error {worst:.3g}")
    print(f"{checked - fails} passed, {fails} failed")
    return 1 if fails else 0


if __name__ == "__main__":
    sys.exit(main())
