#!/usr/bin/env python3
"""Writes tampered copies of an asnde-cert/1 certificate (with --boxes), one per
claim a reader could edit, for tests/verify_cli.sh: recheck must name each one
and exit 1.

usage: tamper_certificate.py CERT.json OUTDIR   (prints one file name per line)
"""
import copy
import json
import os
import sys


def main():
    cert, out = sys.argv[1], sys.argv[2]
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

    def leaf_bound(t):
        b = next(b for b in t["boxes"] if b["verdict"] == "undecided" and b["r_upper"] is not None)
        b["r_upper"] = b["r_lower"] if b["r_lower"] is not None else -1.0
    case("leaf_r_upper", leaf_bound)

    os.makedirs(out, exist_ok=True)
    for name, t in cases.items():
        path = os.path.join(out, name + ".json")
        json.dump(t, open(path, "w"))
        print(path)


if __name__ == "__main__":
    main()
