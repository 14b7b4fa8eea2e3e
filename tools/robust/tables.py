#!/usr/bin/env python3
"""Tables of a robustness-suite run: tables.py DIR [DIR...] [--md FILE] [--json FILE]

Per slice, as ../shared/eval/score.py scores it: IoU over every slice that is
not empty in both (a missing or extra slice counts 0); Hausdorff over the
slices where both have loops, divided by the case's part size; the right
loop count over every scored slice. For xsect a slice whose notes say the
data cannot separate two walls counts as a wrong loop count (the issue's
rule). Figures pool the scored slices of all cases in a group.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
from collections import defaultdict

import numpy as np

CANNOT = "cannot separate"

# (name, filter, targets: iou_med, iou_p5, haus_rel_p95, loops)
SAME_NOISE = lambda c: c["noise_rel"] <= 0.001 and c["outliers"] <= 0.01  # noqa: E731
POPULATIONS = [
    ("area-uniform, noise <= 0.1 %, outliers <= 1 %", lambda c: c["mode"] == "uniform" and SAME_NOISE(c),
     (0.99, 0.90, 0.005, 0.97)),
    ("multi-station scans, same noise", lambda c: c["mode"] == "scan" and SAME_NOISE(c), (0.98, 0.80, 0.015, 0.93)),
    ("profile lines, same noise", lambda c: c["mode"] == "profile" and SAME_NOISE(c), (0.98, 0.85, 0.010, 0.95)),
    ("single station, same noise", lambda c: c["mode"] == "single" and SAME_NOISE(c), None),
    ("walls of 1-3 spacings (area-uniform, same noise)",
     lambda c: c.get("wall_spacings") is not None and 1.0 <= c["wall_spacings"] <= 3.0 and c["mode"] == "uniform"
     and SAME_NOISE(c), (0.97, None, None, 0.95)),
    ("walls of 1-3 spacings (any sampling, any noise)",
     lambda c: c.get("wall_spacings") is not None and 1.0 <= c["wall_spacings"] <= 3.0, None),
    ("everything", lambda c: True, None),
]


def load(dirs):
    cases = []
    for d in dirs:
        p = d if d.endswith(".jsonl") else os.path.join(d, "cases.jsonl")
        with open(p) as f:
            for line in f:
                if line.strip():
                    cases.append(json.loads(line))
    return cases


def figures(cases, tool):
    iou, haus, loops = [], [], []
    for c in cases:
        for r in c.get("rows", []):
            s = r.get(tool)
            if s is None:
                continue
            if s["status"] != "empty":
                iou.append(s.get("iou", 0.0))
            if s["status"] == "ok":
                haus.append(s["haus"] / c["part_size"])
            ok = s["loops_ok"]
            if tool == "x" and any(CANNOT in n for n in s.get("notes", [])):
                ok = False
            loops.append(bool(ok))
    f = {"n": len(loops), "cases": len(cases)}
    f["iou_med"] = float(np.median(iou)) if iou else math.nan
    f["iou_p5"] = float(np.percentile(iou, 5)) if iou else math.nan
    f["haus_p95"] = float(np.percentile(haus, 95)) if haus else math.nan
    f["loops"] = float(np.mean(loops)) if loops else math.nan
    return f


def fmt(x, nd=3):
    return "-" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f"{x:.{nd}f}"


def pct(x):
    return "-" if not math.isfinite(x) else f"{100 * x:.2f} %"


def verdict(fx, target):
    if target is None:
        return ""
    im, ip, hp, lo = target
    checks = []
    if im is not None:
        checks.append(fx["iou_med"] >= im)
    if ip is not None:
        checks.append(fx["iou_p5"] >= ip)
    if hp is not None:
        checks.append(fx["haus_p95"] <= hp)
    if lo is not None:
        checks.append(fx["loops"] >= lo)
    return "PASS" if all(checks) else "FAIL"


def ahead(fx, fb):
    """xsect ahead of the baseline on IoU median, Hausdorff p95 and loops."""
    if not math.isfinite(fb["iou_med"]):
        return True
    return (fx["iou_med"] >= fb["iou_med"] and (not math.isfinite(fb["haus_p95"]) or fx["haus_p95"] <= fb["haus_p95"])
            and fx["loops"] >= fb["loops"])


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("dirs", nargs="+")
    ap.add_argument("--md", default=None)
    ap.add_argument("--json", default=None)
    a = ap.parse_args(argv)
    cases = load(a.dirs)
    good = [c for c in cases if "failure" not in c and c.get("xsect_rc") in (0, 3)]
    failed = [c for c in cases if c not in good]
    seeds = sorted({c["seed"] for c in cases})
    out = []
    out.append(f"robustness suite: {len(cases)} cases (seeds {', '.join(map(str, seeds))}), "
               f"{len(failed)} failed to run, {sum(len(c.get('rows', [])) for c in good)} scored slices")
    for c in failed[:10]:
        why = c.get("failure") or c.get("xsect_err") or ""
        out.append(f"  failed: seed {c['seed']} index {c['index']} {c['family']}/{c['mode']}: "
                   f"{why.strip().splitlines()[-1] if why.strip() else 'xsect rc ' + str(c.get('xsect_rc'))}")
    out.append("")
    out.append("| population | cases | slices | IoU median x / base | IoU p5 x / base | Haus p95 / size x / base "
               "| right loops x / base | target |")
    out.append("|---|---|---|---|---|---|---|---|")
    summary = {"populations": [], "cells": []}
    for name, flt, target in POPULATIONS:
        sel = [c for c in good if flt(c)]
        fx, fb = figures(sel, "x"), figures(sel, "b")
        out.append(f"| {name} | {len(sel)} | {fx['n']} | {fmt(fx['iou_med'], 4)} / {fmt(fb['iou_med'], 4)} | "
                   f"{fmt(fx['iou_p5'])} / {fmt(fb['iou_p5'])} | {pct(fx['haus_p95'])} / {pct(fb['haus_p95'])} | "
                   f"{fmt(fx['loops'])} / {fmt(fb['loops'])} | {verdict(fx, target)} |")
        summary["populations"].append({"name": name, "x": fx, "b": fb, "verdict": verdict(fx, target)})
    out.append("")
    out.append("Family x sampling (all noise levels): xsect / baseline; `ahead` = xsect ahead on all three")
    out.append("")
    out.append("| family | sampling | cases | IoU med | Haus p95 / size | loops | ahead |")
    out.append("|---|---|---|---|---|---|---|")
    cells = defaultdict(list)
    for c in good:
        cells[(c["family"], c["mode"])].append(c)
    n_ahead = 0
    for key in sorted(cells):
        sel = cells[key]
        fx, fb = figures(sel, "x"), figures(sel, "b")
        ah = ahead(fx, fb)
        n_ahead += ah
        out.append(f"| {key[0]} | {key[1]} | {len(sel)} | {fmt(fx['iou_med'], 4)} / {fmt(fb['iou_med'], 4)} | "
                   f"{pct(fx['haus_p95'])} / {pct(fb['haus_p95'])} | {fmt(fx['loops'])} / {fmt(fb['loops'])} | "
                   f"{'yes' if ah else 'NO'} |")
        summary["cells"].append({"family": key[0], "mode": key[1], "x": fx, "b": fb, "ahead": ah})
    out.append("")
    out.append(f"cells ahead of the baseline: {n_ahead} of {len(cells)}")
    xs = sum(c.get("xsect_s", 0) for c in good)
    bs = sum(c.get("baseline_s", 0) for c in good)
    pts = sum(c.get("points", 0) for c in good)
    out.append(f"tool time: xsect {xs:.0f} s, baseline {bs:.0f} s, {pts / 1e6:.1f} M points")
    text = "\n".join(out)
    print(text)
    if a.md:
        with open(a.md, "w") as f:
            f.write(text + "\n")
    if a.json:
        with open(a.json, "w") as f:
            json.dump(summary, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
