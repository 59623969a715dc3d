#!/usr/bin/env python3
"""The numbers of docs/paper-reproduction.md, from what the campaign committed: the members
by width and outcome, the CPU time they took (each result's performance: wall seconds x
threads), the fitted coefficients beside the paper's, and each re-run beside its member.

    python3 bench/paper_summary.py [docs/paper-reproduction]

Reads DIR/report/table.json, DIR/report/fits.json and DIR/store/jobs/*/result.json; prints
markdown. Standard library only."""

import collections
import json
import pathlib
import sys

KEY_FITS = [  # (fit, coefficient, what the paper calls it)
    ("l_over_W_vs_tan_theta", "mu_b_l", "mu_b,l (eq. 4.2)"),
    ("l_over_W_vs_tan_theta", "mu_w_l", "mu_w,l (eq. 4.2)"),
    ("tan_theta_vs_h_over_W", "mu_b_h", "mu_b,h (fig. 9a)"),
    ("tan_theta_vs_h_over_W", "mu_w_h", "mu_w,h (fig. 9a)"),
    ("h_over_W_min", "h_over_W_min", "(h/W)_min"),
    ("Q_star_quadratic", "A", "A of Q*/(W/d)^5/2 = A (tan theta - tan theta_q)^2 (fig. 4b)"),
    ("Q_star_quadratic", "theta_q", "theta_q [deg] of the same"),
    ("Q_star_W_exponent", "alpha", "Q* ~ (W/d)^alpha"),
    ("V_max_W_exponent", "alpha", "V_max ~ (W/d)^alpha"),
    ("Q_star_power_law_regime_I", "b", "Q* ~ (h/W)^b, regime I (Table 1)"),
    ("Q_star_power_law_regime_II", "b", "Q* ~ (h/W)^b, regime II (Table 1)"),
    ("V_max_power_law_regime_I", "b", "V_max ~ (h/W)^b, regime I (Table 1)"),
    ("V_max_power_law_regime_II", "b", "V_max ~ (h/W)^b, regime II (Table 1)"),
    ("V_max_vs_Q_star_regime_I", "b", "V_max/W^3/2 ~ (Q*/W^5/2)^b, regime I (fig. 9d)"),
    ("V_max_vs_Q_star_regime_II", "b", "V_max/W^3/2 ~ (Q*/W^5/2)^b, regime II (fig. 9d)"),
    ("l_over_W_vs_h_over_W_regime_I", "b", "l/W ~ (h/W)^b, regime I (Table 1)"),
    ("l_over_W_vs_h_over_W_regime_II", "b", "l/W ~ (h/W)^b, regime II (Table 1)"),
    ("kappa_regime_II", "kappa", "kappa = gamma-dot d/sqrt(gW), theta >= theta_c"),
    ("h_over_lambda", "s", "h/lambda (fig. 11c)"),
    ("chi_Txx_gammadot", "chi", "chi of T_xx ~ gamma-dot^chi (fig. 15)"),
]


def fmt(v, digits=3):
    if v is None:
        return "-"
    return f"{v:.{digits}g}"


def main():
    root = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else "docs/paper-reproduction")
    table = json.loads((root / "report/table.json").read_text())
    fits = json.loads((root / "report/fits.json").read_text())
    rows = table["rows"]

    # members by width and outcome
    by_w = collections.defaultdict(collections.Counter)
    for r in rows:
        if r.get("rerun_of"):
            continue
        by_w[r["W"]][r["status"]] += 1
    print("| W/d | members | outcomes |")
    print("|---|---|---|")
    for w in sorted(by_w):
        c = by_w[w]
        print(f"| {fmt(w)} | {sum(c.values())} | " + ", ".join(f"{k} {v}" for k, v in sorted(c.items())) + " |")
    print()

    # the phase diagram as a grid: theta down, W across
    mark = {"completed": "steady", "jammed": "jammed", "not_steady": "intermittent"}
    cells = {}
    for r in rows:
        if r.get("rerun_of"):
            continue
        cells[(r["theta"], r["W"])] = mark.get(r["status"], r["status"])
    widths = sorted({w for _, w in cells})
    print("| theta \\ W/d | " + " | ".join(fmt(w) for w in widths) + " |")
    print("|---|" + "---|" * len(widths))
    for theta in sorted({t for t, _ in cells}):
        print(f"| {fmt(theta, 4)} | " + " | ".join(cells.get((theta, w), "") for w in widths) + " |")
    print()

    # CPU time from the committed results
    cpu = collections.defaultdict(float)
    n = collections.Counter()
    for f in sorted((root / "store/jobs").glob("*/result.json")):
        r = json.loads(f.read_text())
        spec = json.loads((f.parent / "spec.json").read_text())
        p = r.get("performance", {})
        key = (spec["geometry"]["W"], spec["material"]["kn"])
        cpu[key] += p.get("wall_s", 0.0) * p.get("threads", 1)
        n[key] += 1
    print("| W/d | k_n | finished members | CPU hours | per member |")
    print("|---|---|---|---|---|")
    total = 0.0
    for key in sorted(cpu):
        total += cpu[key]
        print(f"| {fmt(key[0])} | {key[1]:.3g} | {n[key]} | {cpu[key] / 3600:.2f} | {cpu[key] / 3600 / n[key]:.3f} |")
    print(f"| all | | {sum(n.values())} | {total / 3600:.2f} | |")
    print()

    # coefficients
    named = {f["name"]: f for f in fits["fits"]}
    print("| quantity | fitted | paper | (fitted - paper)/sigma | members | chi2/dof |")
    print("|---|---|---|---|---|---|")
    for fit, coef, label in KEY_FITS:
        f = named.get(fit)
        if f is None:
            continue
        c = next((c for c in f["coefficients"] if c["name"] == coef), None)
        if c is None:
            continue
        if not f["ok"] or c["value"] is None:
            print(f"| {label} | not fitted: {f.get('reason', '')} | {fmt(c['paper'])} | | | |")
            continue
        dof = f.get("dof") or 0
        chi = f"{f['chi2']:.3g}/{dof}" if dof else "-"
        print(f"| {label} | {fmt(c['value'])} +- {fmt(c['uncertainty'], 2)} | {fmt(c['paper'])} | "
              f"{fmt(c.get('deviation_sigma'), 2)} | {len(f['used'])} | {chi} |")
    t1 = named.get("theta_1_of_W")
    if t1:
        for c in t1["coefficients"]:
            print(f"| {c['name']} [deg] | {fmt(c['value'])} +- {fmt(c['uncertainty'], 2)} | fig. 3 (no value) | | | |")
    print()

    # re-runs
    if fits.get("reruns"):
        print("| member (W, theta) | set | scalar | auto | re-run | relative difference | difference/sigma |")
        print("|---|---|---|---|---|---|---|")
        for r in fits["reruns"]:
            head = f"| {r['rerun_of'][:8]} ({fmt(r['W'])}, {fmt(r['theta'])}) | `{json.dumps(r['set'])}` |"
            if not r["scalars"]:
                print(head + f" ({r['status']}) | | | | |")
            for name in ("Q_star", "l", "h", "nu0", "nu0_interior", "V_max", "gammadot", "kappa", "lambda"):
                s = r["scalars"].get(name)
                if not s:
                    continue
                print(head + f" {name} | {fmt(s['original'], 4)} +- {fmt(s['original_uncertainty'], 2)} | "
                      f"{fmt(s['rerun'], 4)} +- {fmt(s['rerun_uncertainty'], 2)} | "
                      f"{fmt(s.get('relative_difference'), 2)} | {fmt(s.get('deviation_sigma'), 2)} |")


if __name__ == "__main__":
    main()
