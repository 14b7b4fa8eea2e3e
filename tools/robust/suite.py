#!/usr/bin/env python3
"""The robustness suite: xsect and the baseline on fresh random draws of a
population of parts, samplings and slicings, scored against exact sections.

    suite.py run --cases 640 [--seed S] --out DIR [--jobs 2] [--xsect BIN]
    suite.py case --seed S --index I --out DIR [--keep]      # replay one case
    suite.py report DIR [DIR...] [--md FILE]                 # the tables
    suite.py check SUBSET.json --out DIR [--record]          # fixed-seed regression check

Every run draws a fresh seed unless --seed is given, and prints it; case I
of seed S is the same draw on every machine (NumPy's PCG64 seeded by
(S, I)), so any case replays. A case is:

* a part: a family of ``families.py`` (random parameters; walls and gaps
  drawn in units of the sample spacing) or a real closed mesh, in one of
  three poses (its natural axis along z, another principal axis along z, or
  a random rotation), scaled to a size from 1e-2 to 1e4 units and sometimes
  moved far from the origin;
* a sampling of ``sampling.py``: area-uniform, multi-station scans with
  self-occlusion, single-station scans, or profile lines; noise sigma from 0
  to 0.3 % of the size, outliers from 0 to 3 %, up to 3 occluders; the
  spacing from sparse (1.5 % of the size) to 10x the harness's density;
* a slicing along z: a thickness from 0.2 to 5 % of the size (never under
  one spacing), or xsect's default.

xsect runs with ``--axis z``; the baseline (``../shared/eval/baseline.py``)
runs on the same cloud with the same slab grid (the first slab's start and
the thickness xsect used). Up to --score-slices records per case, chosen at
random, are scored for both tools with ``../shared/eval/score.py``'s own
functions against the exact mesh section at the record's mid-plane. Each
case is one JSON line of DIR/cases.jsonl: the draw, both tools' per-slice
rows, their notes and timings.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import subprocess
import sys
import time
import traceback

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
EVAL = os.environ.get("XSECT_EVAL", os.path.join(HERE, "..", "..", "..", "shared", "eval"))
# the harness's modules (score, contract, common), after this folder's own
sys.path.insert(0, EVAL)
sys.path.insert(0, HERE)

import families  # noqa: E402
import sampling  # noqa: E402

MODES = [("uniform", 0.45), ("scan", 0.25), ("profile", 0.15), ("single", 0.15)]
MAX_POINTS = 2_500_000
MIN_POINTS = 4_000


# --------------------------------------------------------------------------
# the draw
# --------------------------------------------------------------------------


def _pick(rng, table):
    names = [n for n, _ in table]
    w = np.array([p for _, p in table], float)
    return names[int(rng.choice(len(names), p=w / w.sum()))]


def random_rotation(rng):
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def axis_rotation(rng):
    """A rotation taking the part's x or y axis to z (a principal axis)."""
    if rng.random() < 0.5:
        R = np.array([[0, 0, 1], [0, 1, 0], [-1, 0, 0]], float)  # x -> z
    else:
        R = np.array([[1, 0, 0], [0, 0, 1], [0, -1, 0]], float)  # y -> z
    a = rng.uniform(0, 2 * math.pi)
    Rz = np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]])
    return Rz @ R


def draw(seed: int, index: int, family_list):
    """The parameters of case `index` of `seed` (no geometry yet)."""
    rng = np.random.default_rng([seed, index])
    c = {"seed": seed, "index": index}
    c["family"] = family_list[int(rng.integers(0, len(family_list)))]
    c["mode"] = _pick(rng, MODES)
    c["spacing_rel"] = families.loguni(rng, 0.0011, 0.015)
    c["size"] = families.loguni(rng, 1e-2, 1e4)
    r = rng.random()
    c["noise_rel"] = 0.0 if r < 0.15 else (rng.uniform(0, 0.001) if r < 0.75 else rng.uniform(0.001, 0.003))
    r = rng.random()
    c["outliers"] = 0.0 if r < 0.35 else (rng.uniform(0, 0.01) if r < 0.8 else rng.uniform(0.01, 0.03))
    c["occluders"] = 0 if rng.random() < 0.6 else int(rng.integers(1, 4))
    r = rng.random()
    c["pose"] = "random" if c["family"] == "real" or r < 0.3 else ("natural" if r < 0.8 else "principal")
    c["thickness_rel"] = None if rng.random() < 0.25 else families.loguni(rng, 0.002, 0.05)
    c["offset"] = rng.random() < 0.2
    c["stations"] = int(rng.integers(3, 9)) if c["mode"] == "scan" else 1
    c["aniso"] = rng.uniform(1.0, 5.0)
    c["profile_k"] = rng.uniform(3.0, 10.0)
    c["profile_tilt_deg"] = rng.uniform(30.0, 90.0)
    c["geometry_seed"] = int(rng.integers(0, 2**31))
    c["sample_seed"] = int(rng.integers(0, 2**31))
    return c


def build_case(c):
    """Mesh (world) and cloud of a drawn case; fills in the derived facts."""
    import manifold3d as m3d

    s = c["spacing_rel"]
    for _ in range(3):
        part = families.build(c["family"], np.random.default_rng(c["geometry_seed"]), s)
        area = part.manifold.surface_area()
        n = int(area / s**2)
        if n <= MAX_POINTS:
            break
        s = math.sqrt(area / MAX_POINTS) * 1.02
    n = max(MIN_POINTS, min(MAX_POINTS, n))
    c["spacing_rel_used"] = s
    c["points_nominal"] = n
    c["params"] = json.loads(json.dumps(part.params, default=float))
    c["wall_spacings"] = part.wall_spacings
    c["gap_spacings"] = part.gap_spacings
    mesh = part.manifold.to_mesh64()
    V = np.asarray(mesh.vert_properties, np.float64)[:, :3].copy()
    F = np.asarray(mesh.tri_verts, np.int64).copy()
    rng = np.random.default_rng(c["sample_seed"])
    R = {"natural": np.eye(3), "principal": axis_rotation(rng), "random": random_rotation(rng)}[c["pose"]]
    V = V @ R.T
    V = V - 0.5 * (V.min(0) + V.max(0))
    extent = float(np.ptp(V, axis=0).max())
    L = c["size"]
    V = V * (L / extent)
    s_w = s * L / extent  # spacing in world units
    if c["offset"]:
        V = V + rng.uniform(-1e3, 1e3, 3) * L
    c["spacing"] = s_w
    c["part_size"] = L
    sigma = c["noise_rel"] * L
    mode = c["mode"]
    if mode == "uniform":
        P = sampling.uniform(V, F, n, sigma, rng)
    elif mode in ("scan", "single"):
        P = sampling.scan(V, F, n, sigma, rng, stations=c["stations"], aniso=c["aniso"])
    else:
        k = c["profile_k"]
        tilt = math.radians(c["profile_tilt_deg"])
        az = rng.uniform(0, 2 * math.pi)
        normal = np.array([math.sin(tilt) * math.cos(az), math.sin(tilt) * math.sin(az), math.cos(tilt)])
        P = sampling.profile(V, F, s_w * math.sqrt(k), s_w / math.sqrt(k), sigma, rng, normal)
    P, spheres = sampling.occluders(P, c["occluders"], rng, 0.04 * L, 0.10 * L)
    P = sampling.outliers(P, V, c["outliers"], rng)
    P = P[rng.permutation(len(P))] if mode == "uniform" else P
    c["points"] = int(len(P))
    if c["thickness_rel"] is None:
        c["thickness"] = None
    else:
        c["thickness"] = max(c["thickness_rel"] * L, s_w)
    del m3d
    return V, F, P


# --------------------------------------------------------------------------
# running and scoring
# --------------------------------------------------------------------------


def run_tools(c, V, F, P, work, xsect, threads):
    from common import write_ply_mesh, write_ply_points

    os.makedirs(work, exist_ok=True)
    cloud = os.path.join(work, "cloud.ply")
    mesh = os.path.join(work, "mesh.ply")
    write_ply_points(cloud, P)
    write_ply_mesh(mesh, V, F)
    xo = os.path.join(work, "xsect")
    cmd = [xsect, "run", cloud, "-o", xo, "--axis", "z", "--formats", "jsonl", "--progress", "never",
           "--force", "--quiet", "--threads", str(threads)]
    if c["thickness"] is not None:
        cmd += ["--thickness", repr(c["thickness"])]
    t0 = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True)
    c["xsect_s"] = time.perf_counter() - t0
    c["xsect_rc"] = r.returncode
    if r.returncode not in (0, 3):
        c["xsect_err"] = r.stderr[-2000:]
        return mesh, None, None
    xc = os.path.join(xo, "curves.jsonl")
    with open(xc) as f:
        first = json.loads(f.readline())
    t0s, t1s = first["range"]
    c["thickness_used"] = t1s - t0s
    if c.get("no_baseline"):
        return mesh, xc, None
    bo = os.path.join(work, "baseline", "curves.jsonl")
    cmd = [sys.executable, os.path.join(EVAL, "baseline.py"), cloud, "--axis", "z",
           "--thickness", repr(t1s - t0s), "--start", repr(t0s), "-o", bo]
    t0 = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True, env=dict(os.environ, OMP_NUM_THREADS="1"))
    c["baseline_s"] = time.perf_counter() - t0
    c["baseline_rc"] = r.returncode
    if r.returncode != 0:
        c["baseline_err"] = r.stderr[-2000:]
        bo = None
    return mesh, xc, bo


def score(c, mesh, xc, bo, k, rng):
    import contract
    from score import Truth, score_slice

    truth = Truth(mesh)
    spacing = 2e-4 * truth.size
    viol = []
    xr = [p for p in contract.read_records(xc, viol) if p.ok]
    raw = {}
    with open(xc) as f:
        for line in f:
            rec = json.loads(line)
            raw[rec["slice"]] = rec
    br = {}
    if bo is not None:
        for p in contract.read_records(bo, []):
            if p.ok:
                br[p.slice] = p
    c["slices"] = len(xr)
    pick = sorted(rng.choice(len(xr), min(k, len(xr)), replace=False).tolist()) if xr else []
    rows = []
    for i in pick:
        pr = xr[i]
        row = {"slice": pr.slice}
        vx = []
        row["x"] = score_slice(truth, pr, spacing, vx)
        rec = raw.get(pr.slice, {})
        row["x"]["notes"] = rec.get("notes", [])
        row["x"]["open"] = sum(1 for lp in rec.get("loops", []) if not lp.get("closed", True))
        row["x"]["carried"] = sum(1 for lp in rec.get("loops", []) if lp.get("carried"))
        row["x"]["error"] = rec.get("error")
        row["x"]["outliers"] = rec.get("outliers")
        b = br.get(pr.slice)
        if b is not None and abs(b.mid - pr.mid) <= 1e-6 * max(1.0, abs(pr.mid)) + 1e-3 * (pr.t1 - pr.t0):
            row["b"] = score_slice(truth, b, spacing, [])
        rows.append(row)
    c["rows"] = rows


def run_case(args_tuple):
    c, out, xsect, threads, k, keep = args_tuple
    work = os.path.join(out, "work", f"case-{c['seed']}-{c['index']}")
    t0 = time.perf_counter()
    try:
        V, F, P = build_case(c)
        mesh, xc, bo = run_tools(c, V, F, P, work, xsect, threads)
        if xc is not None:
            score(c, mesh, xc, bo, k, np.random.default_rng([c["seed"], c["index"], 7]))
    except Exception:
        c["failure"] = traceback.format_exc()[-3000:]
    c["case_s"] = time.perf_counter() - t0
    if not keep:
        shutil.rmtree(work, ignore_errors=True)
    return c


# --------------------------------------------------------------------------
# commands
# --------------------------------------------------------------------------


def default_xsect():
    p = os.path.join(HERE, "..", "..", "target", "release", "xsect")
    return os.path.abspath(p)


def family_list(arg):
    names = list(families.FAMILIES)
    if not families.real_available():
        names.remove("real")
    if arg:
        names = [n for n in arg.split(",") if n]
    return names


def cmd_run(a):
    seed = a.seed if a.seed is not None else int.from_bytes(os.urandom(4), "little")
    indices = [int(x) for x in a.indices.split(",") if x] if a.indices else range(a.first, a.first + a.cases)
    print(f"suite: seed {seed} ({len(indices)} cases, replay one with: suite.py case --seed {seed} --index I)",
          file=sys.stderr, flush=True)
    os.makedirs(a.out, exist_ok=True)
    fams = family_list(a.families)
    cases = [draw(seed, i, fams) for i in indices]
    if a.modes:
        cases = [c for c in cases if c["mode"] in a.modes.split(",")]
    if a.no_baseline:
        for c in cases:
            c["no_baseline"] = True
    threads = 1 if a.jobs > 1 else 2
    jobs = [(c, a.out, a.xsect, threads, a.score_slices, a.keep) for c in cases]
    path = os.path.join(a.out, "cases.jsonl")
    t0 = time.perf_counter()
    done = 0
    with open(path, "a") as f:
        if a.jobs > 1:
            import multiprocessing as mp

            with mp.get_context("fork").Pool(a.jobs, maxtasksperchild=20) as pool:
                for c in pool.imap_unordered(run_case, jobs):
                    f.write(json.dumps(c, default=float) + "\n")
                    f.flush()
                    done += 1
                    _progress(done, len(jobs), t0, c)
        else:
            for j in jobs:
                c = run_case(j)
                f.write(json.dumps(c, default=float) + "\n")
                f.flush()
                done += 1
                _progress(done, len(jobs), t0, c)
    print(f"suite: seed {seed}: {done} cases in {time.perf_counter() - t0:.0f} s -> {path}", file=sys.stderr)
    import tables

    tables.main([a.out])


def _progress(done, total, t0, c):
    el = time.perf_counter() - t0
    tag = "FAIL" if "failure" in c else ("xsect rc %s" % c.get("xsect_rc") if c.get("xsect_rc") not in (0, 3) else "")
    print(f"  [{done}/{total} {el:.0f}s] {c['index']} {c['family']}/{c['mode']} "
          f"{c.get('points', 0)} pts {c.get('case_s', 0):.1f}s {tag}", file=sys.stderr, flush=True)


def cmd_case(a):
    fams = family_list(a.families)
    c = draw(a.seed, a.index, fams)
    threads = 2
    c = run_case((c, a.out, a.xsect, threads, a.score_slices, a.keep))
    json.dump(c, sys.stdout, indent=1, default=float)
    print()


def case_figures(c):
    """xsect's figures on one case (IoU median, Hausdorff p95 / size, right
    loops), as the tables pool them."""
    import tables

    f = tables.figures([c], "x")
    return {"iou_med": f["iou_med"], "haus_p95": f["haus_p95"], "loops": f["loops"]}


def cmd_check(a):
    """The fixed-seed regression subset: every case of SUBSET must keep its
    recorded figures (within the file's tolerances); exit 1 otherwise.
    ``--record`` rewrites the file's floors from this run instead."""
    with open(a.subset) as f:
        spec = json.load(f)
    tol = spec["tolerance"]
    fams = family_list(None)
    os.makedirs(a.out, exist_ok=True)
    bad = []
    for entry in spec["cases"]:
        c = draw(spec["seed"], entry["index"], fams)
        c["no_baseline"] = True
        c = run_case((c, a.out, a.xsect, 2, spec["score_slices"], False))
        name = f"seed {spec['seed']} index {entry['index']} {c['family']}/{c['mode']}"
        if "failure" in c or c.get("xsect_rc") not in (0, 3):
            bad.append(f"{name}: did not run: {(c.get('failure') or c.get('xsect_err') or '').strip()[-500:]}")
            continue
        got = case_figures(c)
        print(f"  {name}: IoU med {got['iou_med']:.4f}, Haus p95 {100 * got['haus_p95']:.2f} %, "
              f"loops {got['loops']:.3f}", file=sys.stderr, flush=True)
        if a.record:
            entry.update({k: (None if not math.isfinite(v) else round(v, 4)) for k, v in got.items()})
            entry["case"] = f"{c['family']}/{c['mode']}"
            continue
        floor = entry
        if floor.get("iou_med") is not None and not got["iou_med"] >= floor["iou_med"] - tol["iou_med"]:
            bad.append(f"{name}: IoU median {got['iou_med']:.4f} < recorded {floor['iou_med']} - {tol['iou_med']}")
        if floor.get("loops") is not None and not got["loops"] >= floor["loops"] - tol["loops"]:
            bad.append(f"{name}: right loops {got['loops']:.3f} < recorded {floor['loops']} - {tol['loops']}")
        h = floor.get("haus_p95")
        if h is not None and math.isfinite(got["haus_p95"]) and got["haus_p95"] > h * tol["haus_factor"] + tol["haus_abs"]:
            bad.append(f"{name}: Hausdorff p95 {100 * got['haus_p95']:.2f} % of the size > recorded "
                       f"{100 * h:.2f} % x {tol['haus_factor']} + {100 * tol['haus_abs']:.2f} %")
    if a.record:
        with open(a.subset, "w") as f:
            json.dump(spec, f, indent=1)
            f.write("\n")
        print(f"suite: recorded {len(spec['cases'])} cases into {a.subset}", file=sys.stderr)
    for b in bad:
        print("REGRESSION " + b, file=sys.stderr)
    return 1 if bad else 0


def cmd_compare(a):
    """A/B of two runs of the same draw (two xsect builds): the cases whose
    right-loop count or IoU median changed, then per sampling mode the
    pooled scored slices' right loops, IoU median and IoU p5 (``MODE`` is
    noise <= 0.1 % and outliers <= 1 %, ``MODE-any`` the rest)."""

    def load(d):
        with open(os.path.join(d, "cases.jsonl")) as f:
            return {r["index"]: r for r in map(json.loads, f)}

    def stats(rows):
        xs = [s["x"] for s in rows]
        loops = sum(x["loops_ok"] for x in xs) / max(1, len(xs))
        ious = sorted(x["iou"] for x in xs if x.get("iou") is not None)
        med = ious[len(ious) // 2] if ious else float("nan")
        p5 = ious[int(0.05 * len(ious))] if ious else float("nan")
        return loops, med, p5, len(xs)

    A, B = load(a.a), load(a.b)
    pools, better, worse = {}, 0, 0
    for i in sorted(A):
        ra, rb = A[i], B.get(i)
        if rb is None or "rows" not in ra or "rows" not in rb:
            continue
        la = sum(s["x"]["loops_ok"] for s in ra["rows"])
        lb = sum(s["x"]["loops_ok"] for s in rb["rows"])
        ia, ib = stats(ra["rows"])[1], stats(rb["rows"])[1]
        if la != lb or abs(ia - ib) > 0.01:
            print(f"case {i:3d} {ra['family']:8s} {ra['mode']:8s} right loops {la} -> {lb} of {len(ra['rows'])}"
                  f"  IoU median {ia:.3f} -> {ib:.3f}")
            if lb > la or (lb == la and ib > ia):
                better += 1
            else:
                worse += 1
        quiet = ra["noise_rel"] <= 0.001 and ra["outliers"] <= 0.01
        for k in (ra["mode"] if quiet else ra["mode"] + "-any", "everything"):
            pa, pb = pools.setdefault(k, ([], []))
            pa.extend(ra["rows"])
            pb.extend(rb["rows"])
    print(f"cases better {better}, worse {worse}")
    for k, (pa, pb) in sorted(pools.items()):
        sa, sb = stats(pa), stats(pb)
        print(f"{k:14s} slices {sa[3]:5d}  right loops {sa[0]:.3f} -> {sb[0]:.3f}  "
              f"IoU median {sa[1]:.4f} -> {sb[1]:.4f}  IoU p5 {sa[2]:.3f} -> {sb[2]:.3f}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run")
    r.add_argument("--cases", type=int, default=640)
    r.add_argument("--first", type=int, default=0)
    r.add_argument("--indices", default=None, help="comma list of case indices (instead of --first/--cases)")
    r.add_argument("--seed", type=int, default=None)
    r.add_argument("--out", required=True)
    r.add_argument("--jobs", type=int, default=2)
    r.add_argument("--modes", default=None)
    r.add_argument("--no-baseline", action="store_true", help="xsect only (A/B runs of two xsect builds)")
    c = sub.add_parser("case")
    c.add_argument("--seed", type=int, required=True)
    c.add_argument("--index", type=int, required=True)
    c.add_argument("--out", required=True)
    for q in (r, c):
        q.add_argument("--families", default=None)
        q.add_argument("--score-slices", type=int, default=16)
        q.add_argument("--keep", action="store_true")
        q.add_argument("--xsect", default=default_xsect())
    k = sub.add_parser("check")
    k.add_argument("subset")
    k.add_argument("--out", required=True)
    k.add_argument("--record", action="store_true")
    k.add_argument("--xsect", default=default_xsect())
    m = sub.add_parser("compare", help="A/B of two runs of one draw (two builds)")
    m.add_argument("a")
    m.add_argument("b")
    p = sub.add_parser("report")
    p.add_argument("dirs", nargs="+")
    p.add_argument("--md", default=None)
    a = ap.parse_args(argv)
    if a.cmd == "run":
        cmd_run(a)
    elif a.cmd == "case":
        cmd_case(a)
    elif a.cmd == "check":
        sys.exit(cmd_check(a))
    elif a.cmd == "compare":
        cmd_compare(a)
    else:
        import tables

        tables.main(a.dirs + (["--md", a.md] if a.md else []))


if __name__ == "__main__":
    main()
