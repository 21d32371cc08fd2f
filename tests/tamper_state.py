#!/usr/bin/env python3
"""Writes tampered copies of an asnde-verify-state/1 file, one per way a resumed
run could be fooled, for tests/verify_cli.sh: `verify --resume` must refuse each
with exit 2 and write nothing.

usage: tamper_state.py STATE.json OUTDIR   (prints one file name per line)
"""
import copy
import json
import os
import sys

CERTIFIED, VIOLATED, UNDECIDED = 0, 1, 2  # the state's verdict codes


def main():
    state, out = sys.argv[1], sys.argv[2]
    d = json.load(open(state))
    cases = {}

    def case(name, edit):
        t = copy.deepcopy(d)
        edit(t)
        cases[name] = t

    def relabel(t):
        # a violated leaf (else an undecided one) relabelled certified
        leaf = next((l for l in t["leaves"] if l[2] == VIOLATED), None) or \
            next(l for l in t["leaves"] if l[2] == UNDECIDED)
        leaf[2] = CERTIFIED
        leaf[3][1] = -1.0  # its proven r_upper, edited to match
    case("violated_relabelled_certified", relabel)

    def parent_bound(t):
        t["queue"][0][5][1] = -1.0  # a queued box's inherited r_upper: it would be certified unbounded
        t["queue"][0][2] = -1.0
    case("queued_bound", parent_bound)
    case("queue_emptied", lambda t: t.update(queue=[]))

    def outside(t):
        box = t["queue"][0]
        w = box[1][0] - box[0][0]
        box[0][0] += 10 * w + 100
        box[1][0] += 10 * w + 100
    case("box_outside", outside)

    def constant(t):
        leaf = next((l for l in t["leaves"] if l[2] == CERTIFIED), t["leaves"][0])
        leaf[3][2] = 1e3  # metric_eig_min_lower
    case("leaf_metric_bound", constant)

    def region(t):
        t["region"]["cells"][0][1][0] *= 0.5
    case("region_edited", region)

    os.makedirs(out, exist_ok=True)
    for name, t in cases.items():
        path = os.path.join(out, name + ".json")
        json.dump(t, open(path, "w"))
        print(path)


if __name__ == "__main__":
    main()
