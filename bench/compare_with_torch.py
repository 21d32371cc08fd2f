#!/usr/bin/env python3
"""Side by side in one run: the whole `asnde-audit sample` process against the
PyTorch peer (bench/peer_torch.py: functorch vmap + jacrev, float64), both on the
same checkpoint and the same number of threads. Prints both rates and the ratio.

usage: compare_with_torch.py CKPT [--exe build/asnde-audit] [--points N] [--torch-points N] [--threads T]
"""
import argparse
import os
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("checkpoint")
    ap.add_argument("--exe", default=os.path.join(HERE, "..", "build", "asnde-audit"))
    ap.add_argument("--points", type=int, default=1 << 22)
    ap.add_argument("--torch-points", type=int, default=100000)
    ap.add_argument("--threads", type=int, default=2)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        subprocess.run([args.exe, "sample", args.checkpoint, "--sobol", str(args.points), "--threads",
                        str(args.threads), "--out", os.path.join(tmp, "a.json")], check=True,
                       stderr=subprocess.DEVNULL)
        ours = args.points / (time.perf_counter() - t0)
    out = subprocess.run([sys.executable, os.path.join(HERE, "peer_torch.py"), args.checkpoint, "--exe", args.exe,
                          "--points", str(args.torch_points), "--threads", str(args.threads)],
                         check=True, capture_output=True, text=True).stdout
    print(out, end="")
    best = float(out.strip().splitlines()[-1].split()[1])
    print(f"asnde-audit sample (whole process, {args.points} points, {args.threads} threads): {ours:.0f} points/s")
    print(f"ratio asnde-audit / torch: {ours / best:.1f}x")


if __name__ == "__main__":
    main()
