#!/usr/bin/python3
"""Stand-in casting for trying the Open3D peer before deflash-synth-casting exists.

A prism part (an extruded outline with through-holes and a boss on top), a parting line at mid-height
carrying a flash fin of varying protrusion, sensor noise, a few outliers and a random pose over the full
rotation range. Writes, into --out DIR:

  reference.ply  the part without flash, in its own frame (a point cloud, or with --mesh-reference a
                 triangle mesh; the mesh outline has no holes or boss, since those would need a mesher)
  scan.ply       the part with flash, noisy, with outliers, in the scan frame (p_scan = T * p_reference)
  truth.json     "T_reference_to_scan" (4x4, row-major), "flash_indices" (scan point indices of the fin),
                 "flash_height_mm" (each fin point's true height: its distance from the body wall), noise

Only numpy and Open3D (for writing). Deterministic for a given --seed.
"""
import argparse
import json
import os
import sys

import numpy as np
import open3d as o3d

HALF_HEIGHT_MM = 15.0  # the prism spans z in [-15, 15] mm; the parting plane is z = 0
FIN_THICKNESS_MM = 0.4
BOSS = (-20.0, 20.0, 10.0, 8.0)  # centre x, y, radius, height (mm) of a boss on the top face


def outline(shape):
    """Outer outline (counter-clockwise, mm) and through-holes (cx, cy, r) of the prism."""
    if shape == "box":
        return np.array([[-60, -40], [60, -40], [60, 40], [-60, 40]], float), [(30, 15, 8), (-35, -20, 5)]
    # An L with unequal arms: no rotational symmetry, so the pose is unique.
    return np.array([[-60, -40], [60, -40], [60, 0], [0, 0], [0, 40], [-60, 40]], float), []


def inside_polygon(xy, poly):
    """Even-odd test, vectorised over xy (n, 2)."""
    x, y = xy[:, 0], xy[:, 1]
    inside = np.zeros(len(xy), bool)
    for (x0, y0), (x1, y1) in zip(poly, np.roll(poly, -1, axis=0)):
        crosses = (y0 > y) != (y1 > y)
        with np.errstate(divide="ignore", invalid="ignore"):
            xc = x0 + (y - y0) * (x1 - x0) / (y1 - y0)
        inside ^= crosses & (x < xc)
    return inside


def sample_cap(rng, n, poly, holes, z, exclude_boss):
    lo, hi = poly.min(0), poly.max(0)
    out = np.empty((0, 2))
    while len(out) < n:
        xy = rng.uniform(lo, hi, size=(2 * n + 100, 2))
        keep = inside_polygon(xy, poly)
        for cx, cy, r in holes:
            keep &= np.hypot(xy[:, 0] - cx, xy[:, 1] - cy) > r
        if exclude_boss:
            keep &= np.hypot(xy[:, 0] - BOSS[0], xy[:, 1] - BOSS[1]) > BOSS[2]
        out = np.vstack([out, xy[keep]])
    return np.column_stack([out[:n], np.full(n, z)])


def cap_area(rng, poly, holes, exclude_boss):
    lo, hi = poly.min(0), poly.max(0)
    xy = rng.uniform(lo, hi, size=(200000, 2))
    keep = inside_polygon(xy, poly)
    for cx, cy, r in holes:
        keep &= np.hypot(xy[:, 0] - cx, xy[:, 1] - cy) > r
    if exclude_boss:
        keep &= np.hypot(xy[:, 0] - BOSS[0], xy[:, 1] - BOSS[1]) > BOSS[2]
    return keep.mean() * np.prod(hi - lo)


def fin_height_mm(s, perimeter):
    """Protrusion of the fin along the outline (arc length s, mm): 0.2 .. 1.5 mm, three bumps around."""
    return 0.2 + 1.3 * (0.5 + 0.5 * np.sin(2 * np.pi * 3 * s / perimeter))


def make_part(rng, n, shape, boss, with_fin):
    """n points on the part's surface, area-uniform; with_fin adds the fin. Returns points, fin mask, heights."""
    poly, holes = outline(shape)
    edges = np.roll(poly, -1, axis=0) - poly
    lengths = np.linalg.norm(edges, axis=1)
    perimeter = lengths.sum()
    starts = np.concatenate([[0], np.cumsum(lengths)[:-1]])
    mean_fin = 0.2 + 1.3 * 0.5

    # (name, area mm^2) of each surface piece
    pieces = [("top", cap_area(rng, poly, holes, boss)), ("bottom", cap_area(rng, poly, holes, False)),
              ("walls", perimeter * 2 * HALF_HEIGHT_MM)]
    pieces += [("hole%d" % i, 2 * np.pi * h[2] * 2 * HALF_HEIGHT_MM) for i, h in enumerate(holes)]
    if boss:
        pieces += [("boss_wall", 2 * np.pi * BOSS[2] * BOSS[3]), ("boss_top", np.pi * BOSS[2] ** 2)]
    if with_fin:
        pieces += [("fin_faces", 2 * perimeter * mean_fin), ("fin_edge", perimeter * FIN_THICKNESS_MM)]
    areas = np.array([a for _, a in pieces])
    counts = np.floor(n * areas / areas.sum()).astype(int)
    counts[0] += n - counts.sum()

    pts, fin, height = [], [], []
    for (name, _), m in zip(pieces, counts):
        if name in ("top", "bottom"):
            z = HALF_HEIGHT_MM if name == "top" else -HALF_HEIGHT_MM
            p = sample_cap(rng, m, poly, holes, z, boss and name == "top")
        elif name == "walls" or name.startswith("fin"):
            s = rng.uniform(0, perimeter, m)
            e = np.searchsorted(starts, s, side="right") - 1
            along = (s - starts[e])[:, None] * edges[e] / lengths[e][:, None]
            normal = np.column_stack([edges[e][:, 1], -edges[e][:, 0]]) / lengths[e][:, None]  # outward (CCW)
            base = poly[e] + along
            h = fin_height_mm(s, perimeter)
            if name == "walls":
                z = rng.uniform(-HALF_HEIGHT_MM, HALF_HEIGHT_MM, m)
                if with_fin:  # the fin's root covers this band of the wall
                    z = np.where(np.abs(z) < FIN_THICKNESS_MM / 2,
                                 np.sign(z + 1e-12) * (FIN_THICKNESS_MM / 2 + 1e-3), z)
                p = np.column_stack([base, z])
            elif name == "fin_faces":
                d = rng.uniform(0, 1, m) * h
                z = np.where(rng.uniform(size=m) < 0.5, -1, 1) * FIN_THICKNESS_MM / 2
                p = np.column_stack([base + d[:, None] * normal, z])
                fin.append(np.arange(len(p)) + sum(len(q) for q in pts)); height.append(d)
            else:
                z = rng.uniform(-FIN_THICKNESS_MM / 2, FIN_THICKNESS_MM / 2, m)
                p = np.column_stack([base + h[:, None] * normal, z])
                fin.append(np.arange(len(p)) + sum(len(q) for q in pts)); height.append(h)
        elif name.startswith("hole"):
            cx, cy, r = holes[int(name[4:])]
            a = rng.uniform(0, 2 * np.pi, m)
            p = np.column_stack([cx + r * np.cos(a), cy + r * np.sin(a),
                                 rng.uniform(-HALF_HEIGHT_MM, HALF_HEIGHT_MM, m)])
        elif name == "boss_wall":
            a = rng.uniform(0, 2 * np.pi, m)
            p = np.column_stack([BOSS[0] + BOSS[2] * np.cos(a), BOSS[1] + BOSS[2] * np.sin(a),
                                 HALF_HEIGHT_MM + rng.uniform(0, BOSS[3], m)])
        else:  # boss_top
            a = rng.uniform(0, 2 * np.pi, m)
            r = BOSS[2] * np.sqrt(rng.uniform(size=m))
            p = np.column_stack([BOSS[0] + r * np.cos(a), BOSS[1] + r * np.sin(a),
                                 np.full(m, HALF_HEIGHT_MM + BOSS[3])])
        pts.append(p)
    pts = np.vstack(pts)
    mask = np.zeros(len(pts), bool)
    heights = np.zeros(len(pts))
    if fin:
        idx = np.concatenate(fin)
        mask[idx] = True
        heights[idx] = np.concatenate(height)
    return pts, mask, heights


def prism_mesh(shape):
    """Closed, outward-wound triangle mesh of the hole-free prism (for --mesh-reference)."""
    poly, _ = outline(shape)
    k = len(poly)
    v = np.vstack([np.column_stack([poly, np.full(k, -HALF_HEIGHT_MM)]),
                   np.column_stack([poly, np.full(k, HALF_HEIGHT_MM)])])
    # Caps by ear clipping of the (simple) outline.
    idx, caps = list(range(k)), []
    while len(idx) > 3:
        for j in range(len(idx)):
            a, b, c = idx[j - 1], idx[j], idx[(j + 1) % len(idx)]
            ab, ac = poly[b] - poly[a], poly[c] - poly[a]
            if ab[0] * ac[1] - ab[1] * ac[0] <= 0:
                continue  # reflex corner
            others = [q for q in idx if q not in (a, b, c)]
            if len(others) and inside_polygon(poly[others], poly[[a, b, c]]).any():
                continue
            caps.append((a, b, c)); idx.pop(j); break
    caps.append(tuple(idx))
    tris = [(a + k, b + k, c + k) for a, b, c in caps]  # top: counter-clockwise seen from +z
    tris += [(c, b, a) for a, b, c in caps]                   # bottom: reversed
    for i in range(k):
        j = (i + 1) % k
        tris += [(i, j, j + k), (i, j + k, i + k)]
    mesh = o3d.geometry.TriangleMesh(o3d.utility.Vector3dVector(v), o3d.utility.Vector3iVector(np.array(tris)))
    mesh.compute_triangle_normals()
    return mesh


def random_pose(rng):
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    w, x, y, z = q
    R = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                  [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                  [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = rng.uniform(-100, 100, 3)
    return T


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", required=True)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--scan-points", type=int, default=600000)
    ap.add_argument("--reference-points", type=int, default=200000)
    ap.add_argument("--shape", choices=["box", "ell"], default="box")
    ap.add_argument("--mesh-reference", action="store_true",
                    help="write the reference as a triangle mesh (hole-free prism, no boss)")
    ap.add_argument("--noise-mm", type=float, default=0.02)
    ap.add_argument("--outlier-fraction", type=float, default=0.001)
    a = ap.parse_args()

    rng = np.random.default_rng(a.seed)
    os.makedirs(a.out, exist_ok=True)
    boss = not a.mesh_reference
    ref, _, _ = make_part(rng, a.reference_points, a.shape, boss, with_fin=False)
    n_out = int(round(a.outlier_fraction * a.scan_points))
    scan, fin, height = make_part(rng, a.scan_points - n_out, a.shape, boss, with_fin=True)
    scan += rng.normal(scale=a.noise_mm, size=scan.shape)
    lo, hi = scan.min(0) - 5, scan.max(0) + 5
    scan = np.vstack([scan, rng.uniform(lo, hi, size=(n_out, 3))])
    fin = np.concatenate([fin, np.zeros(n_out, bool)])
    height = np.concatenate([height, np.zeros(n_out)])
    order = rng.permutation(len(scan))  # scanners do not list points by surface piece
    scan, fin, height = scan[order], fin[order], height[order]

    T = random_pose(rng)
    scan = scan @ T[:3, :3].T + T[:3, 3]

    if a.mesh_reference:
        o3d.io.write_triangle_mesh(os.path.join(a.out, "reference.ply"), prism_mesh(a.shape), write_ascii=False)
    else:
        o3d.io.write_point_cloud(os.path.join(a.out, "reference.ply"),
                                 o3d.geometry.PointCloud(o3d.utility.Vector3dVector(ref)))
    o3d.io.write_point_cloud(os.path.join(a.out, "scan.ply"),
                             o3d.geometry.PointCloud(o3d.utility.Vector3dVector(scan)))
    idx = np.flatnonzero(fin)
    with open(os.path.join(a.out, "truth.json"), "w") as f:
        json.dump({"T_reference_to_scan": T.tolist(), "flash_indices": idx.tolist(),
                   "flash_height_mm": np.round(height[idx], 5).tolist(), "noise_mm": a.noise_mm,
                   "scan_points": len(scan), "reference_points": a.reference_points}, f)
    print("wrote %s: scan %d points (%d flash), reference %s" %
          (a.out, len(scan), len(idx), "mesh" if a.mesh_reference else "%d points" % len(ref)), file=sys.stderr)


if __name__ == "__main__":
    main()
