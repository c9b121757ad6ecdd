#!/usr/bin/python3
"""Compares pointcal's solutions with the peers' (bench/peers/README.md).

    /usr/bin/python3 compare.py NAME POINTCAL.json PEER.json [PEER.json ...] [--table FILE] [--tolerance RAD]

Prints, per method, each parameter's largest difference between pointcal and
a peer (offsets only where pointcal's own analysis calls them identifiable:
gauges and weak directions excluded) and each peer's solve time as a ratio
against pointcal's in the same run. With --table, appends one markdown row
per peer to FILE. Exit status 1 when an offset differs by more than the
tolerance (1e-8 rad) or a solver did not converge.
"""
import json
import math
import sys

import numpy as np


def rotation_angle(A, B):
    R = np.array(A)[:3, :3].T @ np.array(B)[:3, :3]
    return math.acos(max(-1.0, min(1.0, (np.trace(R) - 1.0) / 2.0)))


def deviations(values):
    return [None if (v is None or len(v) == 0) else np.array(v, float) for v in values]


def main(argv):
    args, table, tolerance = [], None, 1e-8
    k = 1
    while k < len(argv):
        if argv[k] == "--table":
            table, k = argv[k + 1], k + 2
        elif argv[k] == "--tolerance":
            tolerance, k = float(argv[k + 1]), k + 2
        else:
            args.append(argv[k])
            k += 1
    if len(args) < 3:
        sys.exit(__doc__)
    name, ours = args[0], json.load(open(args[1]))
    peers = [json.load(open(p)) for p in args[2:]]
    ok = True
    print(f"== {name}: {ours['records']} records")
    rows = []
    for method in ("full", "paper"):
        base = ours[method]["solution"]
        # The full model's gauges are the paper's too (a base rotation turns
        # every line and midpoint alike); the paper's own null directions as well.
        analysed = ours["full_analysed"]["solution"]
        own = base["identifiable"] if method == "paper" else analysed["identifiable"]
        identifiable = [i for i, v in enumerate(analysed["identifiable"]) if v and own[i]]
        excluded = [f"delta_{i + 1}" for i in range(len(analysed["identifiable"])) if i not in identifiable]
        bound = ours[method].get("bound_rad")
        on_bound = []
        if bound is not None:
            for sol in [base] + [p[method]["solution"] for p in peers]:
                on_bound += [i for i in identifiable if abs(abs(sol["offsets"][i]) - bound) < 1e-9]
        on_bound = sorted(set(on_bound))
        well_posed = not on_bound
        if not base["converged"]:
            print(f"  {method}: pointcal did not converge")
            ok = False
        t_ours = ours[method]["time_s"]
        t_analysed = ours["full_analysed"]["time_s"] if method == "full" else None
        timing = f"pointcal {t_ours * 1e3:.2f} ms"
        if t_analysed is not None:
            timing += f" (with SVD, gauges and covariance {t_analysed * 1e3:.2f} ms)"
        print(f"  {method}: {timing}; offsets compared: "
              + ", ".join(f"delta_{i + 1}" for i in identifiable)
              + (f"; excluded (gauge or not identifiable): {', '.join(excluded)}" if excluded else "")
              + ("" if well_posed else "; NOT WELL POSED: " + ", ".join(f"delta_{i + 1}" for i in on_bound)
                 + " end on the bound in some solver (the bound, not the data, sets them): differences shown, not checked"))
        for peer in peers:
            sol = peer[method]["solution"]
            d_off = [abs(sol["offsets"][i] - base["offsets"][i]) for i in identifiable]
            worst = max(d_off) if d_off else float("nan")
            line = [f"    {peer['tool']:7s} offsets max |diff| {worst:.1e} rad"]
            if method == "full":
                Ta, Tb = np.array(base["T_base_fixture"]), np.array(sol["T_base_fixture"])
                line.append(f"fixture {np.abs(Ta[:3, 3] - Tb[:3, 3]).max():.1e} mm / "
                            f"{rotation_angle(Ta, Tb):.1e} rad")
                da = deviations(base["psd_deviation"])
                db = deviations(sol["psd_deviation"])
                psd = [np.abs(a - b) for a, b in zip(da, db) if a is not None and b is not None]
                if any((a is None) != (b is None) for a, b in zip(da, db)):
                    line.append("PSD deviations freed differently!")
                    ok = False
                if psd:
                    line.append(f"PSD centres {max(p[:2].max() for p in psd):.1e} mm, "
                                f"tilts {max(p[2:].max() for p in psd):.1e} rad")
                la, lb = deviations([base["laser_deviation"], sol["laser_deviation"]])
                if (la is None) != (lb is None):
                    line.append("laser freed differently!")
                    ok = False
                elif la is not None:
                    line.append(f"laser {np.abs(la - lb)[:2].max():.1e} mm / {np.abs(la - lb)[2:].max():.1e} rad")
            line.append(f"cost {base['cost']:.9g} vs {sol['cost']:.9g}")
            t_peer = peer[method]["time_s"]
            line.append(f"time {t_peer * 1e3:.1f} ms = {t_peer / t_ours:.0f}x pointcal")
            if t_analysed is not None:
                line.append(f"{t_peer / t_analysed:.0f}x with analysis")
            agree = bool(d_off) and worst <= tolerance
            if not sol["converged"]:
                line.append("NOT CONVERGED")
            if well_posed and (not agree or not sol["converged"]):
                line.append(f"FAIL (tolerance {tolerance:g} rad)")
                ok = False
            print(", ".join(line))
            rows.append(f"| {name} | {ours['records']} | {method} | {peer['tool']} | {worst:.1e}"
                        + ("" if well_posed else " (bound-active, not checked)") + " | "
                        f"{t_ours * 1e3:.1f}" + (f" ({t_analysed * 1e3:.1f})" if t_analysed else "")
                        + f" | {t_peer * 1e3:.0f} | {t_peer / t_ours:.0f}"
                        + (f" ({t_peer / t_analysed:.0f})" if t_analysed else "") + " |")
    if table:
        with open(table, "a") as f:
            f.write("\n".join(rows) + "\n")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv))
