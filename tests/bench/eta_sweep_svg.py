#!/usr/bin/env python3
"""eta_sweep_svg.py — draw eta(v) sweeps written by `bench_impact --sweep` as one SVG (docs/impact.md, sec. 6).

usage: eta_sweep_svg.py OUT.svg TITLE SWEEP.csv [SWEEP.csv ...]
Each CSV has the columns method,mesh,velocity_m_s,eta,end,remaps,eroded; one line per file, labelled
"method (mesh)". The 0.8 deposition threshold is drawn dashed. Only the standard library is used.
"""
import csv
import sys

W, H, L, R, T, B = 720, 420, 70, 20, 40, 55
COLORS = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd"]


def load(path):
    pts, label = [], None
    with open(path, newline="") as f:
        for row in csv.DictReader(f):
            if not row.get("eta"):
                continue
            label = f'{row["method"]} ({row["mesh"]})'
            pts.append((float(row["velocity_m_s"]), float(row["eta"]), row["end"]))
    return label, pts


def main(argv):
    if len(argv) < 4:
        sys.stderr.write(__doc__)
        return 2
    out, title, files = argv[1], argv[2], argv[3:]
    series = [load(p) for p in files]
    vs = [v for _, pts in series for v, _, _ in pts]
    v0, v1 = min(vs), max(vs)
    e0, e1 = 0.6, 1.0

    def x(v):
        return L + (W - L - R) * (v - v0) / (v1 - v0)

    def y(e):
        return T + (H - T - B) * (e1 - e) / (e1 - e0)

    s = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" font-family="sans-serif" font-size="12">',
         '<rect width="100%" height="100%" fill="white"/>',
         f'<text x="{W / 2}" y="20" text-anchor="middle" font-size="14">{title}</text>']
    for k in range(5):
        e = e0 + k * (e1 - e0) / 4
        s.append(f'<line x1="{L}" y1="{y(e):.1f}" x2="{W - R}" y2="{y(e):.1f}" stroke="#ddd"/>')
        s.append(f'<text x="{L - 6}" y="{y(e) + 4:.1f}" text-anchor="end">{e:.1f}</text>')
    step = 50 if v1 - v0 > 100 else 10
    v = v0 - v0 % step + (step if v0 % step else 0)
    while v <= v1 + 1e-9:
        s.append(f'<line x1="{x(v):.1f}" y1="{H - B}" x2="{x(v):.1f}" y2="{H - B + 5}" stroke="black"/>')
        s.append(f'<text x="{x(v):.1f}" y="{H - B + 18}" text-anchor="middle">{v:.0f}</text>')
        v += step
    s.append(f'<rect x="{L}" y="{T}" width="{W - L - R}" height="{H - T - B}" fill="none" stroke="black"/>')
    s.append(f'<line x1="{L}" y1="{y(0.8):.1f}" x2="{W - R}" y2="{y(0.8):.1f}" stroke="black" stroke-dasharray="5,4"/>')
    s.append(f'<text x="{W / 2}" y="{H - 12}" text-anchor="middle">impact velocity (m/s)</text>')
    s.append(f'<text x="18" y="{H / 2}" text-anchor="middle" transform="rotate(-90 18 {H / 2})">eta</text>')
    for i, (label, pts) in enumerate(series):
        c = COLORS[i % len(COLORS)]
        path = " ".join(f'{"M" if j == 0 else "L"}{x(v):.1f},{y(min(max(e, e0), e1)):.1f}'
                        for j, (v, e, _) in enumerate(pts))
        s.append(f'<path d="{path}" fill="none" stroke="{c}" stroke-width="1.6"/>')
        s.append(f'<line x1="{L + 15}" y1="{T + 18 + 16 * i}" x2="{L + 40}" y2="{T + 18 + 16 * i}" stroke="{c}" '
                 'stroke-width="2"/>')
        s.append(f'<text x="{L + 46}" y="{T + 22 + 16 * i}">{label}</text>')
    s.append("</svg>")
    with open(out, "w") as f:
        f.write("\n".join(s) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
