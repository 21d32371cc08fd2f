#!/usr/bin/env python3
"""Writes the provable-margin benchmark models bench/margin-n{3,4,6,10}.json, each
with its margin proof bench/margin-nN.proof.json, and the same family at the
default initialization scale without a proof, bench/init-n{3,4,6}.json.

Each is a paper-size AS-NDE model (vector field 4 x 64 tanh on [x; u] with the
prior A = -I, metric 3 x 48 tanh on [x; u] with the tril factor, m = 1, lambda
0.3) whose networks are random with their weights scaled so that a norm argument
proves r = lambda_max(S) <= margin < 0 on the whole domain box:

  S = Mdot + A^T M + M A + 2 lambda M,  A = -I + J,  J = d net_f / dx
  lambda_max(S) <= -2 (1 - lambda) m_lo + 2 ||J|| m_hi + ||Mdot||,
  M = L L^T + eps I,  L = I + E:  m_lo >= (1 - ||E||)^2 + eps,  m_hi <= (1 + ||E||)^2 + eps,
  ||Mdot|| <= 2 ||L|| ||dL|| <= 2 (1 + ||E||) G_M ||(f, udot)||,

with ||J|| <= G_f, the product of the f network's layer norms (tanh' <= 1),
G_M the metric network's (softplus' and tanh' <= 1), ||E||_F from the output
layer's reach (|tanh| <= 1) and the softplus diagonal, ||f|| <= ||x|| + ||net_f||.
Every norm is a spectral norm computed by numpy in double and inflated by 1e-9
relative, so the proof is a computation, not a verified one: the verifier's
certificate is the rigorous statement, the proof says what to expect (100%
certified) and that the model was not tuned to the verifier.
"""
import json
import os

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
LAM = 0.3
EPS = 1e-3


def softplus(z):
    return np.log1p(np.exp(-abs(z))) + max(z, 0.0)


def mlp(rng, widths, scale):
    layers = []
    for i in range(len(widths) - 1):
        k = scale / np.sqrt(widths[i])
        layers.append({"weight": rng.uniform(-k, k, size=(widths[i + 1], widths[i])),
                       "bias": rng.uniform(-k, k, size=widths[i + 1]),
                       "activation": "tanh" if i < len(widths) - 2 else "identity"})
    return layers


def spectral(w):
    return float(np.linalg.norm(w, 2)) * (1 + 1e-9)


def model(n, seed, f_scale, m_scale):
    m = 1
    rng = np.random.default_rng(seed)
    f_layers = mlp(rng, [n + m] + [64] * 4 + [n], f_scale)
    m_layers = mlp(rng, [n + m] + [48] * 3 + [n * (n + 1) // 2], m_scale)
    # L_ii = softplus(l_ii) + eps near 1: the diagonal outputs' bias at softplus^-1(1 - eps).
    diag = [k for k, (i, j) in enumerate((i, j) for i in range(n) for j in range(i + 1)) if i == j]
    b0 = float(np.log(np.expm1(1 - EPS)))
    for k in diag:
        m_layers[-1]["bias"][k] = b0
    x_box = [[-1.5, 1.5]] * n
    u_box, udot_box = [[-2.0, 2.0]], [[-5.0, 5.0]]

    # The proof.
    G_f = np.prod([spectral(l["weight"]) for l in f_layers])  # ||d net_f / d(x, u)||
    G_M = np.prod([spectral(l["weight"]) for l in m_layers])
    W, b = m_layers[-1]["weight"], m_layers[-1]["bias"]
    reach = np.abs(W).sum(axis=1)  # |raw_k - b_k| <= sum |W_k.| (|tanh| <= 1)
    E2 = 0.0
    for k in range(len(b)):
        if k in diag:  # L_ii - 1 = softplus(raw) + eps - 1, raw in b0 +- reach
            dev = max(abs(softplus(b0 + reach[k]) + EPS - 1), abs(softplus(b0 - reach[k]) + EPS - 1))
        else:
            dev = abs(b[k]) + reach[k]
        E2 += dev ** 2
    E = np.sqrt(E2) * (1 + 1e-9)
    m_lo = (1 - E) ** 2 + EPS if E < 1 else EPS
    m_hi = (1 + E) ** 2 + EPS
    Wf, bf = f_layers[-1]["weight"], f_layers[-1]["bias"]
    net_f = np.sqrt(((np.abs(bf) + np.abs(Wf).sum(axis=1)) ** 2).sum())
    x_norm = np.sqrt(n * 1.5 ** 2)
    f_norm = x_norm + net_f
    v_norm = np.sqrt(f_norm ** 2 + 5.0 ** 2)
    mdot = 2 * (1 + E) * G_M * v_norm
    bound = -2 * (1 - LAM) * m_lo + 2 * G_f * m_hi + mdot if E < 1 else float("inf")
    ck = {
        "format": "asnde-checkpoint/1",
        "name": f"bench/margin-n{n}",
        "state_dim": n, "input_dim": m,
        "vector_field": {"inputs": "xu", "prior": {"A": (-np.eye(n)).tolist()},
                         "layers": [{"weight": l["weight"].tolist(), "bias": l["bias"].tolist(),
                                     "activation": l["activation"]} for l in f_layers]},
        "metric": {"kind": "network", "inputs": "xu", "eps": EPS,
                   "layers": [{"weight": l["weight"].tolist(), "bias": l["bias"].tolist(),
                               "activation": l["activation"]} for l in m_layers]},
        "certificate": {"lambda": LAM},
        "domain": {"x": x_box, "u": u_box, "udot": udot_box},
    }
    proof = {"checkpoint": f"margin-n{n}.json", "seed": seed, "f_scale": f_scale, "metric_scale": m_scale,
             "G_f": G_f, "G_M": G_M, "E_norm": E, "m_lo": m_lo, "m_hi": m_hi, "f_norm_max": f_norm,
             "Mdot_norm_max": mdot, "r_upper_bound": bound,
             "argument": "lambda_max(S) <= -2 (1 - lambda) m_lo + 2 G_f m_hi + 2 (1 + E) G_M ||(f, udot)||"}
    return ck, proof


def main():
    # Scales: the largest of a halving sequence from 1 (PyTorch's default init) whose
    # proof gives a margin of at least 0.05.
    for n, seed in [(3, 11), (4, 12), (6, 13), (10, 14)]:
        best = None
        s = 1.0
        while s > 1e-4 and best is None:
            got = model(n, seed, s, s / 4)
            if got[1]["r_upper_bound"] <= -0.05:
                best = got
            s *= 0.8
        ck, proof = best
        with open(os.path.join(HERE, f"margin-n{n}.json"), "w") as fh:
            json.dump(ck, fh)
            fh.write("\n")
        with open(os.path.join(HERE, f"margin-n{n}.proof.json"), "w") as fh:
            json.dump(proof, fh, indent=1)
            fh.write("\n")
        print(n, "scale", proof["f_scale"], "proven r <=", proof["r_upper_bound"])
    # The same family at PyTorch's default scale (f weights x 1, metric x 1/4):
    # no margin proof (the norm argument gives none), sampled max r about -1.25 to
    # -1.37; wide boxes are where their bounds fail (docs/benchmarks.md).
    for n, seed in [(3, 21), (4, 21), (6, 21)]:
        ck, _ = model(n, seed, 1.0, 0.25)
        ck["name"] = f"bench/init-n{n}"
        with open(os.path.join(HERE, f"init-n{n}.json"), "w") as fh:
            json.dump(ck, fh)
            fh.write("\n")


if __name__ == "__main__":
    main()
