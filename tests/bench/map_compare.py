#!/usr/bin/env python3
"""map_compare.py — compare two `polydep map` result databases of the same grid (docs/impact.md, sec. 6).

usage: map_compare.py STANDARD.db FINE.db

Reads every result row (substrate, velocity, density, diameter -> eta, end) of each database, and prints:
the count of ends by kind in each; the largest |eta_a - eta_b| over the points both have (and where); every
pair of grid neighbours along velocity, diameter and density where eta does not rise (in each database);
points missing from one of them. Only the standard library is used.
"""
import sqlite3
import sys


def load(path):
    con = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
    rows = con.execute(
        "SELECT velocity_m_s, density_kg_m3, diameter_nm, eta, end_reason, solver_version, mesh FROM results"
    ).fetchall()
    con.close()
    pts = {(v, rho, d): (eta, end) for v, rho, d, eta, end, _, _ in rows}
    meta = sorted({(sv, mesh) for *_, sv, mesh in rows})
    return pts, meta


def violations(pts):
    """grid neighbours (sorted axis values) along each axis where eta does not rise"""
    axes = {"velocity": 0, "diameter": 2, "density": 1}
    vals = [sorted({k[i] for k in pts}) for i in range(3)]
    out = {}
    for name, ax in axes.items():
        bad, pairs = [], 0
        for k, (eta, _) in pts.items():
            i = vals[ax].index(k[ax])
            if i + 1 == len(vals[ax]):
                continue
            n = list(k)
            n[ax] = vals[ax][i + 1]
            n = tuple(n)
            if n not in pts:
                continue
            pairs += 1
            if not pts[n][0] > eta:
                bad.append((k, n, eta, pts[n][0]))
        out[name] = (sorted(bad), pairs)
    return out


def fmt(k):
    v, rho, d = k
    return f"{rho / 1000:.2f} g/cm3 {d / 1000:.0f} um {v} m/s"


def main(argv):
    if len(argv) != 3:
        sys.stderr.write(__doc__)
        return 2
    dbs = [(p,) + load(p) for p in argv[1:]]
    for path, pts, meta in dbs:
        ends = {}
        for _, end in pts.values():
            ends[end] = ends.get(end, 0) + 1
        print(f"{path}: {len(pts)} points {meta}; ends: " + ", ".join(f"{e} {n}" for e, n in sorted(ends.items())))
    (_, a, _), (_, b, _) = dbs
    common = sorted(set(a) & set(b))
    print(f"points in both: {len(common)}; only in the first: {len(set(a) - set(b))}, only in the second: "
          f"{len(set(b) - set(a))}")
    if common:
        diffs = sorted(((abs(a[k][0] - b[k][0]), k) for k in common), reverse=True)
        d, k = diffs[0]
        print(f"largest |first - second|: {d:.4f} at {fmt(k)} ({a[k][0]:.4f} / {b[k][0]:.4f})")
        print("next largest: " + "; ".join(f"{dd:.4f} at {fmt(kk)}" for dd, kk in diffs[1:4]))
        print(f"mean |first - second|: {sum(x for x, _ in diffs) / len(diffs):.4f}; "
              f"points above 0.01: {sum(1 for x, _ in diffs if x > 0.01)}")
    for path, pts, _ in dbs:
        for name, (bad, pairs) in violations(pts).items():
            print(f"{path}: eta not rising with {name}: {len(bad)} of {pairs} neighbour pairs")
            for k, n, e0, e1 in bad:
                print(f"    {fmt(k)} -> {fmt(n)}: {e0:.4f} -> {e1:.4f}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
