#!/usr/bin/env python3
"""The paper's fig. 19 from a result's transverse profiles: the spin about the vertical,
omega_z(y), scaled by 2 v_s(z)/d, across the gap at several depths, where v_s(z) is the
streamwise velocity of the cells at the walls at that depth. 1 at a wall means the grains
there roll on it without sliding.

    plot_wall_spin.py TRANSVERSE.csv --depths "0 5 10 15" [--l L] -o OUT.png

TRANSVERSE.csv is written by `chute profiles RESULT --csv DIR`. Depths are below the
surface z0 (positive down), in d, each taken at the nearest slab.
"""
import argparse
import csv
import math

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("transverse")
    ap.add_argument("--depths", default="0 5 10 15 20")
    ap.add_argument("--title", default="")
    ap.add_argument("-o", "--out", required=True)
    args = ap.parse_args()
    rows = []
    with open(args.transverse) as f:
        for r in csv.DictReader(f):
            try:
                rows.append({k: float(v) for k, v in r.items() if v != ""})
            except ValueError:
                continue
    slabs = sorted({(r["z"], r["depth"]) for r in rows}, key=lambda s: s[0])
    fig, ax = plt.subplots(figsize=(6, 4.5))
    for want in (float(x) for x in args.depths.split()):
        z, depth = min(slabs, key=lambda s: abs(s[1] - want))
        cells = sorted((r for r in rows if r["z"] == z and "wz" in r and "vx" in r), key=lambda r: r["y"])
        if len(cells) < 2:
            continue
        v_s = 0.5 * (cells[0]["vx"] + cells[-1]["vx"])
        if not (v_s > 0 and math.isfinite(v_s)):
            continue
        ax.plot([c["y"] for c in cells], [c["wz"] / (2 * v_s) for c in cells], marker=".",
                label=f"depth {depth:.1f} d (v_s = {v_s:.3g})")
        print(f"depth {depth:6.2f}: v_s = {v_s:.4g}, omega_z d/(2 v_s) at the left wall {cells[0]['wz'] / (2 * v_s):+.3f}, "
              f"at the right wall {cells[-1]['wz'] / (2 * v_s):+.3f}")
    ax.axhline(1, color="grey", lw=0.5)
    ax.axhline(-1, color="grey", lw=0.5)
    ax.axhline(0, color="grey", lw=0.5)
    ax.set_xlabel("y [d]")
    ax.set_ylabel("omega_z d / (2 v_s)")
    ax.set_title(args.title or "spin about the vertical across the gap")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(args.out, dpi=80)


if __name__ == "__main__":
    main()
