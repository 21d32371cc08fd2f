#!/usr/bin/env python3
"""The paper's Table I from real runs: audits every trained checkpoint under
examples/trained/ with `asnde-audit sample` and writes the comparison table
(method, Duffing 20-s rollout NRMSE, PMSM i_d RMSE in A, violation % of
lambda_max(S) > 0 on the domain box, both systems) as LaTeX (booktabs) and Markdown,
with the seeds. Numbers come from the training reports (errors) and from the
audit JSON (violations); nothing is typed in by hand.

usage: make_table.py [--exe build/asnde-audit] [--points N] [--out DIR]
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
TRAINED = os.path.join(HERE, "trained")
ROWS = [("node", "NODE"), ("input-node", "Input-conditioned NODE"), ("asnde-fixed", "AS-NDE, fixed $M$"),
        ("asnde-adaptive", "AS-NDE, adaptive $M$"), ("ablation-mx", "Ablation: $M(x)$"),
        ("ablation-nodmdu", "Ablation: no $\\partial M/\\partial u$ term")]


def audit(exe, ckpt, points, tmp):
    out = os.path.join(tmp, os.path.basename(ckpt) + ".audit.json")
    subprocess.run([exe, "sample", ckpt, "--sobol", str(points), "--seed", "0", "--out", out], check=True,
                   stderr=subprocess.DEVNULL)
    with open(out) as fh:
        return json.load(fh)["regions"]["interior"]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--exe", default=os.path.join(HERE, "..", "build", "asnde-audit"))
    ap.add_argument("--points", type=int, default=65536)
    ap.add_argument("--out", default=TRAINED)
    ap.add_argument("--check", action="store_true",
                    help="write into --out, then fail unless the tables equal the committed ones")
    args = ap.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for key, label in ROWS:
            cells = {"label": label}
            for system in ["duffing", "pmsm"]:
                ck = os.path.join(TRAINED, f"{system}-{key}.json")
                rep = os.path.join(TRAINED, f"{system}-{key}.report.json")
                if not (os.path.exists(ck) and os.path.exists(rep)):
                    print(f"missing {ck} or its report", file=sys.stderr)
                    return 2
                with open(rep) as fh:
                    r = json.load(fh)
                a = audit(args.exe, ck, args.points, tmp)
                cells[system] = {"nrmse": r["test_rollout_nrmse"], "rmse": r["test_rmse_per_channel"],
                                 "viol": 100 * a["violation_rate"],
                                 "ci": [100 * c for c in a["violation_rate_ci95"]], "seed": r["seed"],
                                 "r_max": a["r_max"], "r_p95": a["r_quantiles"]["p95"]}
            rows.append(cells)
    tex = [r"\begin{tabular}{lcccc}", r"\toprule",
           r"Method & Duffing NRMSE & PMSM $i_d$ RMSE & \multicolumn{2}{c}{Violation (\%) $\lambda_{\max}(S)>0$}\\",
           r" & (20-s rollout) & (A) & Duffing & PMSM\\", r"\midrule"]
    md = ["| Method | Duffing NRMSE (20-s rollout) | PMSM i_d RMSE (A) | Duffing violation % [95% CI] | "
          "PMSM violation % [95% CI] | seed |", "|---|---|---|---|---|---|"]
    for c in rows:
        d, p = c["duffing"], c["pmsm"]
        tex.append(f"{c['label']} & ${d['nrmse']:.3f}$ & ${p['rmse']['i_d']:.3f}$ & ${d['viol']:.1f}$ & "
                   f"${p['viol']:.1f}$\\\\")
        md.append(f"| {c['label'].replace('$', '')} | {d['nrmse']:.3f} | {p['rmse']['i_d']:.3f} | "
                  f"{d['viol']:.1f} [{d['ci'][0]:.1f}, {d['ci'][1]:.1f}] | "
                  f"{p['viol']:.1f} [{p['ci'][0]:.1f}, {p['ci'][1]:.1f}] | {d['seed']} |")
    tex += [r"\bottomrule", r"\end{tabular}"]
    md.append("")
    md.append(f"Violations: `asnde-audit sample --sobol {args.points} --seed 0` on each checkpoint's domain box "
              "(the training data's range of x, u and udot); sampled evidence, not a proof. NODE and "
              "input-conditioned NODE have no metric: their violations are of the Euclidean certificate (M = I).")
    os.makedirs(args.out, exist_ok=True)
    with open(os.path.join(args.out, "table.tex"), "w") as fh:
        fh.write("\n".join(tex) + "\n")
    with open(os.path.join(args.out, "table.md"), "w") as fh:
        fh.write("\n".join(md) + "\n")
    print("\n".join(md))
    if args.check:
        for name in ["table.md", "table.tex"]:
            with open(os.path.join(args.out, name)) as a, open(os.path.join(TRAINED, name)) as b:
                if a.read() != b.read():
                    print(f"{name} differs from the committed examples/trained/{name}", file=sys.stderr)
                    return 1
        print("the committed tables reproduce")
    return 0


if __name__ == "__main__":
    sys.exit(main())
