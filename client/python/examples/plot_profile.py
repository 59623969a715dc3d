#!/usr/bin/env python3
"""Plots a job's vertical profiles (nu, v_x, T, omega_y, N_c against depth, with the fits) to a PNG.

    python3 client/python/examples/plot_profile.py JOB_ID [--server URL] [-o profile.png]
    python3 client/python/examples/plot_profile.py small.result.json -o profile.png

JOB_ID is fetched from chuted (GET /v1/jobs/{id}/profiles); a path is read as a result
document (chute run's output). Needs numpy and matplotlib (Debian python3-matplotlib).
"""

import argparse
import json
import os
import pathlib
import sys

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))  # chute_client, when run from a checkout

import matplotlib

matplotlib.use("Agg")  # files only: no display needed
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from chute_client import Client, as_arrays  # noqa: E402

# (column, axis label, fits drawn over it)
PANELS = [
    ("nu", r"$\nu$", [("nu_fit", "tanh fit")]),
    ("vx", r"$v_x$ [$\sqrt{gd}$]", [("vx_tangent", "tangent at the inflection"), ("vx_creep_fit", "creep fit")]),
    ("T", r"$T$ [$gd$]", []),
    ("wy", r"$\omega_y$ [$\sqrt{g/d}$]", []),
    ("Nc", r"$N_c$", []),
]


def load(source, server):
    if os.path.exists(source):
        with open(source, encoding="utf-8") as f:
            return as_arrays(json.load(f))
    return Client(server).profiles(source)


def plot(result, out):
    p = result["profiles"]
    if not p:
        raise SystemExit(f"no profiles in this result (status {result.get('status')}): nothing to plot")
    depth = p.get("depth")
    use_depth = isinstance(depth, np.ndarray) and np.isfinite(depth).any()
    y = depth if use_depth else p["z"]
    fig, axes = plt.subplots(1, len(PANELS), figsize=(3.0 * len(PANELS), 4.8), sharey=True, constrained_layout=True)
    for ax, (key, label, fits) in zip(axes, PANELS):
        x = p.get(key)
        if not isinstance(x, np.ndarray):
            ax.set_title(f"{key}: not measured")
            continue
        err = p.get(key + "_err")
        ax.errorbar(x, y, xerr=err if isinstance(err, np.ndarray) else None, fmt="o", ms=3, lw=0.8,
                    color="k", ecolor="0.6", label="measured")
        for fit_key, fit_label in fits:
            f = p.get(fit_key)
            if isinstance(f, np.ndarray) and np.isfinite(f).any():
                ax.plot(f, y, "-", lw=1.5, label=fit_label)
        ax.set_xlabel(label)
        ax.grid(alpha=0.3)
        if fits:
            ax.legend(fontsize=7, loc="best")
    axes[0].set_ylabel("depth [d] (down)" if use_depth else "height z [d]")
    if use_depth:
        axes[0].invert_yaxis()
    title = f"job {result.get('job', '')}  status {result.get('status')}  {result.get('samples', 0)} samples"
    if result.get("provisional"):
        title += "  (provisional)"
    fig.suptitle(title.strip())
    fig.savefig(out, dpi=120)
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("source", help="a job id, or a result JSON file")
    ap.add_argument("--server", default=None, help="chuted URL (default $CHUTE_SERVER or http://127.0.0.1:8080)")
    ap.add_argument("-o", "--output", default="profile.png")
    args = ap.parse_args(argv)
    print(plot(load(args.source, args.server), args.output))


if __name__ == "__main__":
    main()
