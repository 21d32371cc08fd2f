#!/usr/bin/env python3
"""Reference trainer for the AS-NDE paper's protocol (Duffing and PMSM).

    python3 examples/python/train_asnde.py SYSTEM VARIANT [--iters N] [--seed S] [--out DIR]

SYSTEM: duffing | pmsm | cartpole (n = 4, m = 1: a cart-pole under a fixed LQR
feedback driven by an exogenous force) | quadrotor (n = 10, m = 3: C3M's 10-state
quadrotor under a fixed LQR feedback at hover, driven by exogenous rate commands).
VARIANT:
  node            plain NODE, f(x) reads the state only, no stability loss
  input-node      input-conditioned NODE f(x, u), no stability loss
  asnde-fixed     AS-NDE with a learned constant metric M
  asnde-adaptive  AS-NDE with M(x, u), a 3 x 48 tanh network
  ablation-mx     AS-NDE with M(x) (the metric reads the state only)
  ablation-nodmdu AS-NDE with M(x, u), but dM/du udot left out of the training residual

Every vector field is 4 x 64 tanh (four hidden layers, an affine output). Training:
fixed-step RK4 rollouts on 64-sample segments from the true initial state, Adam
1e-3, batch 32 segments, eps_M = 1e-3, the contraction weight ramped linearly
from zero over the first quarter, collocation 50% data / 25% rollout / 25%
jittered points, the checkpoint chosen by validation rollout error. Data are
simulated (see `duffing_data`, `pmsm_data`) and split by whole trajectory before
windowing. Writes DIR/SYSTEM-VARIANT.json (asnde-checkpoint/1, via asnde_export)
and DIR/SYSTEM-VARIANT.report.json (errors, seeds, settings, wall time).
Deterministic for a seed on one thread.
"""
import argparse
import json
import math
import os
import sys
import time

import numpy as np
import torch
from scipy.integrate import solve_ivp
from torch import nn

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from asnde_export import export_checkpoint  # noqa: E402

VARIANTS = ["node", "input-node", "asnde-fixed", "asnde-adaptive", "ablation-mx", "ablation-nodmdu"]
SEG = 64
EPS_M = 1e-3


# ----------------------------------------------------------------------------- data
def duffing_rhs(t, x, u):
    return [x[1], -0.4 * x[1] - x[0] - 0.5 * x[0] ** 3 + u(t)]


def duffing_data(seed):
    """Duffing x1' = x2, x2' = -0.4 x2 - x1 - 0.5 x1^3 + u. Initial states uniform in
    [-1.5, 1.5] x [-1, 1]; training / validation commands: sums of three sinusoids,
    amplitudes U(0.1, 0.4), frequencies U(0.2, 1.2) rad/s, phases U(0, 2 pi); test:
    frequencies U(1.6, 3.0) rad/s (a disjoint band) and step sequences. DOP853,
    rtol 1e-10, sampled every 0.05 s for 20 s."""
    rng = np.random.default_rng(seed)
    dt, T = 0.05, 400
    t = np.arange(T) * dt

    def sines(band):
        a, w, p = rng.uniform(0.1, 0.4, 3), rng.uniform(*band, 3), rng.uniform(0, 2 * np.pi, 3)
        return (lambda s: float(np.sum(a * np.sin(w * s + p))), lambda s: float(np.sum(a * w * np.cos(w * s + p))))

    def steps():
        times = [0.0]
        while times[-1] < t[-1]:
            times.append(times[-1] + rng.uniform(2, 5))
        levels = rng.uniform(-0.8, 0.8, len(times))
        return (lambda s: float(levels[np.searchsorted(times, s, side="right") - 1]), lambda s: 0.0, times)

    def simulate(u, ud, breaks=None):
        x0 = [rng.uniform(-1.5, 1.5), rng.uniform(-1, 1)]
        pieces = [0.0] + [b for b in (breaks or [])[1:] if b < t[-1]] + [t[-1]]
        xs, x = [], np.array(x0)
        for a, b in zip(pieces[:-1], pieces[1:]):
            mid = 0.5 * (a + b)
            uu = (lambda s, c=u(mid): c) if breaks else u
            ts = t[(t >= a) & ((t < b) | (b == t[-1]))]
            sol = solve_ivp(duffing_rhs, (a, b), x, args=(uu,), method="DOP853", rtol=1e-10, atol=1e-12,
                            t_eval=ts, max_step=0.05)
            xs.append(sol.y.T)
            x = solve_ivp(duffing_rhs, (a, b), x, args=(uu,), method="DOP853", rtol=1e-10, atol=1e-12).y[:, -1]
        X = np.concatenate(xs)[:T]
        U = np.array([[u(s)] for s in t])
        UD = np.array([[ud(s)] for s in t])
        mask = np.ones(T, bool)
        if breaks:
            for b in breaks[1:]:
                k = int(round(b / dt))
                mask[max(0, k - 1):k + 2] = False  # udot undefined at a jump
        return {"x": X, "u": U, "udot": UD, "mask": mask}

    train = [simulate(*sines((0.2, 1.2))) for _ in range(40)]
    val = [simulate(*sines((0.2, 1.2))) for _ in range(8)]
    test = [simulate(*sines((1.6, 3.0))) for _ in range(8)] + [simulate(*steps()[:2], steps()[2]) for _ in range(4)]
    return {"dt": dt, "train": train, "val": val, "test": test, "n": 2, "m": 1, "lam": 0.1,
            "x_names": ["x1", "x2"], "u_names": ["u"]}


PMSM = {"R": 0.958, "L": 5.25e-3, "psi": 0.1827}  # surface-mounted PMSM, L_d = L_q (see docs/trained-models.md)


def pmsm_data(seed):
    """Surface-mounted PMSM in the dq frame, i_d' = (v_d - R i_d + w L i_q) / L,
    i_q' = (v_q - R i_q - w (L i_d + psi)) / L, under a discrete PI current controller
    (10 kHz, bandwidth 1000 rad/s, with decoupling) tracking filtered random current
    steps. Disturbances: resistance drift (x U(0.8, 1.3) per run, the controller and
    the model do not know it), inverter dead time (2 V, smooth sign of the current),
    current-sensor noise (0.02 A rms). Recorded: measured currents, commanded
    voltages, electrical speed. Split by speed band and torque: training and
    validation at w_e in [100, 500] rad/s with |i_q*| <= 4 A; test at w_e in
    [600, 900] rad/s with |i_q*| <= 6 A. 0.1 s per run."""
    rng = np.random.default_rng(seed)
    R, L, psi = PMSM["R"], PMSM["L"], PMSM["psi"]
    dt, T, sub = 1e-4, 1000, 10
    wc = 1000.0
    Kp, Ki = L * wc, R * wc

    def run(speed_band, iq_max):
        Rp = R * rng.uniform(0.8, 1.3)
        w0, w1 = rng.uniform(*speed_band, 2)
        i = np.array([rng.uniform(-1, 0), rng.uniform(-iq_max, iq_max) * 0.5])
        ref, refs, integ = i.copy(), i.copy(), np.zeros(2)
        next_switch = 0
        X, U = np.zeros((T, 2)), np.zeros((T, 3))
        for k in range(T):
            if k >= next_switch:
                ref = np.array([rng.uniform(-3, 0), rng.uniform(-iq_max, iq_max)])
                next_switch = k + rng.integers(100, 300)
            refs += (ref - refs) * (dt / 2e-3)  # reference filter, 2 ms
            w = w0 + (w1 - w0) * k / T
            e = refs - i
            integ += e * dt
            v = Kp * e + Ki * integ + np.array([-w * L * i[1], w * (L * i[0] + psi)])
            X[k] = i + rng.normal(0, 0.02, 2)
            U[k] = [v[0], v[1], w]
            vp = v - 2.0 * np.tanh(i / 0.1)  # dead time
            h = dt / sub
            for _ in range(sub):
                def f(ii):
                    return np.array([(vp[0] - Rp * ii[0] + w * L * ii[1]) / L,
                                     (vp[1] - Rp * ii[1] - w * (L * ii[0] + psi)) / L])
                k1 = f(i); k2 = f(i + h / 2 * k1); k3 = f(i + h / 2 * k2); k4 = f(i + h * k3)
                i = i + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        UD = np.zeros_like(U)
        UD[:-1] = (U[1:] - U[:-1]) / dt
        UD[-1] = UD[-2]
        return {"x": X, "u": U, "udot": UD, "mask": np.ones(T, bool)}

    train = [run((100, 500), 4) for _ in range(40)]
    val = [run((100, 500), 4) for _ in range(8)]
    test = [run((600, 900), 6) for _ in range(12)]
    return {"dt": dt, "train": train, "val": val, "test": test, "n": 2, "m": 3, "lam": 50.0,
            "x_names": ["i_d", "i_q"], "u_names": ["v_d", "v_q", "w_e"]}


def closed_loop_data(rhs, n, m, x0_box, amp, band, dt, T, runs, seed, sub=10):
    """Trajectories of a closed loop x' = rhs(x, v) driven by the exogenous input v:
    per channel a sum of three sinusoids (amplitude U(0.2, 1) amp / 3 each, frequency
    in `band` rad/s, phase U(0, 2 pi)), so v and its rate are known exactly;
    initial states uniform in x0_box; fixed-step RK4 with `sub` steps per sample."""
    rng = np.random.default_rng(seed)
    t = np.arange(T) * dt

    def one(bnd):
        a = rng.uniform(0.2, 1.0, (m, 3)) * np.asarray(amp)[:, None] / 3
        w = rng.uniform(*bnd, (m, 3))
        p = rng.uniform(0, 2 * np.pi, (m, 3))
        v = lambda s: (a * np.sin(w * s + p)).sum(1)
        vd = lambda s: (a * w * np.cos(w * s + p)).sum(1)
        x = np.array([rng.uniform(lo, hi) for lo, hi in x0_box])
        X, U, UD = np.zeros((T, n)), np.zeros((T, m)), np.zeros((T, m))
        h = dt / sub
        for k in range(T):
            X[k], U[k], UD[k] = x, v(t[k]), vd(t[k])
            for j in range(sub):
                s = t[k] + j * h
                k1 = rhs(x, v(s)); k2 = rhs(x + h / 2 * k1, v(s + h / 2))
                k3 = rhs(x + h / 2 * k2, v(s + h / 2)); k4 = rhs(x + h * k3, v(s + h))
                x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        return {"x": X, "u": U, "udot": UD, "mask": np.ones(T, bool)}

    lo_band, hi_band = band
    train = [one(lo_band) for _ in range(runs)]
    val = [one(lo_band) for _ in range(max(2, runs // 5))]
    test = [one(hi_band) for _ in range(max(2, runs // 4))]
    return train, val, test


def lqr_gain(A, B, Q, R):
    from scipy.linalg import solve_continuous_are
    P = solve_continuous_are(A, B, Q, R)
    return np.linalg.solve(R, B.T @ P)


def cartpole_data(seed):
    """Cart-pole (cart 1 kg, pole 0.1 kg, half-length 0.5 m, g = 9.81) balanced upright by
    a fixed LQR state feedback F = -K x + v, v the exogenous input (a force, N; the
    learned model's u). States (p, p', theta, theta'); the standard frictionless
    equations. Training and validation inputs: sinusoids at 0.3 to 1.5 rad/s with
    amplitude up to 2 N; test: 1.5 to 3 rad/s. Initial states p in [-0.5, 0.5] m,
    theta in [-0.15, 0.15] rad, velocities in [-0.2, 0.2]. 0.02 s sampling, 10 s runs."""
    mc, mp, l, g = 1.0, 0.1, 0.5, 9.81
    tot = mc + mp

    def plant(x, F):
        p, pd, th, thd = x
        s, c = np.sin(th), np.cos(th)
        tmp = (F + mp * l * thd ** 2 * s) / tot
        thdd = (g * s - c * tmp) / (l * (4 / 3 - mp * c ** 2 / tot))
        pdd = tmp - mp * l * thdd * c / tot
        return np.array([pd, pdd, thd, thdd])

    # The linearization at the upright equilibrium, by central differences.
    A = np.zeros((4, 4))
    for j in range(4):
        e = np.zeros(4); e[j] = 1e-6
        A[:, j] = (plant(e, 0.0) - plant(-e, 0.0)) / 2e-6
    B = ((plant(np.zeros(4), 1e-6) - plant(np.zeros(4), -1e-6)) / 2e-6)[:, None]
    K = lqr_gain(A, B, np.diag([1.0, 1.0, 10.0, 1.0]), np.array([[1.0]]))
    rhs = lambda x, v: plant(x, float(-K[0] @ x + v[0]))
    box = [(-0.5, 0.5), (-0.2, 0.2), (-0.15, 0.15), (-0.2, 0.2)]
    train, val, test = closed_loop_data(rhs, 4, 1, box, [2.0], ((0.3, 1.5), (1.5, 3.0)), 0.02, 500, 40, seed)
    return {"dt": 0.02, "train": train, "val": val, "test": test, "n": 4, "m": 1, "lam": 0.1,
            "x_names": ["p", "p_dot", "theta", "theta_dot"], "u_names": ["v"], "controller": {"K": K.tolist()}}


def quadrotor_data(seed):
    """The 10-state quadrotor of C3M (Sun, Jha, Fan 2020) and of the immrax-based
    contraction work: position p (3), velocity v (3), normalized thrust f, roll, pitch,
    yaw; v' = g e3 - f R(roll, pitch, yaw) e3 (z down, unit mass), f' and the angles'
    rates the commands. A fixed LQR feedback at hover (f = g) closes the loop;
    the exogenous input (m = 3) adds to the thrust-rate, roll-rate and pitch-rate
    commands (the yaw-rate command is the feedback's alone). Training inputs:
    sinusoids at 0.3 to 1.5 rad/s (amplitudes 2, 0.5, 0.5); test: 1.5 to 3 rad/s.
    Initial positions in [-1, 1] m, velocities [-0.3, 0.3] m/s, thrust g +- 0.5,
    angles +- 0.1 rad. 0.02 s sampling, 8 s runs."""
    g = 9.81

    def plant(x, w):
        vx, vy, vz, f, ph, th, ps = x[3:]
        cph, sph, cth, sth, cps, sps = np.cos(ph), np.sin(ph), np.cos(th), np.sin(th), np.cos(ps), np.sin(ps)
        acc = np.array([-f * (cph * sth * cps + sph * sps), -f * (cph * sth * sps - sph * cps), g - f * cph * cth])
        return np.r_[x[3:6], acc, w]

    x_eq = np.zeros(10); x_eq[6] = g
    A = np.zeros((10, 10)); B = np.zeros((10, 4))
    for j in range(10):
        e = np.zeros(10); e[j] = 1e-6
        A[:, j] = (plant(x_eq + e, np.zeros(4)) - plant(x_eq - e, np.zeros(4))) / 2e-6
    for j in range(4):
        e = np.zeros(4); e[j] = 1e-6
        B[:, j] = (plant(x_eq, e) - plant(x_eq, -e)) / 2e-6
    K = lqr_gain(A, B, np.diag([1, 1, 1, 1, 1, 1, 0.5, 2, 2, 1.0]), np.eye(4))
    rhs = lambda x, v: plant(x, -K @ (x - x_eq) + np.r_[v, 0.0])
    box = [(-1, 1)] * 3 + [(-0.3, 0.3)] * 3 + [(g - 0.5, g + 0.5)] + [(-0.1, 0.1)] * 3
    train, val, test = closed_loop_data(rhs, 10, 3, box, [2.0, 0.5, 0.5], ((0.3, 1.5), (1.5, 3.0)), 0.02, 400,
                                        40, seed)
    return {"dt": 0.02, "train": train, "val": val, "test": test, "n": 10, "m": 3, "lam": 0.1,
            "x_names": ["px", "py", "pz", "vx", "vy", "vz", "f", "roll", "pitch", "yaw"],
            "u_names": ["v_f", "v_roll", "v_pitch"], "controller": {"K": K.tolist()}}


# ----------------------------------------------------------------------------- models
def mlp(k_in, k_out, width, depth):
    layers, w = [], k_in
    for _ in range(depth):
        layers += [nn.Linear(w, width), nn.Tanh()]
        w = width
    layers.append(nn.Linear(w, k_out))
    return nn.Sequential(*layers)


class VectorField(nn.Module):
    def __init__(self, n, m, reads_u, mean, std, scale):
        super().__init__()
        self.reads_u, self.n = reads_u, n
        k = n + (m if reads_u else 0)
        self.net = mlp(k, n, 64, 4)
        self.register_buffer("mean", torch.as_tensor(mean[:k], dtype=torch.float32))
        self.register_buffer("std", torch.as_tensor(std[:k], dtype=torch.float32))
        self.register_buffer("scale", torch.as_tensor(scale, dtype=torch.float32))

    def forward(self, x, u):
        v = torch.cat([x, u], -1) if self.reads_u else x
        return self.scale * self.net((v - self.mean) / self.std)


class Metric(nn.Module):
    """kind: identity | constant | network; reads_u for the network."""

    def __init__(self, kind, n, m, reads_u, mean, std):
        super().__init__()
        self.kind, self.n, self.reads_u = kind, n, reads_u
        self.rows, self.cols = torch.tril_indices(n, n)
        p = n * (n + 1) // 2
        # Start near M = I: softplus^-1(1 - eps) on the diagonal, zero below.
        init = torch.zeros(p)
        init[self.rows == self.cols] = math.log(math.expm1(1 - EPS_M))
        if kind == "constant":
            self.l0 = nn.Parameter(init)
        elif kind == "network":
            k = n + (m if reads_u else 0)
            self.net = mlp(k, p, 48, 3)
            with torch.no_grad():
                self.net[-1].weight.mul_(0.1)
                self.net[-1].bias.copy_(init)
            self.register_buffer("mean", torch.as_tensor(mean[:k], dtype=torch.float32))
            self.register_buffer("std", torch.as_tensor(std[:k], dtype=torch.float32))

    def factor(self, l):
        diag = self.rows == self.cols
        vals = torch.where(diag, nn.functional.softplus(l) + EPS_M, l)
        L = torch.zeros(*l.shape[:-1], self.n, self.n, dtype=l.dtype)
        L[..., self.rows, self.cols] = vals
        return L

    def forward(self, x, u):
        """M at the points (batch), and l (the raw factor outputs) for derivatives."""
        if self.kind == "identity":
            return torch.eye(self.n).expand(x.shape[0], self.n, self.n), None
        if self.kind == "constant":
            l = self.l0.expand(x.shape[0], -1)
        else:
            v = torch.cat([x, u], -1) if self.reads_u else x
            l = self.net((v - self.mean) / self.std)
        L = self.factor(l)
        return L @ L.transpose(-1, -2) + EPS_M * torch.eye(self.n), l


def residual(f, metric, x, u, ud, lam, with_dmdu=True):
    """r = lambda_max(S) at collocation points, differentiable in the parameters."""
    x = x.detach().requires_grad_(True)
    u = u.detach().requires_grad_(True)
    fx = f(x, u)
    n = x.shape[1]
    A = torch.stack([torch.autograd.grad(fx[:, i].sum(), x, create_graph=True)[0] for i in range(n)], 1)
    M, l = metric(x, u)
    Mdot = torch.zeros_like(M)
    if metric.kind == "network":
        # Directional derivative of the factor along (f, udot): one tangent per output of l.
        dl = []
        for k in range(l.shape[1]):
            gx, gu = torch.autograd.grad(l[:, k].sum(), (x, u), create_graph=True, allow_unused=True)
            d = (gx * fx).sum(1) if gx is not None else torch.zeros(x.shape[0])
            if with_dmdu and gu is not None:
                d = d + (gu * ud).sum(1)
            dl.append(d)
        dl = torch.stack(dl, 1)
        diag = metric.rows == metric.cols
        slope = torch.where(diag, torch.sigmoid(l), torch.ones_like(l))
        dL = torch.zeros_like(M)
        dL[:, metric.rows, metric.cols] = slope * dl
        Lf = metric.factor(l)
        G = dL @ Lf.transpose(1, 2)
        Mdot = G + G.transpose(1, 2)
    MA = M @ A
    S = Mdot + MA.transpose(1, 2) + MA + 2 * lam * M
    return torch.linalg.eigvalsh(S)[:, -1], M


def rk4_rollout(f, x0, U, dt):
    """x0 (B, n); U (B, T, m) sampled inputs, linearly interpolated; returns (B, T, n)."""
    xs, x = [x0], x0
    for k in range(U.shape[1] - 1):
        u0, u1 = U[:, k], U[:, k + 1]
        um = 0.5 * (u0 + u1)
        k1 = f(x, u0)
        k2 = f(x + 0.5 * dt * k1, um)
        k3 = f(x + 0.5 * dt * k2, um)
        k4 = f(x + dt * k3, u1)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        xs.append(x)
    return torch.stack(xs, 1)


def windows(trajs, stride):
    X, U, UD, MK = [], [], [], []
    for tr in trajs:
        for s in range(0, len(tr["x"]) - SEG + 1, stride):
            X.append(tr["x"][s:s + SEG]); U.append(tr["u"][s:s + SEG])
            UD.append(tr["udot"][s:s + SEG]); MK.append(tr["mask"][s:s + SEG])
    t = lambda a: torch.tensor(np.array(a), dtype=torch.float32)
    return t(X), t(U), t(UD), torch.tensor(np.array(MK))


def nrmse(pred, true):
    e = np.concatenate([p - t for p, t in zip(pred, true)])
    y = np.concatenate(true)
    return float(np.sqrt((e ** 2).sum() / ((y - y.mean(0)) ** 2).sum()))


def rollout_full(f, trajs, dt):
    with torch.no_grad():
        out = []
        for tr in trajs:
            x0 = torch.tensor(tr["x"][:1], dtype=torch.float32)
            U = torch.tensor(tr["u"][None], dtype=torch.float32)
            out.append(rk4_rollout(f, x0, U, dt)[0].numpy().astype(np.float64))
        return out


# ----------------------------------------------------------------------------- training
def train(system, variant, iters, seed, out_dir):
    torch.set_num_threads(1)
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed + 1)
    data = SYSTEMS[system](2026)
    n, m, dt, lam = data["n"], data["m"], data["dt"], data["lam"]
    allx = np.concatenate([t["x"] for t in data["train"]])
    allu = np.concatenate([t["u"] for t in data["train"]])
    allud = np.concatenate([t["udot"][t["mask"]] for t in data["train"]])
    dxdt = np.concatenate([np.gradient(t["x"], dt, axis=0) for t in data["train"]])
    mean = np.r_[allx.mean(0), allu.mean(0)]
    std = np.r_[allx.std(0), allu.std(0)]
    std[std == 0] = 1.0
    xstd = torch.tensor(allx.std(0), dtype=torch.float32)

    reads_u = variant != "node"
    metric_kind = {"node": "identity", "input-node": "identity", "asnde-fixed": "constant"}.get(variant, "network")
    metric_u = variant != "ablation-mx"
    stability = variant not in ("node", "input-node")
    f = VectorField(n, m, reads_u, mean, std, dxdt.std(0))
    metric = Metric(metric_kind, n, m, metric_u, mean, std)
    params = list(f.parameters()) + list(metric.parameters())
    opt = torch.optim.Adam(params, lr=1e-3)

    Xtr, Utr, UDtr, MKtr = windows(data["train"], 16)
    Xva, Uva, _, _ = windows(data["val"], SEG)
    lo = np.r_[allx.min(0), allu.min(0)]
    hi = np.r_[allx.max(0), allu.max(0)]
    jitter = torch.tensor(0.05 * (hi - lo), dtype=torch.float32)
    m_lo, m_hi = 0.1, 10.0

    best, best_state, history = float("inf"), None, []
    t0 = time.time()
    for it in range(iters + 1):
        if it % 100 == 0 or it == iters:
            with torch.no_grad():
                pv = rk4_rollout(f, Xva[:, 0], Uva, dt)
                val = float((((pv - Xva) / xstd) ** 2).mean())
            history.append((it, val))
            if val < best:
                best = val
                best_state = ({k: v.clone() for k, v in f.state_dict().items()},
                              {k: v.clone() for k, v in metric.state_dict().items()})
        if it == iters:
            break
        idx = torch.as_tensor(rng.integers(0, len(Xtr), 32))
        X, U, UD, MK = Xtr[idx], Utr[idx], UDtr[idx], MKtr[idx]
        pred = rk4_rollout(f, X[:, 0], U, dt)
        loss = (((pred - X) / xstd) ** 2).mean()
        if stability:
            # Collocation: 32 data points, 16 rollout points, 16 jittered data points.
            b = torch.as_tensor(rng.integers(0, 32, 64))
            k = torch.as_tensor(rng.integers(0, SEG, 64))
            ok = MK[b, k]
            xd, ud_, udd = X[b, k], U[b, k], UD[b, k]
            xc = torch.cat([xd[:32], pred[b[32:48], k[32:48]].detach(),
                            xd[48:] + (2 * torch.rand(16, n) - 1) * jitter[:n]])
            uc = torch.cat([ud_[:48], ud_[48:] + (2 * torch.rand(16, m) - 1) * jitter[n:]])
            r, M = residual(f, metric, xc[ok], uc[ok], udd[ok], lam, with_dmdu=variant != "ablation-nodmdu")
            tau = 0.1
            l_ctr = (nn.functional.softplus(r / (tau * lam)) * tau).mean()
            ev = torch.linalg.eigvalsh(M)
            l_met = (torch.relu(m_lo - ev[:, 0]) ** 2 + torch.relu(ev[:, -1] - m_hi) ** 2).mean()
            ramp = min(1.0, it / (0.25 * iters))
            loss = loss + ramp * 1.0 * l_ctr + 0.1 * l_met
        opt.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(params, 10.0)
        opt.step()
    wall = time.time() - t0
    f.load_state_dict(best_state[0])
    metric.load_state_dict(best_state[1])

    # Evaluation on the held-out test runs (full-length rollouts from the measured start).
    test_pred = rollout_full(f, data["test"], dt)
    test_true = [t["x"] for t in data["test"]]
    val_pred = rollout_full(f, data["val"], dt)
    report = {
        "system": system, "variant": variant, "seed": seed, "data_seed": 2026, "iterations": iters,
        "wall_time_s": wall, "torch": torch.__version__, "threads": 1,
        "settings": {"segment": SEG, "batch": 32, "optimizer": "Adam", "lr": 1e-3, "eps_M": EPS_M, "lambda": lam,
                     "rk4_dt": dt, "contraction_ramp": "linear over the first quarter", "tau": 0.1,
                     "collocation": "50% data / 25% rollout / 25% jitter (5% of range)", "grad_clip": 10.0,
                     "metric_bounds_penalty": [m_lo, m_hi]},
        "validation_history": history,
        "selected_validation_mse": best,
        "validation_nrmse": nrmse(val_pred, [t["x"] for t in data["val"]]),
        "test_rollout_nrmse": nrmse(test_pred, test_true),
        "test_rmse_per_channel": dict(zip(data["x_names"], np.sqrt(np.mean(np.concatenate(
            [p - t for p, t in zip(test_pred, test_true)]) ** 2, axis=0)).tolist())),
        "test_horizon_s": dt * (len(test_true[0]) - 1),
    }
    # The audit domain: the training data's range of x, u and udot.
    ud_lo, ud_hi = allud.min(0), allud.max(0)
    domain = {"x": [[float(a), float(b)] for a, b in zip(allx.min(0), allx.max(0))],
              "u": [[float(a), float(b)] for a, b in zip(allu.min(0), allu.max(0))],
              "udot": [[float(a), float(b)] for a, b in zip(ud_lo, ud_hi)]}
    name = f"{system}/{variant}"
    path = os.path.join(out_dir, f"{system}-{variant}.json")
    kf = n + (m if reads_u else 0)
    kmet = n + (m if metric_u else 0)
    if metric_kind == "identity":
        met = "identity"
    elif metric_kind == "constant":
        with torch.no_grad():
            met = metric(torch.zeros(1, n), torch.zeros(1, m))[0][0].double()
    else:
        met = metric.net
    export_checkpoint(path, name=name, state_dim=n, input_dim=m, vector_field=f.net,
                      field_inputs="xu" if reads_u else "x", field_mean=f.mean[:kf], field_std=f.std[:kf],
                      field_scale=f.scale, metric=met, metric_kind="network", metric_inputs="xu" if metric_u else "x",
                      metric_eps=EPS_M,
                      metric_mean=metric.mean[:kmet] if metric_kind == "network" else None,
                      metric_std=metric.std[:kmet] if metric_kind == "network" else None,
                      lam=lam, domain=domain, metric_bounds={"m_lo": m_lo, "m_hi": m_hi})
    with open(os.path.join(out_dir, f"{system}-{variant}.report.json"), "w") as fh:
        json.dump(report, fh, indent=1)
    # The observed points, for `sample --hull` and the verifier's tube (every 4th sample).
    data_csv = os.path.join(out_dir, f"{system}-data.csv")
    if not os.path.exists(data_csv):
        cols = [f"x{i+1}" for i in range(n)] + [f"u{j+1}" for j in range(m)] + [f"udot{j+1}" for j in range(m)]
        rows = np.concatenate([np.c_[t["x"], t["u"], t["udot"]][t["mask"]][::4] for t in data["train"]])
        np.savetxt(data_csv, rows, delimiter=",", header=",".join(cols), comments="", fmt="%.10g")
    print(f"{name}: test NRMSE {report['test_rollout_nrmse']:.4f}, val NRMSE {report['validation_nrmse']:.4f}, "
          f"{wall:.0f} s")


SYSTEMS = {"duffing": duffing_data, "pmsm": pmsm_data, "cartpole": cartpole_data, "quadrotor": quadrotor_data}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("system", choices=sorted(SYSTEMS))
    ap.add_argument("variant", choices=VARIANTS)
    ap.add_argument("--iters", type=int, default=1200)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--out", default=os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "trained"))
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    train(args.system, args.variant, args.iters, args.seed, args.out)


if __name__ == "__main__":
    main()
