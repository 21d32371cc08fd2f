#!/usr/bin/env python3
"""Checkpoints whose networks are ONNX graphs (asnde-checkpoint/1.1 "onnx"),
against an independent PyTorch autograd computation.

PyTorch modules (an analytic plant with a learned residual: sin, cos, products,
division, powers, sqrt, exp, log; a network through MatMul, Reshape, Transpose,
Flatten, ELU, LeakyReLU, Softplus, ReLU; metric networks; a learned controller)
are exported with torch.onnx.export in float32 at opsets 13 and 17, as a user
would. `asnde-audit eval --json` at random points must give what the same
modules give in float64 with autograd (f, A, B, M, Mdot, S, r; closed loops
composed as u = k(x) + v) to 1e-9 relative. Then `verify` and `recheck` run on
the closed loop, and bad graphs are refused with exit status 2: an unsupported
operator (the message names the node), a wrong output width, an "onnx" key in an
asnde-checkpoint/1 file, a missing file.

usage: onnx_crosscheck.py PATH/TO/asnde-audit [--write DIR]
  --write DIR also keeps the graphs and checkpoints in DIR (tests/data/onnx is
  made so, for the C++ containment tests).
"""
import json
import os
import shutil
import subprocess
import sys
import tempfile

import numpy as np
import torch
from torch import nn

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import torch_crosscheck as tc  # noqa: E402

TOL = 1e-9


class Pendulum(nn.Module):
    """f(x, u) for x = (theta, omega): a known plant plus a learned residual."""

    def __init__(self):
        super().__init__()
        self.res = nn.Sequential(nn.Linear(3, 8), nn.Tanh(), nn.Linear(8, 2))

    def forward(self, v):
        th, om, u = v[:, 0:1], v[:, 1:2], v[:, 2:3]
        known = torch.cat([om, -torch.sin(th) - 0.5 * om + u * torch.cos(th)], dim=1)
        shaping = th * th / (1 + om * om) - 0.125 * torch.sqrt(1 + om ** 2) + 0.25 * torch.log(2 + torch.exp(-th))
        return known + 0.25 * self.res(v) - 0.5 * shaping


class Mixed(nn.Module):
    """n = 3, m = 2: MatMul, Reshape, Transpose, Flatten, Gather, Squeeze, Unsqueeze and the 1.1 activations."""

    def __init__(self):
        super().__init__()
        self.W = nn.Parameter(0.5 * torch.randn(5, 6))
        self.body = nn.Sequential(nn.Linear(6, 6), nn.ELU(0.7), nn.Linear(6, 6), nn.LeakyReLU(0.1),
                                  nn.Linear(6, 6), nn.Softplus(), nn.Linear(6, 6), nn.ReLU(), nn.Linear(6, 3))

    def forward(self, v):
        h = torch.sigmoid(torch.matmul(v, self.W))
        h = h.reshape(-1, 2, 3).transpose(1, 2).flatten(1)
        g = v[:, [4, 0]]  # Gather
        tail = torch.cat([g, g[:, 0:1]], dim=1).unsqueeze(1).squeeze(1)  # Unsqueeze, Squeeze
        return self.body(h) - v[:, :3] + 0.5 * torch.cat([v[:, 3:], v[:, 3:4]], dim=1) + 0.125 * tail  # 3: is INT64_MAX


def mlp(k_in, k_out, act, hidden=8):
    return nn.Sequential(nn.Linear(k_in, hidden), act, nn.Linear(hidden, hidden), act, nn.Linear(hidden, k_out))


def export(module, k_in, path, opset):
    torch.onnx.export(module.float().eval(), torch.zeros(1, k_in, dtype=torch.float32), path, opset_version=opset, input_names=["v"],
                      output_names=["y"], dynamic_axes={"v": {0: "batch"}, "y": {0: "batch"}})


def models():
    """(name, n, m, f, metric (kind, inputs, module or None), controller, opset)."""
    torch.manual_seed(7)
    out = [
        ("pendulum", 2, 1, Pendulum(), ("network_full", "xu", mlp(3, 4, nn.Softplus())), None, 13),
        ("pendulum-closed", 2, 1, Pendulum(), ("network", "x", mlp(2, 3, nn.Tanh())), mlp(2, 1, nn.Tanh()), 17),
        ("mixed", 3, 2, Mixed(), ("network", "xu", mlp(5, 6, nn.Tanh())), None, 13),
        ("mixed-identity", 3, 2, Mixed(), ("identity", None, None), None, 17),
    ]
    return out


def write_checkpoint(directory, name, n, m, f, metric, controller, opset):
    export(f, n + m, os.path.join(directory, name + "-f.onnx"), opset)
    kind, inputs, mnet = metric
    met = {"kind": kind}
    if mnet is not None:
        export(mnet, n + (m if inputs == "xu" else 0), os.path.join(directory, name + "-metric.onnx"), opset)
        met.update({"inputs": inputs, "eps": 1e-3, "onnx": name + "-metric.onnx"})
    ck = {
        "format": "asnde-checkpoint/1.1",
        "name": name,
        "state_dim": n, "input_dim": m,
        "vector_field": {"inputs": "xu", "onnx": name + "-f.onnx"},
        "metric": met,
        "certificate": {"lambda": 0.1},
        "domain": {"x": [[-1, 1]] * n, "u": [[-0.5, 0.5]] * m, "udot": [[-1, 1]] * m},
    }
    if controller is not None:
        export(controller, n, os.path.join(directory, name + "-k.onnx"), opset)
        ck["controller"] = {"inputs": "x", "onnx": name + "-k.onnx"}
    path = os.path.join(directory, name + ".json")
    with open(path, "w") as fh:
        json.dump(ck, fh, indent=1)
    return path


def reference(n, m, f, metric, controller, x, v, vd):
    """The figures by autograd in float64 (the float32 weights, exactly)."""
    f = f.double()
    kind, inputs, mnet = metric
    mnet = mnet.double() if mnet is not None else None
    k = controller.double() if controller is not None else None

    def u_of(x, v):
        return k(x.unsqueeze(0)).squeeze(0) + v if k is not None else v

    def fx(x, v):
        return f(torch.cat([x, u_of(x, v)]).unsqueeze(0)).squeeze(0)

    def Mx(x, v):
        if mnet is None:
            return torch.eye(n) + 0 * x.sum()
        inp = torch.cat([x, u_of(x, v)]) if inputs == "xu" else x
        return tc.metric_from_raw(mnet(inp.unsqueeze(0)).squeeze(0), kind, n, 1e-3)

    with torch.no_grad():  # autograd.functional makes its own graphs; the parameters need none
        for p in [*f.parameters(), *(mnet.parameters() if mnet is not None else []),
                  *(k.parameters() if k is not None else [])]:
            p.requires_grad_(False)
    return tc.reference_from(fx, Mx, n, m, 0.1, torch.eye(n), x, v, vd)


def run(exe, *args, expect=0):
    p = subprocess.run([exe, *args], capture_output=True, text=True)
    if p.returncode != expect:
        raise AssertionError(f"{' '.join(args)}: exit {p.returncode}, expected {expect}\n{p.stderr[-2000:]}")
    return p


def main():
    args = sys.argv[1:]
    if not args or len(args) not in (1, 3) or (len(args) == 3 and args[1] != "--write"):
        print(__doc__)
        return 2
    exe = args[0]
    torch.set_default_dtype(torch.float64)
    rng = np.random.default_rng(20261222)
    worst, checked, failures = 0.0, 0, []
    with tempfile.TemporaryDirectory() as tmp:
        paths = {}
        for name, n, m, f, metric, controller, opset in models():
            cpath = write_checkpoint(tmp, name, n, m, f, metric, controller, opset)
            paths[name] = cpath
            pts = rng.uniform(-1, 1, size=(8, n + 2 * m))
            cols = [f"x{i+1}" for i in range(n)] + [f"u{j+1}" for j in range(m)] + [f"udot{j+1}" for j in range(m)]
            ppath = os.path.join(tmp, name + ".csv")
            with open(ppath, "w") as fh:
                fh.write(",".join(cols) + "\n")
                for p in pts:
                    fh.write(",".join("%.17g" % v for v in p) + "\n")
            opath = os.path.join(tmp, name + "-eval.json")
            run(exe, "eval", cpath, "--points", ppath, "--out", opath, "--json")
            with open(opath) as fh:
                got_points = json.load(fh)["points"]
            for p, got in zip(pts, got_points):
                ref = reference(n, m, f, metric, controller, p[:n], p[n:n + m], p[n + m:])
                err = abs(got["r"] - ref["r"]) / ref["scale"]
                worst = max(worst, err)
                if err > TOL:
                    failures.append((name, "r", got["r"], ref["r"]))
                for key in ["f", "A", "B", "M", "Mdot", "S"]:
                    g = np.array(got[key], dtype=float).reshape(ref[key].shape)
                    e = np.abs(g - ref[key]).max() / (np.abs(ref[key]).max() + 1.0)
                    worst = max(worst, e)
                    if e > TOL:
                        failures.append((name, key, "max rel err", e))
                checked += 1
        print(f"onnx cross-check: {len(paths)} checkpoints, {checked} points, worst relative error {worst:.3g}")

        if len(args) == 3:
            out = args[2]
            os.makedirs(out, exist_ok=True)
            for fn in sorted(os.listdir(tmp)):
                if fn.endswith(".onnx") and True or (
                        fn.endswith(".json") and fn[:-5] in paths):
                    shutil.copy(os.path.join(tmp, fn), os.path.join(out, fn))
        # The closed loop end to end: verify a small box, then recheck the certificate.
        cert = os.path.join(tmp, "cert.json")
        p = subprocess.run([exe, "verify", paths["pendulum-closed"], "--max-boxes", "300", "--time-limit", "0",
                            "--domain", '{"x": [[0.1, 0.2], [-0.1, 0.0]], "u": [[0, 0.05]], "udot": [[-0.1, 0.1]]}',
                            "--boxes", "--out", cert], capture_output=True, text=True)
        if p.returncode not in (0, 1):
            failures.append(("verify", "exit", p.returncode, p.stderr[-500:]))
        else:
            run(exe, "recheck", paths["pendulum-closed"], cert)
            with open(cert) as fh:
                c = json.load(fh)
            listed = [(g["network"], g["evaluated_as"]) for g in c["checkpoint"].get("onnx", [])]
            if listed != [("/vector_field", "graph"), ("/metric", "layers"), ("/controller", "layers")]:
                failures.append(("certificate's checkpoint.onnx", listed))
            print("verify on the closed loop: certified %.4g, violated %.4g, undecided %.4g; rechecked" %
                  (c["certified_fraction"], c["violated_fraction"], c["undecided_fraction"]))
            # The certificate names the graphs too: another graph under the same
            # name is another model, and recheck refuses the certificate.
            shutil.copy(os.path.join(tmp, "pendulum-f.onnx"), os.path.join(tmp, "pendulum-closed-f.onnx"))
            p = subprocess.run([exe, "recheck", paths["pendulum-closed"], cert], capture_output=True, text=True)
            if p.returncode == 0 or "sha256" not in p.stderr.lower():
                failures.append(("recheck after the graph changed", p.returncode, p.stderr[-300:]))
            else:
                print("a changed graph file: recheck refuses the certificate")

        # Refusals: exit 2, a message naming the place.
        class WithAbs(nn.Module):
            def forward(self, v):
                return torch.abs(v[:, :2])
        export(WithAbs(), 3, os.path.join(tmp, "abs.onnx"), 13)
        export(mlp(3, 3, nn.Tanh()), 3, os.path.join(tmp, "wide.onnx"), 13)
        base = json.load(open(paths["pendulum"]))
        base["metric"] = {"kind": "identity"}
        cases = [
            ("abs.onnx", "asnde-checkpoint/1.1", "Abs"),
            ("wide.onnx", "asnde-checkpoint/1.1", "values per sample"),
            ("pendulum-f.onnx", "asnde-checkpoint/1", "/vector_field/onnx"),
            ("missing.onnx", "asnde-checkpoint/1.1", "cannot find the ONNX file"),
        ]
        for onnx, fmt, needle in cases:
            ck = dict(base, format=fmt)
            ck["vector_field"] = {"inputs": "xu", "onnx": onnx}
            bad = os.path.join(tmp, "bad.json")
            with open(bad, "w") as fh:
                json.dump(ck, fh)
            p = subprocess.run([exe, "sample", bad, "--sobol", "16", "--out", os.path.join(tmp, "s.csv")],
                               capture_output=True, text=True)
            if p.returncode != 2 or needle not in p.stderr or os.path.exists(os.path.join(tmp, "s.csv")):
                failures.append(("refusal", onnx, p.returncode, p.stderr[-300:]))
        print(f"{len(cases)} bad graphs refused with exit 2")

    for f in failures[:20]:
        print("MISMATCH", *f)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
