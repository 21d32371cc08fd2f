#!/usr/bin/env python3
"""Writes the demo checkpoint examples/duffing-demo.json and its data file.

The model is a *constructed*, not a trained, model of a heavily damped Duffing
oscillator x1' = x2, x2' = -2 x2 - x1 - 0.5 x1^3 + u (trained checkpoints of the
paper's Duffing, damping 0.4, come from the reference trainer). The vector field
is the linear part as a prior plus a 16-unit tanh network whose output layer is
a least-squares fit of the cubic stiffness -0.5 x1^3 over the domain (random
features, fixed seed). The metric is a small tanh network M(x, u) whose output
offset makes M at the origin a constant metric P that nearly contracts the
family x'' + 2 x' + k x = 0, k in [1, 7] (the stiffness range on the domain) at
rate 0.1, with small random weights so that M varies with x and u: a model that
contracts on most of its box but not all of it. Deterministic: the same file
every run.

examples/duffing-demo-data.csv holds trajectories of the same true system under
sums of sinusoids (RK4, dt 0.01), with u and udot recorded: the observed points
for `sample --hull`.
"""
import json
import os

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))


def softplus_inv(y):
    return np.log(np.expm1(y))


DAMPING = 2.0


def main():
    rng = np.random.default_rng(20261213)
    A0 = np.array([[0.0, 1.0], [-1.0, -DAMPING]])
    B0 = np.array([[0.0], [1.0]])
    xlo, xhi = np.array([-2.0, -2.0]), np.array([2.0, 2.0])

    # Random tanh features of x (standardized); the output layer is fitted to the
    # cubic -0.5 x1^3 and to its derivative -1.5 x1^2 (a Sobolev least-squares fit),
    # so that the network's Jacobian, which the residual reads, is right as well.
    mean, std = np.zeros(2), np.array([1.2, 1.2])
    H_UNITS = 24
    W1 = np.c_[rng.normal(0, 1.2, size=H_UNITS), rng.normal(0, 0.05, size=H_UNITS)]
    b1 = rng.normal(0, 1.0, size=H_UNITS)
    g = np.linspace(-2, 2, 41)
    X = np.array([[a, b] for a in g for b in g])
    Z = (X - mean) / std
    T = np.tanh(Z @ W1.T + b1)
    dT = (1 - T**2) * (W1[:, 0] / std[0])  # d tanh / d x1
    design = np.r_[np.c_[T, np.ones(len(T))], np.c_[dT, np.zeros(len(T))]]
    target = np.r_[-0.5 * X[:, 0] ** 3, -1.5 * X[:, 0] ** 2]
    coef, *_ = np.linalg.lstsq(design, target, rcond=None)
    W2 = np.zeros((2, H_UNITS))
    W2[1] = coef[:H_UNITS]
    b2 = np.array([0.0, coef[H_UNITS]])
    rms = np.sqrt(np.mean((np.c_[T, np.ones(len(T))] @ coef + 0.5 * X[:, 0] ** 3) ** 2))
    drms = np.sqrt(np.mean((dT @ coef[:H_UNITS] + 1.5 * X[:, 0] ** 2) ** 2))

    # Metric: L(0, 0) = chol(P - eps I), perturbed by a small network of (x, u).
    eps = 1e-3
    # Minimizer of max_k lambda_max(A(k)^T P + P A(k) + 0.2 P) / lambda_max(P), k in [1, 7]
    # (Nelder-Mead over P's three entries), scaled so that P_22 = 1.
    P = np.array([[4.0457, 0.9611], [0.9611, 1.0]])
    L0 = np.linalg.cholesky(P - eps * np.eye(2))
    # tril order (0,0), (1,0), (1,1); the diagonal passes through softplus(.) + eps
    offset = np.array([softplus_inv(L0[0, 0] - eps), L0[1, 0], softplus_inv(L0[1, 1] - eps)])
    M1 = rng.normal(0, 0.6, size=(8, 3))
    c1 = rng.normal(0, 0.3, size=8)
    M2 = rng.normal(0, 0.6, size=(8, 8))
    c2 = rng.normal(0, 0.3, size=8)
    M3 = rng.normal(0, 0.02, size=(3, 8))
    # Subtract the network's value at the origin so that L(0, 0) = L0 exactly in exact arithmetic.
    h0 = np.tanh(M2 @ np.tanh(c1) + c2)
    c3 = offset - M3 @ h0

    def layer(W, b, act):
        return {"weight": W.tolist(), "bias": b.tolist(), "activation": act}

    ckpt = {
        "format": "asnde-checkpoint/1",
        "name": "damped-duffing/demo-constructed",
        "state_dim": 2,
        "input_dim": 1,
        "vector_field": {
            "inputs": "x",
            "input_mean": mean.tolist(),
            "input_std": std.tolist(),
            "prior": {"A": A0.tolist(), "B": B0.tolist(), "c": [0.0, 0.0]},
            "layers": [layer(W1, b1, "tanh"), layer(W2, b2, "identity")],
        },
        "metric": {
            "kind": "network",
            "inputs": "xu",
            "eps": eps,
            "input_mean": [0.0, 0.0, 0.0],
            "input_std": [1.5, 1.5, 1.0],
            "layers": [layer(M1, c1, "tanh"), layer(M2, c2, "tanh"), layer(M3, c3, "identity")],
        },
        "certificate": {"lambda": 0.1},
        "domain": {"x": [[-2, 2], [-2, 2]], "u": [[-1, 1]], "udot": [[-3, 3]]},
        "metric_bounds": {"m_lo": 0.2, "m_hi": 6.0},
    }
    print("cubic fit: rms %.3g, derivative rms %.3g" % (rms, drms))
    with open(os.path.join(HERE, "duffing-demo.json"), "w") as fh:
        json.dump(ckpt, fh, indent=1, allow_nan=False)
        fh.write("\n")

    # Observed trajectories of the true system.
    def f(x, u):
        return np.array([x[1], -DAMPING * x[1] - x[0] - 0.5 * x[0] ** 3 + u])

    rows = []
    dt = 0.01
    for traj in range(8):
        a = rng.uniform(0.1, 0.35, 3)
        w = rng.uniform(0.3, 2.0, 3)
        ph = rng.uniform(0, 2 * np.pi, 3)
        u = lambda t: float(np.sum(a * np.sin(w * t + ph)))
        ud = lambda t: float(np.sum(a * w * np.cos(w * t + ph)))
        x = np.array([rng.uniform(-1.5, 1.5), rng.uniform(-1, 1)])
        for k in range(1000):
            t = k * dt
            if k % 10 == 0:
                rows.append((x[0], x[1], u(t), ud(t)))
            k1 = f(x, u(t))
            k2 = f(x + dt / 2 * k1, u(t + dt / 2))
            k3 = f(x + dt / 2 * k2, u(t + dt / 2))
            k4 = f(x + dt * k3, u(t + dt))
            x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    with open(os.path.join(HERE, "duffing-demo-data.csv"), "w") as fh:
        fh.write("# damped Duffing trajectories (true system, RK4 dt = 0.01, every 10th sample); see make_demo_checkpoint.py\n")
        fh.write("x1,x2,u1,udot1\n")
        for r in rows:
            fh.write(",".join("%.17g" % v for v in r) + "\n")


if __name__ == "__main__":
    main()
