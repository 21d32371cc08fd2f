#!/usr/bin/env python3
"""Writes the benchmark checkpoints bench/paper-size.json and bench/large.json.

paper-size: the paper's configuration, n = 2, m = 1: vector field 4 x 64 tanh on
[x; u] (four hidden layers of 64, an identity output layer), metric 3 x 48 tanh
on [x; u] with the tril factor. large: n = 6, m = 3, widths 128 (4 x 128 and
3 x 128). Weights are random (fixed seeds, PyTorch's default nn.Linear scale
U(-1/sqrt(in), 1/sqrt(in))): the speed of an evaluation does not depend on them.
"""
import json
import os

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))


def mlp(rng, widths, act):
    layers = []
    for i in range(len(widths) - 1):
        k = 1 / np.sqrt(widths[i])
        layers.append({
            "weight": rng.uniform(-k, k, size=(widths[i + 1], widths[i])).tolist(),
            "bias": rng.uniform(-k, k, size=widths[i + 1]).tolist(),
            "activation": act if i < len(widths) - 2 else "identity",
        })
    return layers


def checkpoint(name, n, m, fw, fdepth, mw, mdepth, seed):
    rng = np.random.default_rng(seed)
    return {
        "format": "asnde-checkpoint/1",
        "name": name,
        "state_dim": n,
        "input_dim": m,
        "vector_field": {
            "inputs": "xu",
            "prior": {"A": (-np.eye(n)).tolist()},
            "layers": mlp(rng, [n + m] + [fw] * fdepth + [n], "tanh"),
        },
        "metric": {
            "kind": "network", "inputs": "xu", "eps": 1e-3,
            "layers": mlp(rng, [n + m] + [mw] * mdepth + [n * (n + 1) // 2], "tanh"),
        },
        "certificate": {"lambda": 0.2},
        "domain": {"x": [[-1.5, 1.5]] * n, "u": [[-2, 2]] * m, "udot": [[-5, 5]] * m},
    }


def main():
    for fname, ck in [
        ("paper-size.json", checkpoint("bench/paper-size", 2, 1, 64, 4, 48, 3, 1)),
        ("large.json", checkpoint("bench/large", 6, 3, 128, 4, 128, 3, 2)),
    ]:
        with open(os.path.join(HERE, fname), "w") as fh:
            json.dump(ck, fh)
            fh.write("\n")


if __name__ == "__main__":
    main()
