#!/usr/bin/env python3
"""The same model as JSON layers and as ONNX graphs: what the generic graph
path costs against the layered one.

For each checkpoint given (JSON layers), the networks are rebuilt as PyTorch
modules and exported with torch.onnx.export in float64 (so that the graph is
the same real function, weight for weight): the vector field as
A x + B u + c + scale * MLP((v - mean) / std) + offset, which is not a plain
chain and so runs through the generic graph steps (models/graph.hpp), and the
metric network likewise (a plain chain when it has no standardization, which
then loads as layers again). Both checkpoints are evaluated at random points
(the values must agree to 1e-12) and verified with the same settings; the
figures are the certified and undecided fractions, the boxes, the wall time
and the proven bound.

usage: onnx_paths.py ASNDE_AUDIT CKPT.json [CKPT.json ...] [--max-boxes N] [--time-limit S]
"""
import json
import os
import subprocess
import sys
import tempfile

import numpy as np
import torch
from torch import nn

torch.set_default_dtype(torch.float64)
ACTS = {"tanh": nn.Tanh, "sigmoid": nn.Sigmoid, "softplus": nn.Softplus, "relu": nn.ReLU, "identity": nn.Identity}


class Net(nn.Module):
    """A JSON network: standardization, the layers, output scale and offset."""

    def __init__(self, spec, k_in):
        super().__init__()
        self.mean = torch.tensor(spec.get("input_mean", [0.0] * k_in))
        self.std = torch.tensor(spec.get("input_std", [1.0] * k_in))
        mods = []
        for l in spec["layers"]:
            w = torch.tensor(l["weight"])
            lin = nn.Linear(w.shape[1], w.shape[0])
            lin.weight.data = w
            lin.bias.data = torch.tensor(l.get("bias", [0.0] * w.shape[0]))
            mods += [lin, ACTS[l["activation"]]()]
        self.body = nn.Sequential(*mods)
        k = spec["layers"][-1]["weight"].__len__()
        self.scale = torch.tensor(spec.get("output_scale", [1.0] * k))
        self.offset = torch.tensor(spec.get("output_offset", [0.0] * k))
        self.plain = ("input_mean" not in spec and "input_std" not in spec and "output_scale" not in spec
                      and "output_offset" not in spec)

    def forward(self, v):
        if self.plain:
            return self.body(v)
        return self.offset + self.scale * self.body((v - self.mean) / self.std)


class Field(nn.Module):
    def __init__(self, spec, n, m):
        super().__init__()
        prior = spec.get("prior", {})
        self.A = torch.tensor(prior.get("A", np.zeros((n, n)).tolist()))
        self.B = torch.tensor(prior["B"]) if m and prior.get("B") else torch.zeros(n, m)
        self.c = torch.tensor(prior.get("c", [0.0] * n))
        self.n = n
        self.net = Net(spec, n + m if spec["inputs"] == "xu" else n)
        self.reads_u = spec["inputs"] == "xu"

    def forward(self, v):
        x, u = v[:, :self.n], v[:, self.n:]
        return x @ self.A.T + u @ self.B.T + self.c + self.net(v if self.reads_u else x)


def export(module, k_in, path):
    torch.onnx.export(module.eval(), torch.zeros(1, k_in), path, opset_version=13, input_names=["v"],
                      output_names=["y"], dynamic_axes={"v": {0: "batch"}, "y": {0: "batch"}})


def to_onnx(ck, directory):
    n, m = ck["state_dim"], ck["input_dim"]
    out = json.loads(json.dumps(ck))
    out["format"] = "asnde-checkpoint/1.1"
    export(Field(ck["vector_field"], n, m), n + m, os.path.join(directory, "f.onnx"))
    out["vector_field"] = {"inputs": "xu", "onnx": "f.onnx"}
    met = ck["metric"]
    if met["kind"] in ("network", "network_full", "dual_network", "dual_network_full"):
        k_in = n + m if met["inputs"] == "xu" else n
        export(Net(met, k_in), k_in, os.path.join(directory, "metric.onnx"))
        out["metric"] = {"kind": met["kind"], "inputs": met["inputs"], "eps": met["eps"], "onnx": "metric.onnx"}
    path = os.path.join(directory, "onnx.json")
    with open(path, "w") as fh:
        json.dump(out, fh)
    return path


def verify(exe, ck, budget, tmp):
    out = os.path.join(tmp, "cert.json")
    subprocess.run([exe, "verify", ck, "--out", out, "--progress", "none", *budget], check=False,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    with open(out) as fh:
        c = json.load(fh)
    return c


def main():
    args = sys.argv[1:]
    if len(args) < 2:
        print(__doc__)
        return 2
    exe, budget, ckpts = args[0], [], []
    i = 1
    while i < len(args):
        if args[i] in ("--max-boxes", "--time-limit"):
            budget += [args[i], args[i + 1]]
            i += 2
        else:
            ckpts.append(args[i])
            i += 1
    if not budget:
        budget = ["--time-limit", "30"]
    print("| model | networks as | certified | undecided | boxes | wall (s) | proven r <= |")
    print("|---|---|---|---|---|---|---|")
    rng = np.random.default_rng(1)
    for path in ckpts:
        ck = json.load(open(path))
        with tempfile.TemporaryDirectory() as tmp:
            onnx = to_onnx(ck, tmp)
            # The same function: eval at random points of the domain.
            n, m = ck["state_dim"], ck["input_dim"]
            dom = ck["domain"]
            box = dom["x"] + dom.get("u", []) + dom.get("udot", [])
            pts = np.array([[rng.uniform(lo, hi) for lo, hi in box] for _ in range(16)])
            cols = [f"x{i+1}" for i in range(n)] + [f"u{j+1}" for j in range(m)] + [f"udot{j+1}" for j in range(m)]
            pcsv = os.path.join(tmp, "p.csv")
            with open(pcsv, "w") as fh:
                fh.write(",".join(cols) + "\n")
                for p in pts:
                    fh.write(",".join("%.17g" % v for v in p) + "\n")
            vals = []
            for c in (path, onnx):
                o = os.path.join(tmp, "e.json")
                subprocess.run([exe, "eval", c, "--points", pcsv, "--out", o, "--json"], check=True,
                               stderr=subprocess.DEVNULL)
                vals.append(np.array([p["r"] for p in json.load(open(o))["points"]]))
            diff = np.abs(vals[0] - vals[1]).max() / (np.abs(vals[0]).max() + 1)
            if diff > 1e-12:
                print(f"{path}: the ONNX model differs from the layers by {diff:.3g}")
                return 1
            for label, c in (("layers", path), ("ONNX graphs", onnx)):
                cert = verify(exe, c, budget, tmp)
                print(f"| {os.path.basename(path)} | {label} | {100 * cert['certified_fraction']:.4g}% | "
                      f"{100 * cert['undecided_fraction']:.4g}% | {cert['boxes_bounded']} | "
                      f"{cert['wall_time_s']:.3g} | {cert['r_upper_bound']:.6g} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
