#!/usr/bin/env python3
"""Compares two measured runs of the same chute (our engine and LAMMPS), from the CSV
files `chute profiles RESULT --csv DIR` writes: the scalars with their block errors, and
nu(z), v_x(z) slab by slab. Writes OUT/crosscheck.md and OUT/crosscheck.svg.

    crosscheck_compare.py CHUTE_DIR LAMMPS_DIR -o OUT
"""
import argparse
import csv
import math
import os

SCALARS = ["Q_star_integral", "Q_star", "l", "h", "V_max", "V_at_minus_half_l", "v_s", "z0",
           "nu0", "nu0_interior", "Nc_creep", "Nc_plateau", "lambda", "kappa", "gammadot",
           "Txx_over_Tyy_flow", "Txx_over_Tyy_flow_slab", "flux_outside_flowing_zone",
           "v_s_wall_cells", "wall_rolling_creep"]


def number(text):
    try:
        v = float(text)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


def scalars(directory):
    with open(os.path.join(directory, "scalars.csv")) as f:
        return {r["name"]: (number(r["value"]), number(r["uncertainty"]), r["unit"]) for r in csv.DictReader(f)}


def profiles(directory):
    with open(os.path.join(directory, "profiles.csv")) as f:
        rows = list(csv.DictReader(f))
    return {k: [number(r.get(k)) for r in rows] for k in rows[0]}


def compare_profile(a, b, key, mask):
    """Slabs where both engines have a value and an error: their count, the share within
    2 combined sigma, the largest |difference| / sigma, and chi^2 per slab."""
    z = []
    for i, use in enumerate(mask):
        va, vb = a[key][i], b[key][i]
        ea, eb = a[key + "_err"][i], b[key + "_err"][i]
        if not use or None in (va, vb, ea, eb):
            continue
        s = math.hypot(ea, eb)
        if s > 0:
            z.append((va - vb) / s)
    if not z:
        return 0, float("nan"), float("nan"), float("nan")
    within = sum(1 for x in z if abs(x) <= 2) / len(z)
    return len(z), within, max(abs(x) for x in z), sum(x * x for x in z) / len(z)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("chute")
    ap.add_argument("lammps")
    ap.add_argument("-o", "--out", required=True)
    args = ap.parse_args()
    sa, sb = scalars(args.chute), scalars(args.lammps)
    pa, pb = profiles(args.chute), profiles(args.lammps)
    n = min(len(pa["z"]), len(pb["z"]))
    for p in (pa, pb):
        for k in p:
            p[k] = p[k][:n]
    if any(abs(pa["z"][i] - pb["z"][i]) > 1e-9 for i in range(n)):
        raise SystemExit("the two runs have different slab grids")
    # the pile: slabs where both hold grains at 5 % of nu0 or more, above the frozen base
    nu0 = sa["nu0"][0] or 0.6
    mask = [(pa["nu"][i] or 0) > 0.05 * nu0 and (pb["nu"][i] or 0) > 0.05 * nu0 and (pa["vx"][i] or 0) > 0
            for i in range(n)]

    lines = ["| quantity | unit | chute | LAMMPS | difference / sigma |", "|---|---|---|---|---|"]
    for name in SCALARS:
        if name not in sa or name not in sb:
            continue
        (va, ea, unit), (vb, eb, _) = sa[name], sb[name]
        def fmt(v, e):
            if v is None:
                return "null"
            return f"{v:.4g} ± {e:.2g}" if e is not None else f"{v:.4g}"
        zs = "-"
        if None not in (va, vb, ea, eb) and math.hypot(ea, eb) > 0:
            zs = f"{(va - vb) / math.hypot(ea, eb):+.2f}"
        lines.append(f"| {name} | {unit} | {fmt(va, ea)} | {fmt(vb, eb)} | {zs} |")
    lines.append("")
    lines.append("| profile | slabs compared | within 2 sigma | largest abs(diff)/sigma | chi^2 per slab |")
    lines.append("|---|---|---|---|---|")
    # the flowing and buffer zones (depth below the surface under 2 l) apart from the creeping
    # bed, whose layering is fixed by each run's own packing, so that block errors, which
    # measure the noise of one packing, do not cover the difference between two packings
    two_l = 2 * (sa["l"][0] or 0)
    upper = [m and (pa["depth"][i] is not None and pa["depth"][i] < two_l) for i, m in enumerate(mask)]
    lower = [m and not u for m, u in zip(mask, upper)]
    for key in ("nu", "vx", "Nc"):
        if key + "_err" not in pa:
            continue
        for band, use in (("whole pile", mask), ("depth < 2 l", upper), ("depth > 2 l", lower)):
            m, within, worst, chi2 = compare_profile(pa, pb, key, use)
            lines.append(f"| {key}(z), {band} | {m} | {within:.0%} | {worst:.2f} | {chi2:.2f} |")
    os.makedirs(args.out, exist_ok=True)
    with open(os.path.join(args.out, "crosscheck.md"), "w") as f:
        f.write("\n".join(lines) + "\n")
    print("\n".join(lines))

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 3, figsize=(12, 4.5), sharey=True)
    z = pa["z"]
    for ax, key, label in zip(axes, ("nu", "vx", "Nc"), ("ν", "v_x [√(gd)]", "N_c")):
        for p, name, style in ((pa, "chute", "-"), (pb, "LAMMPS", "--")):
            xs = [p[key][i] if mask[i] else None for i in range(n)]
            es = [p.get(key + "_err", [None] * n)[i] or 0 for i in range(n)]
            pts = [(x, zi, e) for x, zi, e in zip(xs, z, es) if x is not None]
            if pts:
                ax.errorbar([q[0] for q in pts], [q[1] for q in pts], xerr=[q[2] for q in pts],
                            fmt=style, lw=1.2, capsize=1.5, label=name)
        ax.set_xlabel(label)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("z [d]")
    axes[0].legend()
    fig.suptitle("Engine cross-check: the same chute in chute and in LAMMPS (block errors)")
    fig.tight_layout()
    fig.savefig(os.path.join(args.out, "crosscheck.svg"))
    fig.savefig(os.path.join(args.out, "crosscheck.png"), dpi=80)


if __name__ == "__main__":
    main()
