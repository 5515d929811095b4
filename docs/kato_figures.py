#!/usr/bin/env python3
"""Figures of docs/kato.md from Kato run folders (summary.json), as plain SVG (no libraries needed).

usage: python3 docs/kato_figures.py OUT_DIR LABEL=RUN_DIR [LABEL=RUN_DIR ...]
writes OUT_DIR/kato-front.svg (front s_p99 vs time, all runs) and OUT_DIR/kato-deposit-<label>.svg per run.
"""
import json
import os
import sys

COLOURS = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b"]


def front_svg(runs, path):
    w, h, ml, mb, mt, mr = 640, 380, 60, 45, 20, 150
    tmax = max(max(r["front"]["t_s"]) for _, r in runs)
    smax = max(max(r["front"]["s_p99_m"]) for _, r in runs)
    smax = max(smax, runs[0][1]["flume"]["end_s_m"])
    sx = lambda t: ml + (w - ml - mr) * t / tmax
    sy = lambda s: h - mb - (h - mb - mt) * max(s, 0) / smax
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" font-family="sans-serif" font-size="12">',
           f'<rect width="{w}" height="{h}" fill="white"/>']
    for s in range(0, int(smax) + 1):
        out.append(f'<line x1="{ml}" x2="{w-mr}" y1="{sy(s):.1f}" y2="{sy(s):.1f}" stroke="#ddd"/>'
                   f'<text x="{ml-8}" y="{sy(s)+4:.1f}" text-anchor="end">{s}</text>')
    for t in range(0, int(tmax) + 1):
        out.append(f'<line y1="{mt}" y2="{h-mb}" x1="{sx(t):.1f}" x2="{sx(t):.1f}" stroke="#eee"/>'
                   f'<text y="{h-mb+16}" x="{sx(t):.1f}" text-anchor="middle">{t}</text>')
    fl = runs[0][1]["flume"]
    for name, s in (("slope foot", fl["foot_s_m"]), ("end of run-out", fl["end_s_m"])):
        out.append(f'<line x1="{ml}" x2="{w-mr}" y1="{sy(s):.1f}" y2="{sy(s):.1f}" stroke="#888" stroke-dasharray="4 3"/>'
                   f'<text x="{w-mr+4}" y="{sy(s)+4:.1f}" fill="#555">{name}</text>')
    out.append(f'<line x1="{sx(2.5):.1f}" x2="{sx(2.5):.1f}" y1="{mt}" y2="{h-mb}" stroke="#555" stroke-dasharray="2 2"/>'
               f'<text x="{sx(2.5)+4:.1f}" y="{h-mb-8}" fill="#555">experiment stopped (~2.5 s)</text>')
    for k, (label, r) in enumerate(runs):
        pts = " ".join(f"{sx(t):.1f},{sy(s):.1f}" for t, s in zip(r["front"]["t_s"], r["front"]["s_p99_m"]))
        c = COLOURS[k % len(COLOURS)]
        out.append(f'<polyline fill="none" stroke="{c}" stroke-width="1.8" points="{pts}"/>')
        out.append(f'<text x="{w-mr+4}" y="{mt+40+16*k}" fill="{c}">{label}</text>')
    out.append(f'<text x="{(ml+w-mr)/2}" y="{h-8}" text-anchor="middle">time (s)</text>')
    out.append(f'<text transform="translate(14,{(h-mb+mt)/2}) rotate(-90)" text-anchor="middle">front s (p99), m</text>')
    out.append("</svg>")
    open(path, "w").write("\n".join(out) + "\n")


def colour(v, vmax):
    q = min(1.0, v / vmax) if vmax > 0 else 0
    # white -> blue -> dark purple
    r = int(255 * (1 - q) + 60 * q)
    g = int(255 * (1 - q) + 40 * q * (1 - q) * 4)
    b = int(255 * (1 - q) + 140 * q)
    return f"rgb({r},{min(g,255)},{b})"


def deposit_svg(label, r, path):
    d = r["deposit"]
    fl = r["flume"]
    x_lo = max(0.0, fl["corner_x_m"] - 1.2)
    x_hi = fl["end_x_m"]
    y_lo, y_hi = -fl["width_m"] / 2, fl["width_m"] / 2
    scale = 560 / (x_hi - x_lo)
    w, h = 560 + 140, int((y_hi - y_lo) * scale) + 60
    px = lambda x: 10 + (x - x_lo) * scale
    py = lambda y: 20 + (y_hi - y) * scale
    tmax = max(d["max_thickness_m"], 1e-6)
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" font-family="sans-serif" font-size="11">',
           f'<rect width="{w}" height="{h}" fill="white"/>',
           f'<text x="10" y="14">{label}: deposit thickness (plan view, x downslope)</text>']
    out.append(f'<rect x="{px(x_lo):.1f}" y="{py(y_hi):.1f}" width="{(x_hi-x_lo)*scale:.1f}" height="{(y_hi-y_lo)*scale:.1f}" fill="#f7f7f7" stroke="#999"/>')
    c = d["cell_m"]
    for j in range(d["ny"]):
        for i in range(d["nx"]):
            t = d["thickness_m"][j * d["nx"] + i]
            x = d["x0_m"] + i * c
            if t <= 0 or x + c < x_lo:
                continue
            y = d["y0_m"] + (j + 1) * c
            out.append(f'<rect x="{px(x):.1f}" y="{py(y):.1f}" width="{c*scale+0.3:.2f}" height="{c*scale+0.3:.2f}" fill="{colour(t, tmax)}"/>')
    cx = px(fl["corner_x_m"])
    out.append(f'<line x1="{cx:.1f}" x2="{cx:.1f}" y1="{py(y_hi):.1f}" y2="{py(y_lo):.1f}" stroke="#444" stroke-dasharray="4 3"/>'
               f'<text x="{cx+3:.1f}" y="{py(y_lo)+12:.1f}" fill="#444">slope foot (corner)</text>')
    for ring in r.get("obstacles_plan_m", []):
        pts = " ".join(f"{px(x):.1f},{py(y):.1f}" for x, y in ring)
        out.append(f'<polygon points="{pts}" fill="#555"/>')
    # scale bar 0.5 m and colour bar
    out.append(f'<line x1="{px(x_lo)+10:.1f}" x2="{px(x_lo)+10+0.5*scale:.1f}" y1="{h-12}" y2="{h-12}" stroke="black" stroke-width="3"/>'
               f'<text x="{px(x_lo)+10:.1f}" y="{h-18}">0.5 m</text>')
    for k in range(11):
        v = tmax * k / 10
        out.append(f'<rect x="{w-110}" y="{30+k*14}" width="20" height="14" fill="{colour(v, tmax)}" stroke="#ccc"/>'
                   f'<text x="{w-84}" y="{41+k*14}">{v*100:.1f} cm</text>')
    out.append("</svg>")
    open(path, "w").write("\n".join(out) + "\n")


def table(runs_full):
    """Markdown table of the run-out figures, one row per run."""
    rows = ["| run | dx (m) | steps | wall (s) | run-out s (m) | past corner (m) | max front speed (m/s) | stop time (s) "
            "| deposit area (m²) | volume (m³) | max thickness (m) at (x, y) | lateral spread (m) | upslope of obstacle "
            "| lost over the edge | boundary made / active mean |",
            "|" + "---|" * 15]
    for label, s in runs_full:
        a = s["avalanche"]
        d = a["deposit"]
        up = a["mass"]["upslope_of_obstacle_fraction"]
        stop = a["stop_time_s"]
        rows.append(
            f"| {label} | {s['solver']['dx_m']} | {s['steps']} | {s['wall_seconds']:.0f} | {a['runout_m']:.2f} | "
            f"{a['runout_from_foot_m']:.2f} | {a['max_front_speed_m_s']:.2f} | {'never (still moving)' if stop is None else f'{stop:.2f}'} | "
            f"{d['area_m2']:.3f} | {d['volume_m3']:.4f} | {d['max_thickness_m']:.3f} at ({d['max_at_m'][0]:.2f}, {d['max_at_m'][1]:.2f}) | "
            f"{d['lateral_spread_m']:.2f} | {'–' if up is None else f'{100*up:.1f} %'} | {100*a['mass']['lost_fraction']:.1f} % | "
            f"{a['boundary']['made']} / {a['boundary']['active_mean']:.0f} |")
    return "\n".join(rows)


def main():
    out_dir = sys.argv[1]
    runs = []
    full = []
    for arg in sys.argv[2:]:
        label, folder = arg.split("=", 1)
        s = json.load(open(os.path.join(folder, "summary.json")))
        runs.append((label, s["avalanche"]))
        full.append((label, s))
    os.makedirs(out_dir, exist_ok=True)
    front_svg(runs, os.path.join(out_dir, "kato-front.svg"))
    for label, r in runs:
        deposit_svg(label, r, os.path.join(out_dir, f"kato-deposit-{label.split()[0].lower()}.svg"))
    print(table(full))


if __name__ == "__main__":
    main()
