#!/usr/bin/python3
"""The deflash pipeline's steps written plainly with Open3D 0.16 (+ numpy, scipy, cv2): the benchmark peer.

  /usr/bin/python3 open3d_peer.py --reference REF --scan SCAN [--out JSON] [--truth truth.json]

Steps, timed like `deflash run` (report.json "timings_ms"):
  load          read both files; prepare the reference once per part (as deflash's load_reference does):
                mesh -> uniform samples, outward normals, coarse voxel grid + FPFH, the KNN index / raycasting
                scene used for distances
  registration  scan: voxel grid, normals, FPFH; RANSAC on feature matches (edge-length 0.9 and distance
                checkers); point-to-plane ICP at the coarse, then the fine voxel size
  segmentation  per scan point: signed distance to the aligned reference surface (LS plane through its 6
                nearest reference points, or exact for a mesh); flash = distance > tolerance; statistical
                outlier removal; DBSCAN regions
  heights       height statistics overall and per region
  contour       body projected along the reference's +Z, rasterised, closed, Canny, outer contour, lifted
                to 3D at the flash root
  fit           fitting / verification sets; periodic cubic B-spline (scipy splprep, per=1, s=0)
  validation    closest point on the curve for each verification point (coarse sampling + Newton)

Prints a JSON object (also written to --out): timings_ms, transform_reference_to_scan (4x4 row-major),
fitness, inlier_rmse_mm, flash_points, heights, path validation, parameters and, with --truth, the errors
against the ground truth. Exit status 0 on success, 1 on a failed run (e.g. registration below the gate,
or the truth check failing with --require-truth), 2 on bad arguments or unreadable input.
"""
import argparse
import json
import math
import os
import sys
import time

import numpy as np
import open3d as o3d

reg = o3d.pipelines.registration


class Clock:
    """Wall and process-CPU milliseconds per stage: the CPU figure shows the work when the host is shared."""

    def __init__(self):
        self.wall, self.cpu, self.detail = {}, {}, {}
        self._t = None

    def start(self):
        self._t = (time.perf_counter(), time.process_time())

    def stop(self, name):
        w, c = self._t
        self.wall[name] = (time.perf_counter() - w) * 1e3
        self.cpu[name] = (time.process_time() - c) * 1e3
        self.start()

    def lap(self, name, since):
        """Sub-step wall time (detail), since a perf_counter() value; returns now."""
        now = time.perf_counter()
        self.detail[name] = (now - since) * 1e3
        return now


class RunError(Exception):
    """A run that cannot produce a path (bad input, registration below the gate, no contour)."""


# ------------------------------------------------------------------------------------------------ load
def read_reference(path, mesh_samples):
    """Returns (points PointCloud with outward normals or None, mesh or None)."""
    ext = os.path.splitext(path)[1].lower()
    if ext not in (".ply", ".pcd", ".stl"):
        raise RunError("reference %s: unsupported extension %r (want .ply, .pcd or .stl)" % (path, ext))
    if not os.path.isfile(path):
        raise RunError("reference %s: no such file" % path)
    mesh = None
    if ext in (".stl", ".ply"):
        m = o3d.io.read_triangle_mesh(path)
        if len(m.triangles) > 0:
            mesh = m
    if mesh is not None:
        mesh.compute_triangle_normals()
        # Open3D's sampler takes outward normals from the triangles (winding) when asked to.
        pcd = mesh.sample_points_uniformly(number_of_points=mesh_samples, use_triangle_normal=True)
        return pcd, mesh
    pcd = o3d.io.read_point_cloud(path)
    if len(pcd.points) == 0:
        raise RunError("reference %s: no points" % path)
    return pcd, None


def read_scan(path):
    ext = os.path.splitext(path)[1].lower()
    if ext not in (".ply", ".pcd"):
        raise RunError("scan %s: unsupported extension %r (want .ply or .pcd)" % (path, ext))
    if not os.path.isfile(path):
        raise RunError("scan %s: no such file" % path)
    pcd = o3d.io.read_point_cloud(path)
    if len(pcd.points) < 100:
        raise RunError("scan %s: %d points, too few for a part" % (path, len(pcd.points)))
    return pcd


def orient_outward(pcd):
    """Normals pointing away from the centroid. Open3D's consistent orientation
    (orient_normals_consistent_tangent_plane) builds a Delaunay graph of the whole cloud with Qhull: 17 s for
    16k points here and a Qhull error on coplanar faces, so a plain Open3D user falls back to this, which
    is outward on the outer walls (where the flash is) and may be inward in holes and re-entrant corners."""
    pcd.orient_normals_towards_camera_location(pcd.get_center())
    pcd.normals = o3d.utility.Vector3dVector(-np.asarray(pcd.normals))


def features(pcd_down, voxel_mm, args):
    pcd_down.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=args.normal_radius_voxels * voxel_mm,
                                                                   max_nn=30))
    return reg.compute_fpfh_feature(pcd_down, o3d.geometry.KDTreeSearchParamHybrid(
        radius=args.feature_radius_voxels * voxel_mm, max_nn=100))


# ----------------------------------------------------------------------------------------- registration
def register(ref_coarse, ref_fpfh, ref_fine, scan, args, voxels, clock):
    coarse, fine = voxels
    t = time.perf_counter()
    scan_coarse = scan.voxel_down_sample(coarse)
    scan_fpfh = features(scan_coarse, coarse, args)
    t = clock.lap("registration.scan_features", t)
    distance = args.ransac_distance_voxels * coarse
    o3d.utility.random.seed(args.seed)
    ransac = reg.registration_ransac_based_on_feature_matching(
        ref_coarse, scan_coarse, ref_fpfh, scan_fpfh, True, distance,
        reg.TransformationEstimationPointToPoint(False), 3,
        [reg.CorrespondenceCheckerBasedOnEdgeLength(0.9), reg.CorrespondenceCheckerBasedOnDistance(distance)],
        reg.RANSACConvergenceCriteria(args.ransac_iterations, args.ransac_confidence))
    T = ransac.transformation
    t = clock.lap("registration.ransac", t)
    criteria = reg.ICPConvergenceCriteria(relative_fitness=1e-7, relative_rmse=1e-7,
                                          max_iteration=args.icp_iterations)
    # Point-to-plane ICP needs target (scan) normals; the coarse ones were estimated for the features.
    icp1 = reg.registration_icp(ref_coarse, scan_coarse, 2.0 * coarse, T,
                                reg.TransformationEstimationPointToPlane(), criteria)
    t = clock.lap("registration.icp_coarse", t)
    scan_fine = scan.voxel_down_sample(fine)
    scan_fine.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=args.normal_radius_voxels * fine,
                                                                    max_nn=30))
    t = clock.lap("registration.scan_fine_normals", t)
    icp2 = reg.registration_icp(ref_fine, scan_fine, args.icp_distance_voxels * fine, icp1.transformation,
                                reg.TransformationEstimationPointToPlane(), criteria)
    t = clock.lap("registration.icp_fine", t)
    # ICP's fitness is the share of *reference* points matched: it is ~0.6 for a correct pose on a scan that
    # sees only the top and the sides, and 0.67 for a mirrored half-overlap of an L-shaped prism. The share
    # of *scan* points within reach of the reference tells a wrong pose apart (flash and specks are a few %).
    scan_side = reg.evaluate_registration(scan_fine, ref_fine, args.icp_distance_voxels * fine,
                                          np.linalg.inv(icp2.transformation))
    clock.lap("registration.scan_fitness", t)
    return {"scan_fitness": scan_side.fitness, "ransac": ransac, "icp_coarse": icp1, "icp": icp2, "scan_coarse_points": len(scan_coarse.points),
            "scan_fine_points": len(scan_fine.points)}


# ----------------------------------------------------------------------------------------- segmentation
def signed_distances_points(ref_pts_scan, ref_normals_scan, nns, scan_pts, k, knn_mode, ref_pcd_scan):
    """Signed distance (outward +) of each scan point to the LS plane through its k nearest reference points."""
    if knn_mode == "tensor":
        idx, _ = nns.knn_search(o3d.core.Tensor(scan_pts), k)
        idx = idx.numpy().astype(np.int64)
    else:  # the per-point loop of the classic API, as many Open3D scripts do it
        tree = o3d.geometry.KDTreeFlann(ref_pcd_scan)
        idx = np.empty((len(scan_pts), k), np.int64)
        for i, q in enumerate(scan_pts):
            _, nb, _ = tree.search_knn_vector_3d(q, k)
            idx[i] = nb
    nb = ref_pts_scan[idx]                                   # (n, k, 3)
    centroid = nb.mean(axis=1)
    d = nb - centroid[:, None, :]
    cov = np.einsum("nki,nkj->nij", d, d)
    _, vec = np.linalg.eigh(cov)
    normal = vec[:, :, 0]                                    # smallest eigenvalue
    flip = np.einsum("ij,ij->i", normal, ref_normals_scan[idx[:, 0]]) < 0
    normal[flip] *= -1
    return np.einsum("ij,ij->i", scan_pts - centroid, normal)


def segment(dist, scan_pts, args, clock, t):
    candidates = np.flatnonzero(dist > args.tolerance_mm)
    flash = np.empty(0, np.int64)
    labels = np.empty(0, np.int64)
    if len(candidates) > 0:
        cand = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(scan_pts[candidates]))
        if len(candidates) > args.sor_neighbors:
            _, keep = cand.remove_statistical_outlier(nb_neighbors=args.sor_neighbors, std_ratio=args.sor_std_ratio)
            keep = np.asarray(keep, np.int64)
        else:
            keep = np.arange(len(candidates))
        t = clock.lap("segmentation.outlier_removal", t)
        flash = candidates[keep]
        if len(flash) > 0:
            fl = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(scan_pts[flash]))
            labels = np.asarray(fl.cluster_dbscan(eps=args.cluster_eps_mm, min_points=args.cluster_min_points))
            clock.lap("segmentation.clustering", t)
    body = np.flatnonzero(np.abs(dist) <= args.tolerance_mm)
    return candidates, flash, labels, body


def stats(h):
    if len(h) == 0:
        return {"count": 0, "mean": 0.0, "std": 0.0, "max": 0.0, "p95": 0.0}
    return {"count": int(len(h)), "mean": float(h.mean()), "std": float(h.std()), "max": float(h.max()),
            "p95": float(np.percentile(h, 95))}


# --------------------------------------------------------------------------------------------- contour
def contour(scan_pts, body, flash, T, args, spacing_mm):
    import cv2
    from scipy.spatial import cKDTree
    R, t = T[:3, :3], T[:3, 3]
    # The reference's +Z, X, Y in the scan frame: project along the part's axis however it lies.
    u, v, axis = R[:, 0], R[:, 1], R[:, 2]
    rel = scan_pts[body] - t
    xy = np.column_stack([rel @ u, rel @ v])
    px = args.pixel_mm
    # Closing must bridge the gaps between projected points: at least 3 point spacings.
    close_mm = max(args.close_mm, 3.0 * spacing_mm)
    pad = 4 + int(math.ceil(close_mm / px))
    lo = xy.min(0)
    ij = np.floor((xy - lo) / px).astype(np.int64) + pad
    w, h = ij.max(0) + pad + 1
    if w * h > 60e6:
        raise RunError("contour: raster %dx%d px at %.3f mm/px is too large" % (w, h, px))
    img = np.zeros((h, w), np.uint8)
    img[ij[:, 1], ij[:, 0]] = 255
    r = int(math.ceil(close_mm / px))
    img = cv2.morphologyEx(img, cv2.MORPH_CLOSE, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1)))
    edges = cv2.Canny(img, 50, 150)
    found = cv2.findContours(edges, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    contours = found[0] if len(found) == 2 else found[1]
    if not contours:
        raise RunError("contour: no outer contour found in the body's projection")
    c = max(contours, key=lambda q: abs(cv2.contourArea(q))).reshape(-1, 2).astype(np.float64)
    if len(c) < 20:
        raise RunError("contour: outer contour has only %d pixels" % len(c))
    c2 = lo + (c - pad + 0.5) * px
    # Lift to 3D at the flash root: the axial coordinate of the nearest flash point on the parting plane
    # (Open3D's RANSAC plane through the flash; its inliers are the fin, not flash-like specks elsewhere),
    # and on that plane where no fin point is near.
    z = np.full(len(c2), float(np.median(rel @ axis)))
    if len(flash) >= 3:
        fpcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(scan_pts[flash]))
        (na, nb, nc, nd), inliers = fpcd.segment_plane(distance_threshold=args.parting_plane_mm, ransac_n=3,
                                                       num_iterations=1000)
        n = np.array([na, nb, nc])
        frel = scan_pts[flash[np.asarray(inliers, np.int64)]] - t
        fz = frel @ axis
        if abs(n @ axis) > 0.5:
            z = -((n @ t + nd) + c2 @ np.array([n @ u, n @ v])) / (n @ axis)
        else:
            z[:] = np.median(fz)
        dd, nn = cKDTree(np.column_stack([frel @ u, frel @ v])).query(c2, k=1,
                                                                   distance_upper_bound=args.root_search_mm)
        hit = np.isfinite(dd)
        z[hit] = fz[nn[hit]]
        # The root's axial coordinate jumps by the fin thickness and noise from pixel to pixel: smooth it
        # along the closed contour over the root search length.
        from scipy.ndimage import uniform_filter1d
        z = uniform_filter1d(z, size=max(1, int(round(args.root_search_mm / px))), mode="wrap")
    pts3 = t + np.outer(c2[:, 0], u) + np.outer(c2[:, 1], v) + np.outer(z, axis)
    return pts3, (w, h), close_mm


def fit_and_validate(pts3, args, clock):
    from scipy import interpolate
    from scipy.spatial import cKDTree
    seg = np.linalg.norm(np.diff(np.vstack([pts3, pts3[:1]]), axis=0), axis=1)
    arc = np.concatenate([[0], np.cumsum(seg)])
    perimeter = arc[-1]
    n_fit = max(8, int(round(perimeter / args.fit_spacing_mm)))
    fit_idx = np.unique(np.searchsorted(arc[:-1], np.linspace(0, perimeter, n_fit, endpoint=False)))
    fit_idx = fit_idx[fit_idx < len(pts3)]
    # Verification: the contour point halfway (in index) between consecutive fitting points.
    nxt = np.append(fit_idx[1:], fit_idx[0] + len(pts3))
    ver_idx = ((fit_idx + nxt) // 2) % len(pts3)
    ver_idx = np.setdiff1d(ver_idx, fit_idx)
    Q = pts3[fit_idx]
    Qc = np.vstack([Q, Q[:1]])  # per=1: last point closes the curve and is otherwise ignored
    chord = np.linalg.norm(np.diff(Qc, axis=0), axis=1)
    ubar = np.concatenate([[0], np.cumsum(chord)]) / chord.sum()
    tck, _ = interpolate.splprep(Qc.T, u=ubar, s=0, k=3, per=1)
    clock.stop("fit")

    V = pts3[ver_idx]
    us = np.linspace(0, 1, 20 * len(Q), endpoint=False)
    samples = np.array(interpolate.splev(us, tck)).T
    _, j = cKDTree(samples).query(V)
    u = us[j]
    for _ in range(8):  # Newton on f(u) = (C(u) - V) . C'(u)
        C = np.array(interpolate.splev(u, tck)).T
        d1 = np.array(interpolate.splev(u, tck, der=1)).T
        d2 = np.array(interpolate.splev(u, tck, der=2)).T
        r = C - V
        f = np.einsum("ij,ij->i", r, d1)
        fp = np.einsum("ij,ij->i", d1, d1) + np.einsum("ij,ij->i", r, d2)
        step = np.where(fp > 0, f / np.where(fp > 0, fp, 1), 0)
        step = np.clip(step, -1.0 / len(Q), 1.0 / len(Q))
        u = np.mod(u - step, 1.0)
    e = np.linalg.norm(np.array(interpolate.splev(u, tck)).T - V, axis=1)
    clock.stop("validation")
    return {"fitting_points": int(len(Q)), "verification_points": int(len(V)), "perimeter_mm": float(perimeter),
            "control_points": int(len(tck[1][0])), "e_avg_mm": float(e.mean()),
            "e_rms_mm": float(np.sqrt((e ** 2).mean())), "e_max_mm": float(e.max())}


# ----------------------------------------------------------------------------------------------- truth
def find_transform(obj, keys):
    """The 4x4 reference-to-scan transform in a truth file, under any of `keys` at any depth (row-major
    nested lists, a flat list of 16, or {"rotation": 3x3, "translation": 3})."""
    def as_matrix(v):
        a = None
        if isinstance(v, dict):
            R = v.get("rotation", v.get("R"))
            t = v.get("translation", v.get("t"))
            if R is not None and t is not None:
                a = np.eye(4)
                a[:3, :3] = np.asarray(R, float).reshape(3, 3)
                a[:3, 3] = np.asarray(t, float).reshape(3)
            else:
                for key in ("matrix", "T", "transform"):
                    if key in v:
                        return as_matrix(v[key])
        elif isinstance(v, list):
            arr = np.asarray(v, float)
            if arr.size == 16:
                a = arr.reshape(4, 4)
        return a

    stack = [obj]
    while stack:
        o = stack.pop()
        if isinstance(o, dict):
            for k in keys:
                if k in o:
                    m = as_matrix(o[k])
                    if m is not None:
                        return m, k
            stack.extend(v for v in o.values() if isinstance(v, (dict, list)))
        elif isinstance(o, list):
            stack.extend(v for v in o if isinstance(v, dict))
    return None, None


def truth_check(truth, path, keys, T):
    T_true, key = find_transform(truth, keys)
    if T_true is None:
        raise RunError("truth %s: none of the keys %s holds a 4x4 transform" % (path, ",".join(keys)))
    dR = T_true[:3, :3].T @ T[:3, :3]
    rot_deg = math.degrees(math.acos(max(-1.0, min(1.0, (np.trace(dR) - 1) / 2))))
    out = {"key": key, "rotation_error_deg": rot_deg,
           "translation_error_mm": float(np.linalg.norm(T_true[:3, 3] - T[:3, 3]))}
    return out


def read_ply_vertices(path):
    """The vertex properties of a PLY file (ascii or binary little-endian, scalar properties only) as a dict
    of numpy arrays: Open3D's reader drops properties it does not know, like the generator's labels."""
    types = {"char": "i1", "uchar": "u1", "short": "<i2", "ushort": "<u2", "int": "<i4", "uint": "<u4",
             "float": "<f4", "double": "<f8", "int8": "i1", "uint8": "u1", "int16": "<i2", "uint16": "<u2",
             "int32": "<i4", "uint32": "<u4", "float32": "<f4", "float64": "<f8"}
    with open(path, "rb") as f:
        fmt, n, props, element = None, 0, [], None
        while True:
            line = f.readline()
            if not line:
                raise RunError("%s: PLY header has no end_header" % path)
            words = line.decode("ascii", "replace").split()
            if not words:
                continue
            if words[0] == "format":
                fmt = words[1]
            elif words[0] == "element":
                element = words[1]
                if element == "vertex":
                    n = int(words[2])
            elif words[0] == "property" and element == "vertex":
                if words[1] == "list":
                    raise RunError("%s: list property on vertices is not supported" % path)
                props.append((words[2], types[words[1]]))
            elif words[0] == "end_header":
                break
        if fmt == "binary_little_endian":
            data = np.frombuffer(f.read(n * np.dtype(props).itemsize), dtype=np.dtype(props), count=n)
        elif fmt == "ascii":
            data = np.loadtxt(f, max_rows=n, ndmin=2)
            return {name: data[:, i] for i, (name, _) in enumerate(props)}
        else:
            raise RunError("%s: PLY format %s is not supported" % (path, fmt))
    return {name: np.asarray(data[name]) for name, _ in props}


def flash_labels(truth, truth_path):
    """(true flash indices, their true heights mm or None) from the truth: "flash_indices" (+
    "flash_height_mm") in the JSON, or the generator's per-scan-point truth PLY (files.truth_points, with
    float properties flash and height_mm). None when the truth has neither."""
    if "flash_indices" in truth:
        idx = np.asarray(truth["flash_indices"], np.int64)
        h = truth.get("flash_height_mm")
        return idx, (np.asarray(h, float) if h is not None and len(h) == len(idx) else None)
    name = truth.get("files", {}).get("truth_points")
    if not name:
        return None
    v = read_ply_vertices(os.path.join(os.path.dirname(os.path.abspath(truth_path)), name))
    if "flash" not in v:
        return None
    idx = np.flatnonzero(v["flash"] != 0)
    return idx, (v["height_mm"][idx].astype(float) if "height_mm" in v else None)


def flash_check(truth, truth_path, dist, flash, tolerance_mm):
    """Precision / recall / height error of the flash, if the truth labels the scan's points."""
    labels = flash_labels(truth, truth_path)
    if labels is None:
        return {}
    true_idx, h = labels
    if len(true_idx) and (true_idx.min() < 0 or true_idx.max() >= len(dist)):
        raise RunError("truth %s: flash indices outside the scan's %d points" % (truth_path, len(dist)))
    # As the goal: recall against the true flash points higher than the tolerance.
    relevant = true_idx[h > tolerance_mm] if h is not None else true_idx
    found = np.zeros(len(dist), bool)
    found[flash] = True
    is_true = np.zeros(len(dist), bool)
    is_true[true_idx] = True
    out = {"flash_true_points": int(len(true_idx)),
           "flash_precision": float(is_true[flash].mean()) if len(flash) else 0.0,
           "flash_recall": float(found[relevant].mean()) if len(relevant) else 1.0}
    if h is not None and found[true_idx].any():
        m = found[true_idx]
        out["flash_height_mae_mm"] = float(np.abs(dist[true_idx[m]] - h[m]).mean())
    return out


def contour_check(truth, pts3):
    """Mean / max distance of the lifted contour to the true one (truth contour.points, scan frame)."""
    pts = truth.get("contour", {}).get("points")
    if not pts:
        return {}
    from scipy.spatial import cKDTree
    d, _ = cKDTree(np.asarray(pts, float)).query(pts3)
    return {"contour_mean_error_mm": float(d.mean()), "contour_max_error_mm": float(d.max())}


# ------------------------------------------------------------------------------------------------ main
def parse_args(argv):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--reference", required=True, help="reference model: .ply/.pcd points, or .ply/.stl mesh")
    ap.add_argument("--scan", required=True, help="scan: .ply or .pcd")
    ap.add_argument("--out", help="also write the JSON result to this file")
    ap.add_argument("--truth", help="ground-truth JSON to check the registration (and flash, if listed) against")
    ap.add_argument("--truth-key", action="append", default=None,
                    help="key of the 4x4 reference-to-scan transform in --truth (repeatable; default: "
                         "T_reference_to_scan, transform_reference_to_scan, T_ref_to_scan, pose, transform)")
    ap.add_argument("--require-truth", action="store_true",
                    help="exit 1 unless rotation error < --max-rotation-deg and translation < --max-translation-mm")
    ap.add_argument("--max-rotation-deg", type=float, default=0.05)
    ap.add_argument("--max-translation-mm", type=float, default=0.05)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--mesh-samples", type=int, default=200000, help="points sampled on a mesh reference")
    ap.add_argument("--coarse-voxel-diagonal", type=float, default=0.01,
                    help="coarse voxel = this x reference bounding-box diagonal (0.01: 1.47 mm for 120x80x30)")
    ap.add_argument("--fine-voxel-diagonal", type=float, default=0.01 / 3,
                    help="fine voxel = this x diagonal (0.0033: 0.49 mm for 120x80x30)")
    ap.add_argument("--normal-radius-voxels", type=float, default=2.0)
    ap.add_argument("--feature-radius-voxels", type=float, default=5.0)
    ap.add_argument("--ransac-distance-voxels", type=float, default=1.5)
    ap.add_argument("--ransac-iterations", type=int, default=100000)
    ap.add_argument("--ransac-confidence", type=float, default=0.999)
    ap.add_argument("--icp-distance-voxels", type=float, default=2.0, help="fine ICP correspondence distance")
    ap.add_argument("--icp-iterations", type=int, default=30)
    ap.add_argument("--min-fitness", type=float, default=0.3,
                    help="registration gate: fine ICP fitness (share of reference points matched)")
    ap.add_argument("--min-scan-fitness", type=float, default=0.85,
                    help="registration gate: share of scan points within the ICP distance of the reference")
    ap.add_argument("--max-rmse-mm", type=float, default=None,
                    help="registration gate: fine ICP inlier RMSE (Open3D's, point-to-point, so it includes "
                         "the point spacing; default: the fine voxel size)")
    ap.add_argument("--normal-k", type=int, default=20, help="neighbours for the reference's normals")
    ap.add_argument("--plane-k", type=int, default=6, help="reference points per local LS plane")
    ap.add_argument("--knn", choices=["tensor", "flann"], default="tensor",
                    help="tensor: batched o3d.core.nns search; flann: KDTreeFlann.search_knn_vector_3d per point")
    ap.add_argument("--tolerance-mm", type=float, default=0.1)
    ap.add_argument("--sor-neighbors", type=int, default=20)
    ap.add_argument("--sor-std-ratio", type=float, default=2.0)
    ap.add_argument("--cluster-eps-mm", type=float, default=1.0)
    ap.add_argument("--cluster-min-points", type=int, default=10)
    ap.add_argument("--pixel-mm", type=float, default=0.1)
    ap.add_argument("--close-mm", type=float, default=0.5,
                    help="minimum morphological closing radius (at least 3 scan point spacings are used)")
    ap.add_argument("--parting-plane-mm", type=float, default=1.0,
                    help="inlier distance of the parting plane (RANSAC plane through the flash)")
    ap.add_argument("--root-search-mm", type=float, default=2.0, help="flash-root search radius for lifting")
    ap.add_argument("--fit-spacing-mm", type=float, default=2.0, help="contour arc length between fitting points")
    a = ap.parse_args(argv)
    for name in ("mesh_samples", "ransac_iterations", "icp_iterations", "plane_k", "sor_neighbors", "normal_k"):
        if getattr(a, name) <= 0:
            ap.error("--%s must be > 0 (got %r)" % (name.replace("_", "-"), getattr(a, name)))
    for name in ("coarse_voxel_diagonal", "fine_voxel_diagonal", "tolerance_mm", "pixel_mm", "fit_spacing_mm",
                 "cluster_eps_mm"):
        if not getattr(a, name) > 0:
            ap.error("--%s must be > 0 (got %r)" % (name.replace("_", "-"), getattr(a, name)))
    if a.plane_k < 3:
        ap.error("--plane-k must be >= 3 (got %d)" % a.plane_k)
    a.truth_key = a.truth_key or ["T_reference_to_scan", "transform_reference_to_scan", "T_ref_to_scan",
                                  "pose", "transform"]
    return a


def run(a):
    result = {"schema": "deflash.open3d_peer/1", "open3d": o3d.__version__, "cpus": os.cpu_count()}
    clock = Clock()
    start = (time.perf_counter(), time.process_time())
    clock.start()

    def finish():
        clock.wall["total"] = (time.perf_counter() - start[0]) * 1e3
        clock.cpu["total"] = (time.process_time() - start[1]) * 1e3
        result["timings_ms"] = clock.wall
        result["cpu_ms"] = clock.cpu
        result["detail_ms"] = clock.detail
        return result

    # load: read both, then prepare the reference (once per part, as deflash's load_reference does)
    t = time.perf_counter()
    ref, mesh = read_reference(a.reference, a.mesh_samples)
    scan = read_scan(a.scan)
    t = clock.lap("load.read", t)
    ref_pts = np.asarray(ref.points)
    diag = float(np.linalg.norm(ref_pts.max(0) - ref_pts.min(0)))
    if not diag > 0:
        raise RunError("reference %s: degenerate (bounding-box diagonal 0 mm)" % a.reference)
    coarse, fine = a.coarse_voxel_diagonal * diag, a.fine_voxel_diagonal * diag
    if mesh is None and not ref.has_normals():
        ref.estimate_normals(o3d.geometry.KDTreeSearchParamKNN(a.normal_k))
        orient_outward(ref)
        t = clock.lap("load.reference_normals", t)
    ref_coarse = ref.voxel_down_sample(coarse)
    ref_fpfh = features(ref_coarse, coarse, a)
    ref_fine = ref.voxel_down_sample(fine)
    clock.lap("load.reference_features", t)
    clock.stop("load")
    result.update({"reference_kind": "mesh" if mesh is not None else "points", "reference_points": len(ref_pts),
                   "scan_points": len(scan.points), "diagonal_mm": diag, "coarse_voxel_mm": coarse,
                   "fine_voxel_mm": fine, "reference_coarse_points": len(ref_coarse.points),
                   "reference_fine_points": len(ref_fine.points)})

    r = register(ref_coarse, ref_fpfh, ref_fine, scan, a, (coarse, fine), clock)
    T = np.asarray(r["icp"].transformation)
    clock.stop("registration")
    max_rmse = a.max_rmse_mm if a.max_rmse_mm is not None else fine
    result.update({"transform_reference_to_scan": T.tolist(), "fitness": r["icp"].fitness,
                   "inlier_rmse_mm": r["icp"].inlier_rmse, "ransac_fitness": r["ransac"].fitness,
                   "scan_coarse_points": r["scan_coarse_points"], "scan_fine_points": r["scan_fine_points"]})
    result["scan_fitness"] = r["scan_fitness"]
    accepted = (r["icp"].fitness >= a.min_fitness and r["scan_fitness"] >= a.min_scan_fitness and
                r["icp"].inlier_rmse <= max_rmse)
    result["accepted"] = bool(accepted)
    truth = None
    if a.truth:
        try:
            with open(a.truth) as f:
                truth = json.load(f)
        except (OSError, ValueError) as e:
            raise RunError("truth %s: %s" % (a.truth, e))
        result["truth"] = truth_check(truth, a.truth, a.truth_key, T)
    if not accepted:
        result["failure"] = ("registration: fitness %.3f (min %.3f), scan fitness %.3f (min %.3f), inlier RMSE "
                             "%.4f mm (max %.4f mm)" % (r["icp"].fitness, a.min_fitness, r["scan_fitness"],
                                                        a.min_scan_fitness, r["icp"].inlier_rmse, max_rmse))
        return finish()

    t = time.perf_counter()
    scan_pts = np.asarray(scan.points)
    if mesh is not None:
        m = o3d.geometry.TriangleMesh(mesh).transform(T)
        scene = o3d.t.geometry.RaycastingScene()
        scene.add_triangles(o3d.t.geometry.TriangleMesh.from_legacy(m))
        dist = scene.compute_signed_distance(o3d.core.Tensor(scan_pts.astype(np.float32))).numpy().astype(np.float64)
    else:
        ref_scan = o3d.geometry.PointCloud(ref).transform(T)
        rp, rn = np.asarray(ref_scan.points), np.asarray(ref_scan.normals)
        nns = None
        if a.knn == "tensor":
            nns = o3d.core.nns.NearestNeighborSearch(o3d.core.Tensor(rp))
            nns.knn_index()
        dist = signed_distances_points(rp, rn, nns, scan_pts, a.plane_k, a.knn, ref_scan)
    t = clock.lap("segmentation.distances", t)
    candidates, flash, labels, body = segment(dist, scan_pts, a, clock, t)
    clock.stop("segmentation")

    h = dist[flash]
    regions = []
    for lab in (np.unique(labels[labels >= 0]) if len(labels) else []):
        regions.append(stats(h[labels == lab]))
    clock.stop("heights")
    result.update({"flash_candidates": int(len(candidates)), "flash_points": int(len(flash)),
                   "body_points": int(len(body)), "height_mm": stats(h), "regions": len(regions),
                   "region_sizes": sorted((q["count"] for q in regions), reverse=True)[:10]})

    # Mean scan point spacing from the occupancy of the fine voxel grid: n_voxels * fine^2 ~ area.
    spacing = fine * math.sqrt(r["scan_fine_points"] / len(scan_pts))
    pts3, raster, close_mm = contour(scan_pts, body, flash, T, a, spacing)
    clock.stop("contour")
    result["scan_spacing_mm"] = spacing
    result["close_mm"] = close_mm
    result["contour_points"] = int(len(pts3))
    result["raster_px"] = [int(raster[0]), int(raster[1])]

    result["path"] = fit_and_validate(pts3, a, clock)
    finish()
    if truth is not None:  # outside the timings
        result["truth"].update(flash_check(truth, a.truth, dist, flash, a.tolerance_mm))
        result["truth"].update(contour_check(truth, pts3))
    return result


def main(argv=None):
    a = parse_args(argv)
    o3d.utility.set_verbosity_level(o3d.utility.VerbosityLevel.Error)
    status = 0
    try:
        result = run(a)
    except RunError as e:
        print("open3d_peer: %s" % e, file=sys.stderr)
        return 2 if ("no such file" in str(e) or "extension" in str(e)) else 1
    if not result.get("accepted", False):
        print("open3d_peer: FAILED: %s" % result.get("failure"), file=sys.stderr)
        status = 1
    tr = result.get("truth")
    if a.require_truth and tr is not None and not (tr["rotation_error_deg"] < a.max_rotation_deg and
                                                   tr["translation_error_mm"] < a.max_translation_mm):
        print("open3d_peer: registration off the truth: %.4f deg, %.4f mm" %
              (tr["rotation_error_deg"], tr["translation_error_mm"]), file=sys.stderr)
        status = 1
    text = json.dumps(result, indent=1)
    print(text)
    if a.out:
        with open(a.out, "w") as f:
            f.write(text + "\n")
    return status


if __name__ == "__main__":
    sys.exit(main())
