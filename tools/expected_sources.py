#!/usr/bin/env python3
"""Compute reference point statistics for the real test files with independent
readers (laspy + lazrs for LAS/LAZ, plyfile for PLY, numpy for XYZ text), and
write them to fixtures/expected_sources.json. tests/source_expected.rs compares
every entry with xsect's readers.

Usage (from the repository root):
    $XSECT_PYTHON tools/expected_sources.py [../shared/data] > fixtures/expected_sources.json

Per file the JSON holds:
  path        relative to the data directory
  reader      "laspy" | "plyfile" | "numpy" | "none"
  expect      "points": xsect must read exactly these points;
              "error":  xsect must refuse the file with a clear error
  why         (for "error", and where xsect and the reference reader differ)
  count       points the reference reader returned (all, finite or not)
  nonfinite   points with a NaN/inf coordinate (xsect skips and counts them)
  bounds      {"min": [x,y,z], "max": [x,y,z]} over the finite points (null if none)
  sums        checksum over the finite points, all in float64 with math.fsum:
              [sum x, sum y, sum z, sum x*y, sum y*z, sum z*x]
              Compare with |a - b| <= 1e-9 * (sum of |terms|) (the test uses
              n * max|coordinate| (squared for products) as that scale).

Coordinates are taken exactly as xsect defines them: LAS X*scale+offset in
float64; PLY vertex x, y, z of their declared type converted to float64;
XYZ the first three columns.
"""

import json
import math
import os
import struct
import sys

import numpy as np

DATA = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), "..", "..", "shared", "data")
DATA = os.path.abspath(DATA)


def stats(x, y, z):
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    z = np.asarray(z, dtype=np.float64)
    fin = np.isfinite(x) & np.isfinite(y) & np.isfinite(z)
    xf, yf, zf = x[fin], y[fin], z[fin]
    out = {"count": int(len(x)), "nonfinite": int((~fin).sum())}
    if len(xf):
        out["bounds"] = {
            "min": [float(xf.min()), float(yf.min()), float(zf.min())],
            "max": [float(xf.max()), float(yf.max()), float(zf.max())],
        }
    else:
        out["bounds"] = None
    out["sums"] = [
        math.fsum(xf.tolist()),
        math.fsum(yf.tolist()),
        math.fsum(zf.tolist()),
        math.fsum((xf * yf).tolist()),
        math.fsum((yf * zf).tolist()),
        math.fsum((zf * xf).tolist()),
    ]
    return out


def las_header_sanity(path):
    """Refuse files laspy cannot survive (it allocates by the VLR count:
    ~19 GB on garbage_nVariableLength.las) and report header/file mismatches."""
    with open(path, "rb") as f:
        b = f.read()
    hsize = struct.unpack_from("<H", b, 94)[0]
    off = struct.unpack_from("<I", b, 96)[0]
    nvlr = struct.unpack_from("<I", b, 100)[0]
    pf = b[104] & 0x3F
    compressed = b[104] & 0xC0 != 0
    rl = struct.unpack_from("<H", b, 105)[0]
    n = struct.unpack_from("<I", b, 107)[0]
    if b[25] >= 4 and hsize >= 375:
        n64 = struct.unpack_from("<Q", b, 247)[0]
        if n64:
            n = n64
    if nvlr * 54 > max(0, off - hsize):
        return ("vlr count %d cannot fit in the %d bytes before the point data" % (nvlr, off - hsize), n, compressed)
    if not compressed and b"laszip encoded" not in b[hsize:off] and off + n * rl > len(b):
        return ("truncated point data: header declares %d points of %d bytes from byte %d, file has %d bytes" % (n, rl, off, len(b)), n, compressed)
    return (None, n, compressed)


def do_las(path):
    import laspy

    problem, n, _ = las_header_sanity(path)
    if problem:
        return {"reader": "none", "expect": "error", "why": problem}
    las = laspy.read(path)
    e = {"reader": "laspy"}
    e.update(stats(las.x, las.y, las.z))
    if e["count"] != n:
        return {"reader": "laspy", "expect": "error", "why": "laspy read %d points but the header declares %d" % (e["count"], n)}
    e["expect"] = "points"
    return e


def normalized_ply(path):
    """Two header quirks xsect accepts but plyfile refuses: trailing blanks
    after the `ply` magic (PDAL writes/reads these) and `obj_info` lines after
    `property` lines. Returns (bytes, note) with them removed, or None."""
    with open(path, "rb") as f:
        b = f.read()
    end = b.find(b"end_header")
    if end < 0:
        return None
    head, body = b[:end], b[end:]
    notes = []
    lines = head.split(b"\n")
    if lines and lines[0].rstrip(b"\r") != b"ply" and lines[0].strip() == b"ply":
        lines[0] = b"ply"
        notes.append("trailing blanks after `ply`")
    kept = [l for l in lines if not l.lstrip().startswith(b"obj_info")]
    if len(kept) != len(lines):
        notes.append("`obj_info` after `property` lines")
    if not notes:
        return None
    return b"\n".join(kept) + body, notes


def do_ply(path):
    import io

    from plyfile import PlyData

    note = None
    try:
        ply = PlyData.read(path)
    except Exception as ex:  # noqa: BLE001 - any failure means "unreadable"
        why = "plyfile cannot read it: %s" % (str(ex).splitlines() or [type(ex).__name__])[0]
        fixed = normalized_ply(path)
        if fixed is None:
            return {"reader": "plyfile", "expect": "error", "why": why}
        try:
            ply = PlyData.read(io.BytesIO(fixed[0]))
        except Exception:  # noqa: BLE001
            return {"reader": "plyfile", "expect": "error", "why": why}
        note = "%s; xsect accepts %s, so the reference was computed by plyfile on a copy without them" % (why, " and ".join(fixed[1]))
    names = [el.name for el in ply.elements]
    if "vertex" not in names:
        return {"reader": "plyfile", "expect": "error", "why": "no vertex element (elements: %s)" % names}
    v = ply["vertex"].data
    props = v.dtype.names or ()
    for c in "xyz":
        if c not in props:
            return {"reader": "plyfile", "expect": "error", "why": "vertex element has no %s property (properties: %s)" % (c, list(props))}
    e = {"reader": "plyfile", "expect": "points"}
    if note:
        e["why"] = note
    e.update(stats(v["x"], v["y"], v["z"]))
    return e


def do_xyz(path):
    rows = []
    with open(path, "r", encoding="utf-8", errors="replace") as f:
        for i, line in enumerate(f):
            parts = line.replace(",", " ").replace(";", " ").split()
            if not parts or parts[0].startswith("#"):
                continue
            try:
                rows.append([float(p) for p in parts[:3]])
            except ValueError:
                if rows:
                    return {"reader": "numpy", "expect": "error", "why": "line %d is not numeric" % (i + 1)}
    a = np.array(rows, dtype=np.float64).reshape(-1, 3)
    e = {"reader": "numpy", "expect": "points"}
    e.update(stats(a[:, 0], a[:, 1], a[:, 2]))
    return e


def main():
    out = []
    roots = ["las", "las_edge", "pointcloud", "mesh"]
    for root in roots:
        for dirpath, _, files in sorted(os.walk(os.path.join(DATA, root))):
            for fn in sorted(files):
                full = os.path.join(dirpath, fn)
                rel = os.path.relpath(full, DATA)
                ext = fn.lower().rsplit(".", 1)[-1]
                if root == "mesh" and ext != "ply":
                    continue
                if ext in ("las", "laz"):
                    e = do_las(full)
                elif ext == "ply":
                    e = do_ply(full)
                elif ext == "xyz":
                    e = do_xyz(full)
                elif ext == "pcd":
                    e = {"reader": "none", "expect": "error", "why": "PCD is not a supported format: xsect must say `unsupported format: PCD` and how to convert"}
                else:
                    continue
                e = {"path": rel, **e}
                out.append(e)
                print("%-60s %s %s" % (rel, e["expect"], e.get("count", e.get("why", ""))), file=sys.stderr)
    json.dump({"schema": "xsect.expected_sources/1", "generated_by": "tools/expected_sources.py", "files": out}, sys.stdout, indent=1)
    sys.stdout.write("\n")


if __name__ == "__main__":
    main()
