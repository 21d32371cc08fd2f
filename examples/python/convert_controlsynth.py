#!/usr/bin/env python3
"""Converts the public spiral models of ControlSynth Neural ODEs (Mei et al.,
NeurIPS 2024; github.com/ContinuumCoder/ControlSynth-Neural-ODE, directory
ControlSynth_Neural_ODE/preliminary_experiment_example) into checkpoints, with
their vector fields as ONNX graphs written by torch.onnx.export, so that
asnde-audit audits them as published. Nobody here trained them; their weights
are not shipped here (the repository states no license): pass the .pth files.

  neural_ode_noised1.pth     y' = func(y)                       (NeuralODE)
  cs_neural_ode_noised1.pth  y' = func(y) + g(y)                (CSNeuralODE)

func is Linear(2, h) - Tanh - Linear(h, h) - Softplus - Linear(h, 2) (h = 64 and
32); g is the same with Conv1d(kernel_size = 1) layers over y as a column
(h = 52), i.e. the same maps with the weights' last axis dropped. The models
make no contraction claim and have no metric: the checkpoint takes the
identity metric and a small rate (--lam), so the audit answers where the
learned flow contracts distances at all. The domain is the box of the training
spirals (r = theta, theta in [6.93, 18.85] around (5, 0): the samples the script
fits), and the noiseless training spiral is written as data for --hull and
tube regions.

usage: convert_controlsynth.py PTH [PTH ...] --out DIR [--lam 0.01] [--exe ASNDE_AUDIT]
       convert_controlsynth.py --synthetic --out DIR --exe ASNDE_AUDIT
  (--synthetic: random weights in the two published layouts, for the tests)
Each PTH gives DIR/NAME.json, DIR/NAME-f.onnx and DIR/spiral-data.csv; the
conversion is checked: `asnde-audit eval` (when --exe is given) must reproduce
the PyTorch module's f at 64 points to 1e-5 relative (float32 weights and
PyTorch's float32 arithmetic against the verifier's exact real-valued reading).
"""
import argparse
import json
import os
import subprocess
import tempfile

import numpy as np
import torch
from torch import nn


def chain(sd, prefix, conv):
    """nn.Sequential(Linear, Tanh, Linear, Softplus, Linear) from a state dict."""
    w = [sd[f"{prefix}.{i}.weight"] for i in (0, 2, 4)]
    b = [sd[f"{prefix}.{i}.bias"] for i in (0, 2, 4)]
    if conv:
        w = [x[..., 0] for x in w]  # Conv1d(kernel_size=1) on a column: the same linear map
    lins = []
    for W, B in zip(w, b):
        lin = nn.Linear(W.shape[1], W.shape[0])
        lin.weight.data, lin.bias.data = W.float().clone(), B.float().clone()
        lins.append(lin)
    return nn.Sequential(lins[0], nn.Tanh(), lins[1], nn.Softplus(), lins[2])


class Field(nn.Module):
    def __init__(self, sd):
        super().__init__()
        self.func = chain(sd, "func.net", False)
        self.g = chain(sd, "g_func.net", True) if "g_func.net.0.weight" in sd else None

    def forward(self, y):
        return self.func(y) + self.g(y) if self.g is not None else self.func(y)


def spiral(theta_lo=6.93, theta_hi=18.85, count=400):
    th = np.linspace(theta_lo, theta_hi, count)
    return np.stack([th * np.cos(th) + 5.0, th * np.sin(th)], axis=1)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("pth", nargs="*")
    ap.add_argument("--synthetic", action="store_true", help="convert random weights in the published layouts")
    ap.add_argument("--out", required=True)
    ap.add_argument("--lam", type=float, default=0.01)
    ap.add_argument("--exe", help="asnde-audit, to check the conversion with eval")
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    if a.synthetic:
        torch.manual_seed(0)
        shapes = {"node": [("func.net", 64, False)], "csode": [("func.net", 32, False), ("g_func.net", 52, True)]}
        for name, nets in shapes.items():
            sd = {}
            for prefix, h, conv in nets:
                for i, (o, k) in zip((0, 2, 4), ((h, 2), (h, h), (2, h))):
                    sd[f"{prefix}.{i}.weight"] = torch.randn(o, k, *([1] if conv else [])) / k ** 0.5
                    sd[f"{prefix}.{i}.bias"] = 0.1 * torch.randn(o)
            torch.save(sd, os.path.join(a.out, f"synthetic_{name}.pth"))
            a.pth.append(os.path.join(a.out, f"synthetic_{name}.pth"))
    if not a.pth:
        ap.error("give the .pth files (or --synthetic)")
    data = spiral()
    np.savetxt(os.path.join(a.out, "spiral-data.csv"), data, delimiter=",", header="x1,x2", comments="", fmt="%.17g")
    for path in a.pth:
        sd = torch.load(path, map_location="cpu")
        name = os.path.basename(path).replace(".pth", "").replace("_", "-")
        field = Field(sd).eval()
        graph = os.path.join(a.out, name + "-f.onnx")
        torch.onnx.export(field, torch.zeros(1, 2), graph, opset_version=13, input_names=["y"], output_names=["f"],
                          dynamic_axes={"y": {0: "batch"}, "f": {0: "batch"}})
        lo, hi = data.min(axis=0), data.max(axis=0)
        ck = {
            "format": "asnde-checkpoint/1.1",
            "name": name,
            "state_dim": 2, "input_dim": 0,
            "vector_field": {"inputs": "xu", "onnx": os.path.basename(graph)},
            "metric": {"kind": "identity"},
            "certificate": {"lambda": a.lam},
            "domain": {"x": [[float(np.floor(lo[i])), float(np.ceil(hi[i]))] for i in range(2)]},
        }
        cpath = os.path.join(a.out, name + ".json")
        with open(cpath, "w") as fh:
            json.dump(ck, fh, indent=1)
            fh.write("\n")
        with open(path, "rb") as fh:
            import hashlib
            digest = hashlib.sha256(fh.read()).hexdigest()
        print(f"{path} (sha256 {digest[:16]}): wrote {cpath} and {graph}")
        if a.exe:
            rng = np.random.default_rng(0)
            pts = np.stack([rng.uniform(*ck["domain"]["x"][i], size=64) for i in range(2)], axis=1)
            with tempfile.TemporaryDirectory() as tmp:
                pcsv, out = os.path.join(tmp, "p.csv"), os.path.join(tmp, "e.json")
                np.savetxt(pcsv, pts, delimiter=",", header="x1,x2", comments="", fmt="%.17g")
                subprocess.run([a.exe, "eval", cpath, "--points", pcsv, "--out", out, "--json"], check=True,
                               stderr=subprocess.DEVNULL)
                got = np.array([p["f"] for p in json.load(open(out))["points"]])
            want = field(torch.tensor(pts, dtype=torch.float32)).detach().double().numpy()
            err = np.abs(got - want).max() / (np.abs(want).max() + 1)
            print(f"  eval against the PyTorch module: max relative difference {err:.2g}")
            if err > 1e-5:
                raise SystemExit("the conversion does not reproduce the module")


if __name__ == "__main__":
    main()
