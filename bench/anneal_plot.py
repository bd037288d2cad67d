#!/usr/bin/env python3
"""Draws the annealing figures (the paper's figures 7-9) from bench_anneal's CSV as one SVG:
one panel per mesh, Hausdorff (% of the bbox diagonal, log scale) against the share of faces kept.
Standard library only.  usage: anneal_plot.py ALL.csv OUT.svg"""
import csv
import math
import sys

SERIES = [  # column, label, colour, dash
    ("shortest", "shortest edge", "#888888", "4,3"),
    ("sa_random", "SA, random init", "#d62728", "2,2"),
    ("qem", "QEM", "#1f77b4", ""),
    ("sa_qem_uniform", "SA, QEM init, uniform proposal", "#ff7f0e", "6,3"),
    ("sa_qem_no_repair", "SA, QEM init, tuned, no repair moves", "#9467bd", "3,2"),
    ("sa_qem", "SA, QEM init, tuned proposal", "#2ca02c", ""),
]


def main(src, dst):
    rows = list(csv.DictReader(open(src)))
    meshes = []
    for r in rows:
        if r["mesh"] not in meshes:
            meshes.append(r["mesh"])
    pw, ph, ml, mt, mb, gap = 300, 240, 60, 40, 50, 30
    width = ml + len(meshes) * (pw + gap) + 10
    height = mt + ph + mb + 30 + 18 * len(SERIES)
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" font-family="sans-serif" font-size="12">',
           f'<rect width="{width}" height="{height}" fill="white"/>']
    for k, mesh in enumerate(meshes):
        rs = sorted((r for r in rows if r["mesh"] == mesh), key=lambda r: -float(r["ratio"]))
        ratios = [float(r["ratio"]) for r in rs]
        vals = [float(r[c]) for r in rs for c, *_ in SERIES if float(r[c]) > 0]
        lo, hi = math.log10(min(vals) * 0.8), math.log10(max(vals) * 1.25)
        x0 = ml + k * (pw + gap)
        xs = {r: x0 + 20 + i * (pw - 40) / max(1, len(ratios) - 1) for i, r in enumerate(ratios)}
        y = lambda v: mt + ph - (math.log10(v) - lo) / (hi - lo) * ph
        out.append(f'<rect x="{x0}" y="{mt}" width="{pw}" height="{ph}" fill="none" stroke="black"/>')
        out.append(f'<text x="{x0 + pw / 2}" y="{mt - 12}" text-anchor="middle" font-weight="bold">{mesh} ({rs[0]["faces"]} faces at {ratios[0]:g} %)</text>')
        for e in range(int(math.floor(lo)), int(math.ceil(hi)) + 1):
            for m in (1, 2, 5):
                v = m * 10 ** e
                if lo <= math.log10(v) <= hi:
                    yy = y(v)
                    out.append(f'<line x1="{x0}" x2="{x0 + pw}" y1="{yy:.1f}" y2="{yy:.1f}" stroke="#e5e5e5"/>')
                    out.append(f'<text x="{x0 - 4}" y="{yy + 4:.1f}" text-anchor="end">{v:g}</text>')
        for r, xx in xs.items():
            out.append(f'<text x="{xx:.1f}" y="{mt + ph + 16}" text-anchor="middle">{r:g} %</text>')
        out.append(f'<text x="{x0 + pw / 2}" y="{mt + ph + 34}" text-anchor="middle">faces kept</text>')
        if k == 0:
            out.append(f'<text transform="translate({x0 - 42},{mt + ph / 2}) rotate(-90)" text-anchor="middle">two-sided Hausdorff, % of bbox diagonal</text>')
        for col, label, colour, dash in SERIES:
            pts = [(xs[float(r["ratio"])], y(float(r[col]))) for r in rs if float(r[col]) > 0]
            d = " ".join(f"{px:.1f},{py:.1f}" for px, py in pts)
            dash_attr = f' stroke-dasharray="{dash}"' if dash else ""
            out.append(f'<polyline points="{d}" fill="none" stroke="{colour}" stroke-width="2"{dash_attr}/>')
            for px, py in pts:
                out.append(f'<circle cx="{px:.1f}" cy="{py:.1f}" r="3" fill="{colour}"/>')
    ly = mt + ph + mb + 10
    for i, (col, label, colour, dash) in enumerate(SERIES):
        yy = ly + 18 * i
        dash_attr = f' stroke-dasharray="{dash}"' if dash else ""
        out.append(f'<line x1="{ml}" x2="{ml + 30}" y1="{yy}" y2="{yy}" stroke="{colour}" stroke-width="2"{dash_attr}/>')
        out.append(f'<text x="{ml + 38}" y="{yy + 4}">{label}</text>')
    out.append("</svg>")
    open(dst, "w").write("\n".join(out) + "\n")


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2])
