"""The batch engine's scaling figure and table from one run of its benchmark.

Run (from the repository root), on a quiet machine:

    cargo bench -p ornithopter --bench batch > /tmp/batch_bench.txt
    python3 crates/ornithopter/benches/batch_figure.py /tmp/batch_bench.txt docs/batch_scaling.svg

Reads divan's table (each iteration flies every vehicle for 20 RK4 steps), prints ns a
vehicle-step (fastest and median) for every group and N as a Markdown table, and writes an
SVG of the fastest ns a vehicle-step against N (log N) for the groups that sweep N. Standard
library only.
"""

import math
import re
import sys

STEPS = 20
UNITS = {"ns": 1.0, "µs": 1e3, "us": 1e3, "ms": 1e6, "s": 1e9}
TIME = r"([0-9.]+)\s*(ns|µs|us|ms|s)\b"


def parse(text):
    """{group: {n: (fastest_ns, median_ns)}} in ns a vehicle-step."""
    groups, group = {}, None
    for line in text.splitlines():
        m = re.match(r"^[│ ]*[├╰]─ (\w+)\s+│", line)
        if m and not re.search(TIME, line):
            group = m.group(1)
            groups.setdefault(group, {})
            continue
        m = re.match(r"^[│ ]*[├╰]─ (\d+)\s+" + TIME + r"\s+│\s+" + TIME + r"\s+│\s+" + TIME, line)
        if m and group:
            n = int(m.group(1))
            fastest = float(m.group(2)) * UNITS[m.group(3)]
            median = float(m.group(6)) * UNITS[m.group(7)]
            groups[group][n] = (fastest / (STEPS * n), median / (STEPS * n))
    return groups


def svg(groups, title):
    w, h, left, right, top, bottom = 680, 420, 70, 180, 40, 360
    series = {g: v for g, v in groups.items() if len(v) >= 3}
    ns = [n for v in series.values() for n in v]
    ys = [f for v in series.values() for f, _ in v.values()]
    lo, hi = 0.0, max(ys) * 1.1
    x_lo, x_hi = 0.0, math.log10(max(ns))
    px = lambda n: left + (w - right - left) * (math.log10(n) - x_lo) / (x_hi - x_lo or 1)
    py = lambda y: bottom - (bottom - top) * (y - lo) / (hi - lo)
    out = [
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" '
        'font-family="sans-serif" font-size="12">',
        f'<rect width="{w}" height="{h}" fill="white"/>',
        f'<text x="{(left + w - right) / 2}" y="22" text-anchor="middle" font-size="14">{title}</text>',
    ]
    for e in range(int(x_hi) + 1):
        x = px(10**e)
        out.append(f'<line x1="{x:.1f}" y1="{top}" x2="{x:.1f}" y2="{bottom}" stroke="#ddd"/>')
        out.append(f'<text x="{x:.1f}" y="{bottom + 18}" text-anchor="middle">1e{e}</text>')
    step = 10 ** math.floor(math.log10(hi / 5))
    step *= 5 if hi / step > 25 else (2 if hi / step > 10 else 1)
    y = 0.0
    while y <= hi:
        out.append(f'<line x1="{left}" y1="{py(y):.1f}" x2="{w - right}" y2="{py(y):.1f}" stroke="#ddd"/>')
        out.append(f'<text x="{left - 6}" y="{py(y) + 4:.1f}" text-anchor="end">{y:g}</text>')
        y += step
    out.append(f'<text x="{(left + w - right) / 2}" y="{h - 20}" text-anchor="middle">vehicles N</text>')
    out.append(
        f'<text x="18" y="{(top + bottom) / 2}" text-anchor="middle" '
        f'transform="rotate(-90 18 {(top + bottom) / 2})">ns a vehicle-step (fastest)</text>'
    )
    colours = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b"]
    for k, (g, v) in enumerate(sorted(series.items())):
        c = colours[k % len(colours)]
        pts = " ".join(f"{px(n):.1f},{py(f):.1f}" for n, (f, _) in sorted(v.items()))
        out.append(f'<polyline points="{pts}" fill="none" stroke="{c}" stroke-width="2"/>')
        for n, (f, _) in sorted(v.items()):
            out.append(f'<circle cx="{px(n):.1f}" cy="{py(f):.1f}" r="3" fill="{c}"/>')
        ly = top + 10 + 18 * k
        out.append(f'<line x1="{w - right + 10}" y1="{ly}" x2="{w - right + 30}" y2="{ly}" stroke="{c}" stroke-width="2"/>')
        out.append(f'<text x="{w - right + 35}" y="{ly + 4}">{g}</text>')
    out.append("</svg>")
    return "\n".join(out) + "\n"


def main():
    if len(sys.argv) != 3:
        sys.exit("usage: batch_figure.py BENCH_OUTPUT.txt OUT.svg")
    groups = parse(open(sys.argv[1], encoding="utf-8").read())
    if not groups:
        sys.exit(f"{sys.argv[1]}: no divan table found")
    print("| group | N | fastest ns | median ns |")
    print("|---|---|---|---|")
    for g, v in groups.items():
        for n, (f, m) in sorted(v.items()):
            print(f"| {g} | {n:,} | {f:.1f} | {m:.1f} |")
    if not any(len(v) >= 3 for v in groups.values()):
        sys.exit("no group sweeps three or more N: no figure written")
    with open(sys.argv[2], "w", encoding="utf-8") as f:
        f.write(svg(groups, "Batch engine: ns a vehicle-step against N"))
    print(f"wrote {sys.argv[2]}")


if __name__ == "__main__":
    main()
