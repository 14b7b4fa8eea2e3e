"""How a part is measured: the samplings of the robustness suite.

All functions take a triangle mesh in world coordinates (V float64 (n, 3),
F int (m, 3)) and a NumPy generator, and return points (k, 3).

* ``uniform``: area-uniform on the whole surface, isotropic Gaussian noise.
* ``scan``: terrestrial scanner stations around the part. Each casts rays on
  an (azimuth, elevation) grid whose elevation step is ``aniso`` times the
  azimuth step (dense along scan lines, sparse across); only the first hit
  of each ray is kept (real self-occlusion: the inside of bores and pockets,
  faces turned away). Noise is along the ray. One station (``single``)
  leaves the far side unseen.
* ``profile``: points only on parallel planes ``gap`` apart (a mobile
  mapper's or a line profiler's scan planes), ``step`` apart along each
  plane's section of the surface, with ``gap`` a few times ``step``.

Then ``outliers`` (mixed pixels: uniform in the bounding box grown by 10 %)
and ``occluders`` (spherical regions of the surface left unmeasured).
Ray casting is Embree's, through trimesh.
"""
from __future__ import annotations

import math

import numpy as np


def face_areas(V, F):
    a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    return 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)


def uniform(V, F, n, noise, rng):
    a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    area = face_areas(V, F)
    cdf = np.cumsum(area)
    cdf /= cdf[-1]
    fid = np.minimum(np.searchsorted(cdf, rng.random(n), side="right"), len(F) - 1)
    r1 = np.sqrt(rng.random(n))
    r2 = rng.random(n)
    p = (1 - r1)[:, None] * a[fid] + (r1 * (1 - r2))[:, None] * b[fid] + (r1 * r2)[:, None] * c[fid]
    if noise > 0:
        p = p + rng.normal(0.0, noise, p.shape)
    return p


def _intersector(V, F):
    import trimesh

    mesh = trimesh.Trimesh(vertices=V, faces=F, process=False)
    try:
        from trimesh.ray.ray_pyembree import RayMeshIntersector
    except Exception as e:  # pragma: no cover - the suite requires embreex
        raise RuntimeError("the robustness suite needs embreex (pip install embreex)") from e
    return RayMeshIntersector(mesh)


def _frame(fwd, rng, tilt_deg=20.0):
    """A scan head looking along fwd, its 'up' tilted at random from +z."""
    ax = rng.uniform(0, 2 * math.pi)
    tilt = math.radians(rng.uniform(-tilt_deg, tilt_deg))
    k = np.array([math.cos(ax), math.sin(ax), 0.0])
    z = np.array([0.0, 0.0, 1.0])
    up = z * math.cos(tilt) + np.cross(k, z) * math.sin(tilt) + k * np.dot(k, z) * (1 - math.cos(tilt))
    up = up - fwd * np.dot(up, fwd)
    if np.linalg.norm(up) < 1e-6:
        up = np.array([1.0, 0.0, 0.0]) - fwd * fwd[0]
    up /= np.linalg.norm(up)
    left = np.cross(up, fwd)
    return up, left


def _grid_dirs(fwd, up, left, half, daz, de, rng):
    az = np.arange(-half, half, daz) + rng.uniform(0, daz)
    el = np.arange(-half, half, de) + rng.uniform(0, de)
    A, E = np.meshgrid(az, el, indexing="ij")
    A, E = A.ravel(), E.ravel()
    d = (np.cos(E) * np.cos(A))[:, None] * fwd + (np.cos(E) * np.sin(A))[:, None] * left + np.sin(E)[:, None] * up
    return d


def scan(V, F, n, noise, rng, stations=6, aniso=3.0, max_rays=12_000_000):
    """First hits from `stations` scanner positions around the part."""
    ix = _intersector(V, F)
    lo, hi = V.min(0), V.max(0)
    centre = 0.5 * (lo + hi)
    radius = 0.5 * float(np.linalg.norm(hi - lo))
    per = max(1, n // stations)
    out = []
    phase = rng.uniform(0, 2 * math.pi)
    for k in range(stations):
        phi = phase + 2 * math.pi * (k + rng.uniform(-0.2, 0.2)) / stations
        elev = math.radians(rng.uniform(10, 45) if k % 2 == 0 or stations == 1 else rng.uniform(-25, 15))
        dist = radius * rng.uniform(1.8, 4.0)
        S = centre + dist * np.array([math.cos(elev) * math.cos(phi), math.cos(elev) * math.sin(phi), math.sin(elev)])
        fwd = (centre - S) / np.linalg.norm(centre - S)
        up, left = _frame(fwd, rng)
        half = math.asin(min(1.0, radius / dist)) * 1.05
        # calibrate: the hit fraction of a coarse grid
        d0 = (2 * half) / 120
        dirs = _grid_dirs(fwd, up, left, half, d0, d0, rng)
        hit = ix.intersects_any(np.repeat(S[None], len(dirs), 0), dirs)
        frac = max(1e-4, float(np.mean(hit)))
        cells = per / frac  # rays needed
        cells = min(cells, max_rays / stations)
        daz = math.sqrt((2 * half) ** 2 / (cells * aniso))
        de = aniso * daz
        dirs = _grid_dirs(fwd, up, left, half, daz, de, rng)
        loc, iray, _ = ix.intersects_location(np.repeat(S[None], len(dirs), 0), dirs, multiple_hits=False)
        if len(loc) == 0:
            continue
        if noise > 0:
            loc = loc + dirs[iray] * rng.normal(0.0, noise, len(loc))[:, None]
        out.append(loc)
    if not out:
        return np.zeros((0, 3))
    p = np.vstack(out)
    if len(p) > n:
        p = p[np.sort(rng.choice(len(p), n, replace=False))]
    return p


def profile(V, F, gap, step, noise, rng, normal):
    """Points on parallel planes `gap` apart (normal `normal`), `step` apart
    along each plane's section."""
    import trimesh

    mesh = trimesh.Trimesh(vertices=V, faces=F, process=False)
    normal = np.asarray(normal, float) / np.linalg.norm(normal)
    t = V @ normal
    t0 = t.min() + rng.uniform(0, gap)
    heights = np.arange(t0, t.max(), gap)
    lines, to_3d, _ = trimesh.intersections.mesh_multiplane(mesh, np.zeros(3), normal, heights)
    pts = []
    for seg2, T in zip(lines, to_3d):
        if len(seg2) == 0:
            continue
        seg2 = np.asarray(seg2, float)
        a2, b2 = seg2[:, 0], seg2[:, 1]
        L = np.linalg.norm(b2 - a2, axis=1)
        k = np.floor(L / step + rng.random(len(L))).astype(np.int64)
        if k.sum() == 0:
            continue
        sid = np.repeat(np.arange(len(L)), k)
        u = rng.random(len(sid))
        q2 = a2[sid] + (b2[sid] - a2[sid]) * u[:, None]
        q = np.column_stack([q2, np.zeros(len(q2)), np.ones(len(q2))]) @ np.asarray(T).T
        pts.append(q[:, :3])
    if not pts:
        return np.zeros((0, 3))
    p = np.vstack(pts)
    if noise > 0:
        p = p + rng.normal(0.0, noise, p.shape)
    return p


def outliers(p, V, frac, rng):
    """Replace nothing, add round(frac * len) points uniform in the bbox grown 10 %."""
    k = int(round(frac * len(p)))
    if k == 0:
        return p
    lo, hi = V.min(0), V.max(0)
    pad = 0.1 * (hi - lo)
    q = rng.uniform(lo - pad, hi + pad, (k, 3))
    return np.vstack([p, q])


def occluders(p, k, rng, rmin, rmax):
    """Drop the points inside k spheres centred on measured points."""
    if k == 0 or len(p) == 0:
        return p, []
    keep = np.ones(len(p), bool)
    spheres = []
    for _ in range(k):
        c = p[int(rng.integers(len(p)))]
        r = rng.uniform(rmin, rmax)
        keep &= np.sum((p - c) ** 2, axis=1) > r * r
        spheres.append((c.tolist(), r))
    return p[keep], spheres
