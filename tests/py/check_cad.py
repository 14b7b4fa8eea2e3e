#!/usr/bin/env python3
"""Reads an xsect CAD file with a real reader and compares every curve with
xsect's own evaluation.

    check_cad.py dxf|step|iges FILE EXPECTED.json

EXPECTED.json: {"model_size": S, "curves": [{"slice", "loop", "hole",
"domain": [a, b], "params": [...], "points": [[x, y, z], ...]}, ...]}.

dxf: ezdxf reads the file (ezdxf.readfile, then doc.audit()); each SPLINE,
in file order, is evaluated with ezdxf's own B-spline code at the params.
step / iges: OpenCascade (cadquery-ocp) reads the file and transfers it;
every edge must be a closed Geom_BSplineCurve; each is matched to an
expected curve by its domain and start point and evaluated at the params.

Prints diagnostics, then one JSON line: {"curves", "expected", "max_err",
"max_rel_err", "closed", "audit_errors", "audit_fixes", ...}. Exit 0 when the
file was read; the Rust test asserts on the numbers.
"""
import json
import sys

import numpy as np


def check_dxf(path, exp):
    import ezdxf

    doc = ezdxf.readfile(path)
    auditor = doc.audit()
    errors = [f"{e.code}: {e.message}" for e in auditor.errors]
    fixes = [f"{e.code}: {e.message}" for e in auditor.fixes]
    splines = list(doc.modelspace().query("SPLINE"))
    polylines = list(doc.modelspace().query("POLYLINE"))
    curves = exp["curves"]
    worst = 0.0
    closed = 0
    layer_ok = 0
    colour_ok = 0
    for s, c in zip(splines, curves):
        tool = s.construction_tool()
        got = np.array([tuple(p) for p in tool.points(c["params"])])
        want = np.asarray(c["points"])
        worst = max(worst, float(np.max(np.linalg.norm(got - want, axis=1))))
        if s.closed and np.linalg.norm(got[0] - got[-1]) <= 1e-9 * exp["model_size"]:
            closed += 1
        if s.dxf.layer == "SLICE_%06d" % c["slice"]:
            layer_ok += 1
        if s.dxf.color == (5 if c["hole"] else 1):
            colour_ok += 1
    layers = sorted(l.dxf.name for l in doc.layers)
    return {
        "curves": len(splines),
        "max_err": worst,
        "closed": closed,
        "layer_ok": layer_ok,
        "colour_ok": colour_ok,
        "polylines": len(polylines),
        "audit_errors": errors,
        "audit_fixes": fixes,
        "layers": layers,
        "dxfversion": doc.dxfversion,
        "insunits": doc.header.get("$INSUNITS"),
    }


def check_occ(kind, path, exp):
    from OCP.BRep import BRep_Tool
    from OCP.GeomAbs import GeomAbs_BSplineCurve
    from OCP.BRepAdaptor import BRepAdaptor_Curve
    from OCP.IFSelect import IFSelect_RetDone
    from OCP.TopAbs import TopAbs_EDGE
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopoDS import TopoDS

    from OCP.Interface import Interface_Static

    if kind == "step":
        from OCP.STEPControl import STEPControl_Reader

        reader = STEPControl_Reader()
    else:
        from OCP.IGESControl import IGESControl_Reader

        # OpenCascade splits C0 B-splines (the corners of a rectangle) into
        # C1 pieces by default; 0 keeps each IGES curve whole.
        reader = IGESControl_Reader()
        Interface_Static.SetIVal_s("read.iges.bspline.continuity", 0)
    status = reader.ReadFile(path)
    if status != IFSelect_RetDone:
        return {"read_status": int(status), "curves": 0}
    roots = reader.NbRootsForTransfer()
    reader.TransferRoots()
    shape = reader.OneShape()
    curves = exp["curves"]
    # OpenCascade converts lengths to millimetres: the file's declared unit
    # shows as this factor on every coordinate.
    scale = float(exp.get("unit_scale", 1.0))
    used = [False] * len(curves)
    worst = 0.0
    closed = 0
    bsplines = 0
    edges = 0
    unmatched = 0
    ex = TopExp_Explorer(shape, TopAbs_EDGE)
    while ex.More():
        edge = TopoDS.Edge(ex.Current())
        ex.Next()
        edges += 1
        ad = BRepAdaptor_Curve(edge)
        if ad.GetType() != GeomAbs_BSplineCurve:
            continue
        bsplines += 1
        bs = ad.BSpline()
        first, last = bs.FirstParameter(), bs.LastParameter()
        p0 = bs.Value(first)
        p0 = np.array([p0.X(), p0.Y(), p0.Z()])
        best, bd = -1, None
        for i, c in enumerate(curves):
            if used[i]:
                continue
            a, b = c["domain"]
            if abs(a - first) > 1e-9 * max(1.0, abs(a)) or abs(b - last) > 1e-9 * max(1.0, abs(b)):
                continue
            d = float(np.linalg.norm(np.asarray(c["points"][0]) * scale - p0))
            if bd is None or d < bd:
                best, bd = i, d
        if best < 0:
            unmatched += 1
            continue
        used[best] = True
        c = curves[best]
        got = []
        for t in c["params"]:
            q = bs.Value(t)
            got.append((q.X(), q.Y(), q.Z()))
        got = np.asarray(got)
        got = got / scale
        worst = max(worst, float(np.max(np.linalg.norm(got - np.asarray(c["points"]), axis=1))))
        if bs.IsClosed():
            closed += 1
    return {
        "read_status": 1,
        "roots": roots,
        "edges": edges,
        "curves": bsplines,
        "unmatched": unmatched,
        "max_err": worst,
        "closed": closed,
    }


def main():
    kind, path, exp_path = sys.argv[1:4]
    exp = json.load(open(exp_path))
    if kind == "dxf":
        rep = check_dxf(path, exp)
    else:
        rep = check_occ(kind, path, exp)
    rep["expected"] = len(exp["curves"])
    rep["model_size"] = exp["model_size"]
    rep["max_rel_err"] = rep.get("max_err", float("inf")) / exp["model_size"]
    print(json.dumps(rep))


if __name__ == "__main__":
    main()
