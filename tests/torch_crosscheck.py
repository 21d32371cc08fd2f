#!/usr/bin/env python3
"""Cross-checks `asnde-audit eval` against an independent PyTorch autograd computation.

For random checkpoints of every activation, metric kind and input set (written
as asnde-checkpoint/1 files here), and random points, PyTorch computes in float64
f, A = df/dx, B = df/du (autograd Jacobians), M, dM/dx and dM/du (autograd),
Mdot, S, r = lambda_max(S), the metric eigenvalues, b_u, b_w and the rate, and
compares them with the toolkit's values. Agreement is required to 1e-9 relative;
for r and the rate, "relative" is to the size of S (an eigenvalue near zero has
no relative precision of its own).

usage: torch_crosscheck.py PATH/TO/asnde-audit
"""
import json
import os
import subprocess
import sys
import tempfile

import numpy as np
import torch

torch.set_default_dtype(torch.float64)
TOL = 1e-9
ACTS = {
    "identity": lambda z: z,
    "tanh": torch.tanh,
    "sigmoid": torch.sigmoid,
    "softplus": torch.nn.functional.softplus,
}


def rand_net(rng, k_in, k_out, act, hidden=7, depth=2):
    layers = []
    w = k_in
    for l in range(depth + 1):
        o = k_out if l == depth else hidden
        layers.append({
            "weight": (rng.normal(size=(o, w)) / np.sqrt(w)).tolist(),
            "bias": (0.5 * rng.normal(size=o)).tolist(),
            "activation": "identity" if l == depth else act,
        })
        w = o
    return {
        "input_mean": (0.3 * rng.normal(size=k_in)).tolist(),
        "input_std": rng.uniform(0.5, 2.0, size=k_in).tolist(),
        "layers": layers,
        "output_scale": rng.uniform(0.5, 2.0, size=k_out).tolist(),
        "output_offset": (0.2 * rng.normal(size=k_out)).tolist(),
    }


def rand_checkpoint(rng, n, m, act, metric_kind, metric_inputs, field_inputs):
    vf = rand_net(rng, n + (m if field_inputs == "xu" else 0), n, act)
    vf["inputs"] = field_inputs
    vf["prior"] = {"A": (0.5 * rng.normal(size=(n, n)) - np.eye(n)).tolist(),
                   "B": rng.normal(size=(n, m)).tolist() if m else [],
                   "c": (0.1 * rng.normal(size=n)).tolist()}
    if metric_kind == "identity":
        metric = {"kind": "identity"}
    elif metric_kind == "constant":
        L = rng.normal(size=(n, n))
        metric = {"kind": "constant", "M": (L @ L.T + 0.5 * np.eye(n)).tolist()}
    else:
        k_in = n + (m if metric_inputs == "xu" else 0)
        k_out = n * (n + 1) // 2 if metric_kind == "network" else n * n
        metric = rand_net(rng, k_in, k_out, act)
        metric.update({"kind": metric_kind, "inputs": metric_inputs, "eps": 1e-3})
    return {
        "format": "asnde-checkpoint/1",
        "name": f"random-{act}-{metric_kind}-{metric_inputs}-n{n}m{m}",
        "state_dim": n, "input_dim": m,
        "vector_field": vf,
        "metric": metric,
        "certificate": {"lambda": float(rng.uniform(0.05, 0.5)), "E": rng.normal(size=(n, n + 1)).tolist()},
        "domain": {"x": [[-1.5, 1.5]] * n, "u": [[-1, 1]] * m, "udot": [[-2, 2]] * m},
    }


def net_forward(net, v):
    z = (v - torch.tensor(net.get("input_mean", [0.0] * len(v)))) / torch.tensor(net.get("input_std", [1.0] * len(v)))
    for layer in net["layers"]:
        z = ACTS[layer["activation"]](torch.tensor(layer["weight"]) @ z + torch.tensor(layer["bias"]))
    k = z.shape[0]
    return torch.tensor(net.get("output_offset", [0.0] * k)) + torch.tensor(net.get("output_scale", [1.0] * k)) * z


def make_model(ck):
    n, m = ck["state_dim"], ck["input_dim"]
    vf, met = ck["vector_field"], ck["metric"]
    A0 = torch.tensor(vf["prior"]["A"])
    B0 = torch.tensor(vf["prior"]["B"]) if m else torch.zeros(n, 0)
    c = torch.tensor(vf["prior"]["c"])

    def f(x, u):
        out = A0 @ x + B0 @ u + c
        if vf["layers"]:
            out = out + net_forward(vf, torch.cat([x, u]) if vf["inputs"] == "xu" else x)
        return out

    def M(x, u):
        if met["kind"] == "identity":
            return torch.eye(n) + 0 * x.sum()
        if met["kind"] == "constant":
            return torch.tensor(met["M"]) + 0 * x.sum()
        l = net_forward(met, torch.cat([x, u]) if met["inputs"] == "xu" else x)
        return metric_from_raw(l, met["kind"], n, met["eps"])

    return f, M


def metric_from_raw(l, kind, n, eps):
    """M from a metric network's raw outputs l, by the contract's formula for `kind`."""
    if kind == "network":
        rows, cols = torch.tril_indices(n, n)
        L = torch.zeros(n, n)
        diag = rows == cols
        vals = torch.where(diag, torch.nn.functional.softplus(l) + eps, l)
        L = L.index_put((rows, cols), vals)
    else:
        L = l.reshape(n, n)
    return L @ L.T + eps * torch.eye(n)


def reference(ck, x, u, ud):
    f, M = make_model(ck)
    return reference_from(f, M, ck["state_dim"], ck["input_dim"], ck["certificate"]["lambda"],
                          torch.tensor(ck["certificate"]["E"]), x, u, ud)


def reference_from(f, M, n, m, lam, E, x, u, ud):
    """Every figure `eval --json` reports, by autograd, for the model (f(x, u), M(x, u))."""
    x, u, ud = torch.tensor(x), torch.tensor(u), torch.tensor(ud)
    fx = f(x, u)
    A, B = torch.autograd.functional.jacobian(f, (x, u))
    Mv = M(x, u)
    dMdx, dMdu = torch.autograd.functional.jacobian(M, (x, u))  # n x n x n, n x n x m
    Mdot = (dMdx * fx).sum(-1) + ((dMdu * ud).sum(-1) if m else 0)
    T = Mdot + A.T @ Mv + Mv @ A
    S = T + 2 * lam * Mv
    ev = torch.linalg.eigvalsh(Mv)
    Lc = torch.linalg.cholesky(Mv)
    Li = torch.linalg.inv(Lc)
    rate = -torch.linalg.eigvalsh(Li @ T @ Li.T).max() / 2
    b_u = torch.sqrt(torch.linalg.eigvalsh(B.T @ Mv @ B).max()) if m else torch.tensor(0.0)
    b_w = torch.sqrt(torch.linalg.eigvalsh(E.T @ Mv @ E).max())
    return {
        "r": torch.linalg.eigvalsh(S).max().item(), "metric_eig_min": ev[0].item(), "metric_eig_max": ev[-1].item(),
        "metric_cond": (ev[-1] / ev[0]).item(), "b_u": b_u.item(), "b_w": b_w.item(), "rate": rate.item(),
        "f": fx.numpy(), "A": A.numpy(), "B": B.numpy(), "M": Mv.numpy(), "Mdot": Mdot.numpy(), "S": S.numpy(),
        "scale": float(torch.abs(S).max()) + 1.0,
    }


def main():
    if len(sys.argv) != 2:
        print(__doc__)
        return 2
    exe = sys.argv[1]
    rng = np.random.default_rng(20261213)
    configs = []
    for act in ACTS:
        for kind in ["identity", "constant", "network", "network_full"]:
            for mi in (["x", "xu"] if kind.startswith("network") else ["xu"]):
                for n, m, fi in [(2, 1, "xu"), (3, 2, "x"), (1, 0, "xu"), (4, 3, "xu")]:
                    configs.append((act, kind, mi, n, m, fi))
    worst = 0.0
    checked = 0
    failures = []
    with tempfile.TemporaryDirectory() as tmp:
        for idx, (act, kind, mi, n, m, fi) in enumerate(configs):
            ck = rand_checkpoint(rng, n, m, act, kind, mi, fi)
            cpath = os.path.join(tmp, f"c{idx}.json")
            with open(cpath, "w") as fh:
                json.dump(ck, fh)
            pts = rng.uniform(-1.5, 1.5, size=(6, n + 2 * m))
            cols = [f"x{i+1}" for i in range(n)] + [f"u{j+1}" for j in range(m)] + [f"udot{j+1}" for j in range(m)]
            ppath = os.path.join(tmp, f"p{idx}.csv")
            with open(ppath, "w") as fh:
                fh.write(",".join(cols) + "\n")
                for p in pts:
                    fh.write(",".join("%.17g" % v for v in p) + "\n")
            opath = os.path.join(tmp, f"o{idx}.json")
            subprocess.run([exe, "eval", cpath, "--points", ppath, "--out", opath, "--json"], check=True,
                           stderr=subprocess.DEVNULL)
            with open(opath) as fh:
                out = json.load(fh)["points"]
            for p, got in zip(pts, out):
                ref = reference(ck, p[:n], p[n:n + m], p[n + m:])
                for key in ["r", "rate"]:
                    err = abs(got[key] - ref[key]) / ref["scale"]
                    worst = max(worst, err)
                    if err > TOL:
                        failures.append((ck["name"], key, got[key], ref[key]))
                for key in ["metric_eig_min", "metric_eig_max", "metric_cond", "b_u", "b_w"]:
                    err = abs(got[key] - ref[key]) / max(abs(ref[key]), 1e-300) if ref[key] else abs(got[key])
                    worst = max(worst, err)
                    if err > TOL:
                        failures.append((ck["name"], key, got[key], ref[key]))
                for key in ["f", "A", "B", "M", "Mdot", "S"]:
                    g = np.array(got[key], dtype=float).reshape(ref[key].shape)
                    err = np.abs(g - ref[key]).max() / (np.abs(ref[key]).max() + 1.0) if ref[key].size else 0.0
                    worst = max(worst, err)
                    if err > TOL:
                        failures.append((ck["name"], key, "max rel err", err))
                checked += 1
    print(f"torch cross-check: {len(configs)} random checkpoints, {checked} points, worst relative error {worst:.3g}")
    for f in failures[:20]:
        print("MISMATCH", *f)
    print(f"{checked - len(set((f[0]) for f in failures))} passed, {len(failures)} failed")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
