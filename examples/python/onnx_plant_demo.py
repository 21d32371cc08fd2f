#!/usr/bin/env python3
"""An analytic plant with a learned residual, exported with torch.onnx.export and
audited as it is: no exporter of ours, no layers in JSON.

The plant is a damped pendulum, theta'' = -sin(theta) - 2 omega + u, and a
small network (random weights here, seeded; a trainer's in practice) adds a
residual: f(x, u) = [omega, -sin(theta) - 2 omega + u] + 0.02 net([x; u]). The
metric is constant, P from the Lyapunov equation of the linearization at 0
(A0^T P + P A0 = -I), and the claimed rate lambda = 0.1 sits below the 0.13 the
plant alone has on |theta| <= 1. The script writes

    OUT/onnx-pendulum-f.onnx   the vector field as an ONNX graph (opset 13, float32)
    OUT/onnx-pendulum.json     the asnde-checkpoint/1.1 file naming it

and, given the asnde-audit program, samples the box and verifies it:

    python3 examples/python/onnx_plant_demo.py --out examples --exe build/asnde-audit

(examples/onnx-pendulum.json is this script's output, shipped.)
"""
import argparse
import json
import os
import subprocess

import numpy as np
import scipy.linalg
import torch
from torch import nn


class Pendulum(nn.Module):
    def __init__(self):
        super().__init__()
        torch.manual_seed(2026)
        self.residual = nn.Sequential(nn.Linear(3, 16), nn.Tanh(), nn.Linear(16, 16), nn.Tanh(), nn.Linear(16, 2))

    def forward(self, v):
        theta, omega, u = v[:, 0:1], v[:, 1:2], v[:, 2:3]
        plant = torch.cat([omega, -torch.sin(theta) - 2 * omega + u], dim=1)
        return plant + 0.02 * self.residual(v)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default="examples", help="directory for the checkpoint and the graph")
    ap.add_argument("--exe", help="asnde-audit: sample and verify the written checkpoint")
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    graph = os.path.join(a.out, "onnx-pendulum-f.onnx")
    torch.onnx.export(Pendulum().eval(), torch.zeros(1, 3), graph, opset_version=13, input_names=["v"],
                      output_names=["f"], dynamic_axes={"v": {0: "batch"}, "f": {0: "batch"}})
    A0 = np.array([[0.0, 1.0], [-1.0, -2.0]])
    P = scipy.linalg.solve_continuous_lyapunov(A0.T, -np.eye(2))
    ck = {
        "format": "asnde-checkpoint/1.1",
        "name": "onnx-pendulum",
        "state_dim": 2, "input_dim": 1,
        "vector_field": {"inputs": "xu", "onnx": "onnx-pendulum-f.onnx"},
        "metric": {"kind": "constant", "M": P.tolist()},
        "certificate": {"lambda": 0.1},
        "domain": {"x": [[-1, 1], [-1, 1]], "u": [[-0.5, 0.5]], "udot": [[-1, 1]]},
    }
    path = os.path.join(a.out, "onnx-pendulum.json")
    with open(path, "w") as fh:
        json.dump(ck, fh, indent=1)
        fh.write("\n")
    print("wrote", path, "and", graph)
    if a.exe:
        subprocess.run([a.exe, "sample", path, "--out", os.path.join(a.out, "onnx-pendulum-sample.json")], check=True)
        subprocess.run([a.exe, "verify", path, "--time-limit", "60",
                        "--out", os.path.join(a.out, "onnx-pendulum-cert.json")], check=True)


if __name__ == "__main__":
    main()
