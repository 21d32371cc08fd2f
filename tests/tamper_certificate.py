#!/usr/bin/env python3
"""Writes tampered copies of an asnde-cert/1 certificate (with --boxes), one per
claim a reader could edit, for tests/verify_cli.sh: recheck must name each one
and exit 1.

usage: tamper_certificate.py CERT.json OUTDIR EXE CHECKPOINT   (prints one file name per line)

EXE and CHECKPOINT evaluate r at an undecided leaf's centre (asnde-audit eval), so
that the leaf's edited r_upper is certainly false.
"""
import copy
import json
import os
import subprocess
import sys
import tempfile


def main():
    cert, out, exe, checkpoint = sys.argv[1:5]
    d = json.load(open(cert))
    boxes = d["boxes"]
    cases = {}

    def case(name, edit):
        t = copy.deepcopy(d)
        edit(t)
        cases[name] = t

    case("certified_fraction_1", lambda t: t.update(certified_fraction=1.0, violated_fraction=0.0,
                                                     undecided_fraction=0.0))
    case("undecided_0_complete", lambda t: t.update(undecided_fraction=0.0, stop_reason="complete",
                                                     certified_fraction=1 - t["violated_fraction"]))
    case("r_upper_bound", lambda t: t.update(r_upper_bound=-1.0))
    case("metric_eig_min_lower", lambda t: t.update(metric_eig_min_lower=1e3))
    case("b_u_upper", lambda t: t.update(b_u_upper=0.0))
    case("certified_set_r_upper", lambda t: t["certified_set"].update(r_upper_bound=-1e3))
    case("lambda", lambda t: t["model"].update({"lambda": t["model"]["lambda"] * 10}))

    def halve_domain(t):
        lo, hi = t["region"]["domain"][0]
        t["region"]["domain"][0] = [lo, (lo + hi) / 2]
        t["boxes"] = [b for b in t["boxes"] if b["hi"][0] <= (lo + hi) / 2]
    case("domain_halved", halve_domain)

    def gap(t):
        # an undecided box removed: the verdicts left are all still true
        i = next(i for i, b in enumerate(t["boxes"]) if b["verdict"] == "undecided")
        del t["boxes"][i]
        t["leaves"] = len(t["boxes"])
    case("gap", gap)
    case("no_boxes", lambda t: t.update(boxes=[], leaves=0))

    def moved_counterexample(t):
        b = next(b for b in t["boxes"] if b["verdict"] == "certified")
        n, m = t["model"]["state_dim"], t["model"]["input_dim"]
        z = [(lo + hi) / 2 for lo, hi in zip(b["lo"], b["hi"])]
        t["counterexample"].update(x=z[:n], u=z[n:n + m], udot=z[n + m:])
    case("counterexample_moved", moved_counterexample)
    case("counterexample_null", lambda t: t.update(counterexample=None))

    def r_at_centre(b):
        n, m = d["model"]["state_dim"], d["model"]["input_dim"]
        z = [(lo + hi) / 2 for lo, hi in zip(b["lo"], b["hi"])]
        names = [f"x{i + 1}" for i in range(n)] + [f"u{j + 1}" for j in range(m)] + [f"udot{j + 1}" for j in range(m)]
        with tempfile.TemporaryDirectory() as tmp:
            pts, res = os.path.join(tmp, "p.csv"), os.path.join(tmp, "r.csv")
            with open(pts, "w") as f:
                f.write(",".join(names) + "\n" + ",".join(repr(v) for v in z) + "\n")
            subprocess.run([exe, "eval", checkpoint, "--points", pts, "--out", res], check=True,
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            header, row = open(res).read().split("\n")[:2]
            return float(row.split(",")[header.split(",").index("r")])

    def leaf_bound(t):
        # Below r at the leaf's centre, so the edited claim is false. (A fixed low
        # value need not be: a leaf left undecided with its parent's loose bound
        # may have r below it everywhere, and recheck then proves the claim.)
        b = next(b for b in t["boxes"] if b["verdict"] == "undecided" and b["r_upper"] is not None)
        b["r_upper"] = r_at_centre(b) - 0.01
    case("leaf_r_upper", leaf_bound)

    os.makedirs(out, exist_ok=True)
    for name, t in cases.items():
        path = os.path.join(out, name + ".json")
        json.dump(t, open(path, "w"))
        print(path)


if __name__ == "__main__":
    main()
