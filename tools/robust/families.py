"""Parametric families of parts for the robustness suite, built by CSG.

Every family is a function ``build(rng, s)`` of a NumPy generator and the
surface sample spacing ``s`` the case will be drawn at, both in the part's
normalised units (the part's largest extent is about 1). It returns a
``Part``: a closed manifold (manifold3d, so every section is exact) and the
facts the report groups by — the thinnest wall and the narrowest gap between
material, each in units of ``s`` (so "walls of 1 to 20 spacings" is a draw,
not an accident of the mesh).

The families (``FAMILIES``) cover what the issue lists: plates with random
hole patterns, tubes, sheet-metal trays and thin ribs, brackets, stepped
shafts, pockets, slots, gears, domes and spheres, separate parts close
together, and the real closed meshes of ``../shared/data/mesh`` (``real``).
A part is placed by the caller (rotation, scale); nothing here depends on
the sampling.
"""
from __future__ import annotations

import glob
import math
import os
from dataclasses import dataclass, field

import numpy as np
import manifold3d as m3d
from manifold3d import CrossSection, Manifold


@dataclass
class Part:
    """One drawn part in normalised units."""

    manifold: Manifold
    family: str
    # the draw's parameters, for the record and for replaying
    params: dict = field(default_factory=dict)
    # thinnest wall and narrowest gap between material, in spacings
    # (None when the family has no such feature by construction)
    wall_spacings: float | None = None
    gap_spacings: float | None = None
    # natural slicing axis of the part before rotation ('z' for most)
    axis: str = "z"


def segs(r: float, s: float) -> int:
    """Facets of a circle of radius r: chords well under the spacing."""
    return int(min(512, max(48, math.ceil(2 * math.pi * r / (0.5 * s) / 4) * 4)))


def cyl(r, h, s, x=0.0, y=0.0, z0=0.0):
    return Manifold.cylinder(h, r, r, segs(r, s)).translate((x, y, z0))


def box(x0, x1, y0, y1, z0, z1):
    return Manifold.cube((x1 - x0, y1 - y0, z1 - z0)).translate((x0, y0, z0))


def loguni(rng, a, b):
    return float(math.exp(rng.uniform(math.log(a), math.log(b))))


def _place_circles(rng, n, rmin, rmax, x0, x1, y0, y1, lig):
    """Up to n circles inside the rectangle with at least `lig` of material
    between any two and between a circle and the rectangle's edge."""
    out = []
    for _ in range(40 * n):
        if len(out) >= n:
            break
        r = loguni(rng, rmin, rmax)
        if x1 - x0 < 2 * (r + lig) or y1 - y0 < 2 * (r + lig):
            continue
        x = rng.uniform(x0 + r + lig, x1 - r - lig)
        y = rng.uniform(y0 + r + lig, y1 - r - lig)
        if all(math.hypot(x - a, y - b) >= r + c + lig for a, b, c in out):
            out.append((x, y, r))
    return out


# --------------------------------------------------------------------------
# families
# --------------------------------------------------------------------------


def plate(rng, s):
    """Plate with a random pattern of through holes (2 spacings to 30 % of
    the part), close to each other and to the edges."""
    w, d = 1.0, rng.uniform(0.4, 1.0)
    h = rng.uniform(0.05, 0.35)
    lig = max(2.0 * s, loguni(rng, 2.0 * s, 0.08))
    rmin = 2.0 * s
    rmax = max(rmin * 1.01, 0.3 * min(w, d) / 2)
    holes = _place_circles(rng, int(rng.integers(1, 13)), rmin, rmax, -w / 2, w / 2, -d / 2, d / 2, lig)
    body = box(-w / 2, w / 2, -d / 2, d / 2, 0, h)
    if holes:
        cuts = [cyl(r, h + 0.2, s, x, y, -0.1) for x, y, r in holes]
        body = Manifold.batch_boolean([body] + cuts, m3d.OpType.Subtract)
    return Part(body, "plate", {"w": w, "d": d, "h": h, "holes": holes}, gap_spacings=lig / s)


def tube(rng, s):
    """Tube or pipe with a wall of 1 to 20 spacings."""
    k = loguni(rng, 1.0, 20.0)
    wall = k * s
    ro = rng.uniform(0.15, 0.5)
    if wall > 0.6 * ro:
        ro = wall / 0.6
    h = rng.uniform(0.5, 1.0) if rng.random() < 0.7 else rng.uniform(0.1, 0.5)
    body = cyl(ro, h, s) - cyl(ro - wall, h + 0.2, s, z0=-0.1)
    return Part(body, "tube", {"r_out": ro, "wall": wall, "h": h}, wall_spacings=k)


def tray(rng, s):
    """Sheet-metal tray (an open box with thin walls and floor) or a plate
    with thin ribs standing on it; walls of 1 to 6 spacings."""
    k = loguni(rng, 1.0, 6.0)
    t = k * s
    w, d = 1.0, rng.uniform(0.4, 1.0)
    h = rng.uniform(0.1, 0.4)
    if rng.random() < 0.5:
        body = box(-w / 2, w / 2, -d / 2, d / 2, 0, h) - box(-w / 2 + t, w / 2 - t, -d / 2 + t, d / 2 - t, t, h + 0.1)
        return Part(body, "tray", {"kind": "tray", "t": t, "w": w, "d": d, "h": h}, wall_spacings=k)
    base = rng.uniform(0.03, 0.1)
    n = int(rng.integers(2, 7))
    xs = np.linspace(-w / 2 + 0.1, w / 2 - 0.1, n)
    ribs = [box(x - t / 2, x + t / 2, -d / 2, d / 2, 0, h) for x in xs]
    body = Manifold.batch_boolean([box(-w / 2, w / 2, -d / 2, d / 2, 0, base)] + ribs, m3d.OpType.Add)
    gap = (xs[1] - xs[0] - t) / s
    return Part(body, "tray", {"kind": "ribs", "t": t, "n": n, "base": base, "h": h}, wall_spacings=k, gap_spacings=gap)


def bracket(rng, s):
    """L or U profile extruded, with holes through base and legs."""
    w = 1.0
    tb = rng.uniform(0.06, 0.2)
    tl = rng.uniform(0.06, 0.2)
    hl = rng.uniform(0.3, 0.9)
    d = rng.uniform(0.3, 0.8)
    parts = [box(-w / 2, w / 2, -d / 2, d / 2, 0, tb), box(-w / 2, -w / 2 + tl, -d / 2, d / 2, 0, hl)]
    u = rng.random() < 0.4
    if u:
        parts.append(box(w / 2 - tl, w / 2, -d / 2, d / 2, 0, hl))
    body = Manifold.batch_boolean(parts, m3d.OpType.Add)
    lig = max(2 * s, 0.02)
    holes = _place_circles(rng, int(rng.integers(0, 4)), 2 * s, 0.12, -w / 2 + tl, w / 2 - (tl if u else 0), -d / 2, d / 2, lig)
    cuts = [cyl(r, tb + 0.2, s, x, y, -0.1) for x, y, r in holes]
    rl = min(0.12, 0.3 * min(d, hl - tb))
    if rl > 2 * s and rng.random() < 0.7:
        zc = rng.uniform(tb + rl + lig, max(tb + rl + lig, hl - rl - lig))
        cuts.append(Manifold.cylinder(w + 0.4, rl, rl, segs(rl, s)).rotate((0, 90, 0)).translate((-w / 2 - 0.2, 0, zc)))
    if cuts:
        body = Manifold.batch_boolean([body] + cuts, m3d.OpType.Subtract)
    return Part(body, "bracket", {"u": u, "tb": tb, "tl": tl, "hl": hl, "d": d, "holes": holes}, gap_spacings=lig / s)


def shaft(rng, s):
    """Stepped shaft: 2 to 5 coaxial cylinders, sometimes with a bore."""
    n = int(rng.integers(2, 6))
    lens = rng.uniform(0.5, 1.5, n)
    lens = lens / lens.sum()
    radii = rng.uniform(0.08, 0.35, n)
    z = 0.0
    parts = []
    for r, L in zip(radii, lens):
        parts.append(cyl(float(r), float(L), s, z0=z))
        z += float(L)
    body = Manifold.batch_boolean(parts, m3d.OpType.Add)
    bore = None
    if rng.random() < 0.4:
        bore = float(rng.uniform(0.3, 0.7) * radii.min())
        body = body - cyl(bore, 1.2, s, z0=-0.1)
    return Part(body, "shaft", {"radii": radii.tolist(), "lens": lens.tolist(), "bore": bore},
                wall_spacings=None if bore is None else (radii.min() - bore) / s)


def pocket(rng, s):
    """Block with blind rectangular / rounded pockets and an open slot."""
    w, d, h = 1.0, rng.uniform(0.5, 0.9), rng.uniform(0.2, 0.6)
    body = box(-w / 2, w / 2, -d / 2, d / 2, 0, h)
    cuts = []
    wall = max(2 * s, rng.uniform(0.03, 0.12))
    n = int(rng.integers(1, 4))
    x = -w / 2 + wall
    span = (w - (n + 1) * wall) / n
    for _ in range(n):
        pw = span * rng.uniform(0.6, 1.0)
        pd = (d - 2 * wall) * rng.uniform(0.4, 1.0)
        depth = h * rng.uniform(0.3, 0.8)
        rr = min(pw, pd) * rng.uniform(0.0, 0.3)
        sq = CrossSection.square((pw - 2 * rr, pd - 2 * rr), center=True)
        if rr > 0:
            sq = sq.offset(rr, m3d.JoinType.Round, quality=segs(rr, s))
        cuts.append(Manifold.extrude(sq, depth + 0.1).translate((x + pw / 2, 0, h - depth)))
        x += span + wall
    if rng.random() < 0.5:
        sw = rng.uniform(0.05, 0.15)
        cuts.append(box(w / 2 - 0.25, w / 2 + 0.1, -sw / 2, sw / 2, -0.1, h + 0.1) + cyl(sw / 2, h + 0.2, s, w / 2 - 0.25, 0, -0.1))
    body = Manifold.batch_boolean([body] + cuts, m3d.OpType.Subtract)
    return Part(body, "pocket", {"w": w, "d": d, "h": h, "n": n, "wall": wall}, wall_spacings=wall / s)


def slot(rng, s):
    """Plate with stadium-shaped slots."""
    w, d, h = 1.0, rng.uniform(0.4, 0.9), rng.uniform(0.05, 0.3)
    lig = max(2 * s, rng.uniform(0.02, 0.1))
    cuts = []
    n = int(rng.integers(1, 6))
    for i in range(n):
        sw = loguni(rng, 4 * s, 0.15)
        sl = rng.uniform(sw, 0.5)
        ang = rng.uniform(0, math.pi)
        cx, cy = rng.uniform(-w / 2 + sl / 2 + lig, w / 2 - sl / 2 - lig), rng.uniform(-d / 2 + sl / 2 + lig, d / 2 - sl / 2 - lig) if d > sl + 2 * lig else 0.0
        st = CrossSection.square((sl - sw, sw), center=True) + CrossSection.circle(sw / 2, segs(sw / 2, s)).translate((-(sl - sw) / 2, 0)) + \
            CrossSection.circle(sw / 2, segs(sw / 2, s)).translate(((sl - sw) / 2, 0))
        st = st.rotate(math.degrees(ang)).translate((cx, cy))
        cand = Manifold.extrude(st, h + 0.2).translate((0, 0, -0.1))
        # keep the ligament: reject a slot that comes too near another or the edge
        grown = Manifold.extrude(st.offset(lig, m3d.JoinType.Round, quality=32), h + 0.2).translate((0, 0, -0.1))
        bb = grown.bounding_box()
        if bb[0] < -w / 2 or bb[3] > w / 2 or bb[1] < -d / 2 or bb[4] > d / 2:
            continue
        if any((grown ^ c).volume() > 1e-12 for c in cuts):
            continue
        cuts.append(cand)
    body = box(-w / 2, w / 2, -d / 2, d / 2, 0, h)
    if cuts:
        body = Manifold.batch_boolean([body] + cuts, m3d.OpType.Subtract)
    return Part(body, "slot", {"w": w, "d": d, "h": h, "slots": len(cuts)}, gap_spacings=lig / s)


def gear(rng, s):
    """Spur gear (trapezoidal teeth) with a bore, sometimes a hub."""
    z = int(rng.integers(8, 41))
    ro = 0.5
    depth = min(0.25 * ro, rng.uniform(1.0, 2.5) * 2 * math.pi * ro / z / 2)
    ri = ro - depth
    pts = []
    for i in range(z):
        a0 = 2 * math.pi * i / z
        da = 2 * math.pi / z
        for f, r in ((0.0, ri), (0.15, ri), (0.35, ro), (0.65, ro), (0.85, ri)):
            a = a0 + f * da
            pts.append((r * math.cos(a), r * math.sin(a)))
    h = rng.uniform(0.05, 0.3)
    body = Manifold.extrude(CrossSection([np.array(pts)]), h)
    if rng.random() < 0.4:
        body = body + cyl(rng.uniform(0.12, 0.25), h + rng.uniform(0.05, 0.2), s)
    bore = rng.uniform(0.04, 0.5 * ri)
    body = body - cyl(bore, 2.0, s, z0=-0.5)
    tooth_gap = 2 * math.pi * ri / z * 0.3
    return Part(body, "gear", {"teeth": z, "depth": depth, "h": h, "bore": bore}, gap_spacings=tooth_gap / s)


def dome(rng, s):
    """Surfaces at a shallow angle to the slicing plane: a sphere, a dome on
    a cylinder, an ellipsoid, a torus, a cone (chamfer)."""
    kind = ["sphere", "dome", "ellipsoid", "torus", "cone"][int(rng.integers(0, 5))]
    n = segs(0.5, s)
    if kind == "sphere":
        body = Manifold.sphere(0.5, n)
    elif kind == "dome":
        r = 0.5
        hc = rng.uniform(0.0, 0.5)
        body = Manifold.sphere(r, n) ^ box(-1, 1, -1, 1, 0, 1)
        body = body.scale((1, 1, rng.uniform(0.3, 1.0)))
        if hc > 0:
            body = body + cyl(r, hc, s, z0=-hc)
    elif kind == "ellipsoid":
        body = Manifold.sphere(0.5, n).scale((1.0, rng.uniform(0.4, 1.0), rng.uniform(0.3, 1.0)))
    elif kind == "torus":
        R = 0.35
        r = rng.uniform(0.06, 0.15)
        body = Manifold.revolve(CrossSection.circle(r, segs(r, s)).translate((R, 0)), segs(R + r, s))
        if rng.random() < 0.5:
            body = body.rotate((90, 0, 0))
    else:
        r1 = 0.5
        r2 = rng.uniform(0.0, 0.4)
        body = Manifold.cylinder(rng.uniform(0.1, 0.5), r1, r2, n)
    return Part(body, "dome", {"kind": kind})


def cluster(rng, s):
    """Several separate parts (posts, boxes) close together: gaps of 2 to
    20 spacings."""
    n = int(rng.integers(2, 6))
    gap = loguni(rng, 2.0, 20.0) * s
    h = rng.uniform(0.2, 1.0)
    parts, placed = [], []
    for _ in range(60 * n):
        if len(parts) >= n:
            break
        r = rng.uniform(0.06, 0.25)
        if placed:
            # next to a placed part, `gap` away from its rim
            j = int(rng.integers(0, len(placed)))
            a = rng.uniform(0, 2 * math.pi)
            x = placed[j][0] + (placed[j][2] + gap + r) * math.cos(a)
            y = placed[j][1] + (placed[j][2] + gap + r) * math.sin(a)
        else:
            x = y = 0.0
        if any(math.hypot(x - a, y - b) < r + c + gap * 0.999 for a, b, c in placed):
            continue
        placed.append((x, y, r))
        if rng.random() < 0.5:
            parts.append(cyl(r, h * rng.uniform(0.6, 1.0), s, x, y))
        else:
            q = r / math.sqrt(2)
            parts.append(box(x - q, x + q, y - q, y + q, 0, h * rng.uniform(0.6, 1.0)))
    body = Manifold.batch_boolean(parts, m3d.OpType.Add)
    return Part(body, "cluster", {"n": len(parts), "gap": gap}, gap_spacings=gap / s)


REAL_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "..", "shared", "data", "mesh")
# the closed 2-manifolds of ../shared/data/mesh (the others are open or not manifold)
REAL_MESHES = [
    "freeform/armadillo.obj", "freeform/decimated-knight.off", "freeform/fertility.off",
    "mechanical/1002_tray_bottom.STL", "mechanical/3holes.off", "mechanical/angle_block.STL",
    "mechanical/fandisk.obj", "mechanical/featuretype.STL", "mechanical/idler_riser.STL",
    "mechanical/octagonal_pocket.stl", "mechanical/plate_holes.STL", "mechanical/rocker-arm.obj",
    "mechanical/round.stl", "mechanical/screwdriver.off",
]
_REAL_CACHE: dict = {}


def real_mesh(name):
    """(V, F) of a real mesh, normalised so its largest extent is 1."""
    if name not in _REAL_CACHE:
        import trimesh

        m = trimesh.load(os.path.join(REAL_DIR, name), force="mesh", process=True)
        m.merge_vertices()
        V = np.asarray(m.vertices, np.float64)
        F = np.asarray(m.faces, np.int64)
        V = (V - V.min(0)) / np.ptp(V, axis=0).max()
        _REAL_CACHE[name] = (V, F)
    return _REAL_CACHE[name]


def real(rng, s):
    """A real closed mesh of ../shared/data/mesh."""
    name = REAL_MESHES[int(rng.integers(0, len(REAL_MESHES)))]
    V, F = real_mesh(name)
    mesh = m3d.Mesh64(vert_properties=np.ascontiguousarray(V), tri_verts=np.ascontiguousarray(F, dtype=np.uint64))
    man = Manifold(mesh)
    return Part(man, "real", {"mesh": name})


def real_available() -> bool:
    return os.path.isdir(REAL_DIR)


FAMILIES = {
    "plate": plate,
    "tube": tube,
    "tray": tray,
    "bracket": bracket,
    "shaft": shaft,
    "pocket": pocket,
    "slot": slot,
    "gear": gear,
    "dome": dome,
    "cluster": cluster,
    "real": real,
}


def build(family: str, rng, s) -> Part:
    part = FAMILIES[family](rng, s)
    man = part.manifold
    if man.status() != m3d.Error.NoError or man.is_empty():
        raise RuntimeError(f"{family}: CSG failed ({man.status()})")
    return part
