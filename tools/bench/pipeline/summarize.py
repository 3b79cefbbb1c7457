#!/usr/bin/python3
"""Markdown tables from run.sh's results.jsonl: medians per scan size for deflash and the Open3D peer.

  summarize.py RESULTS.jsonl

Each line: {"tool": "deflash"|"open3d", "scan_points": N, "rep": i, "report": FILE, "truth": FILE,
"peak_kb": K}; FILE is deflash's report.json or the peer's JSON (both have "timings_ms").
"""
import json
import math
import statistics
import sys

STAGES = ["load", "registration", "segmentation", "heights", "contour", "fit", "validation"]


def load(path):
    with open(path) as f:
        return json.load(f)


def transform(tool, report):
    if tool == "deflash":
        return report.get("registration", {}).get("transform_reference_to_scan")
    return report.get("transform_reference_to_scan")


def pose_error(T, truth_path):
    """(rotation deg, translation mm) of T against the truth's T_reference_to_scan, or None."""
    try:
        Tt = load(truth_path)["T_reference_to_scan"]
    except (OSError, KeyError, ValueError):
        return None
    if T is None:
        return None
    R = [[sum(Tt[k][i] * T[k][j] for k in range(3)) for j in range(3)] for i in range(3)]  # Rt^T R
    c = max(-1.0, min(1.0, (R[0][0] + R[1][1] + R[2][2] - 1) / 2))
    return math.degrees(math.acos(c)), math.sqrt(sum((T[i][3] - Tt[i][3]) ** 2 for i in range(3)))


def med(values):
    values = [v for v in values if v is not None]
    return statistics.median(values) if values else None


def fmt(v, digits=0):
    return "—" if v is None else ("%.*f" % (digits, v))


def main(path):
    runs = {}
    with open(path) as f:
        for line in f:
            if line.strip():
                rec = json.loads(line)
                rec["data"] = load(rec["report"])
                runs.setdefault((rec["tool"], rec["scan_points"]), []).append(rec)

    def stage(recs, name):
        return med([r["data"].get("timings_ms", {}).get(name) for r in recs])

    def peak_mb(recs):
        return med([r["peak_kb"] / 1024.0 for r in recs])

    sizes = sorted({n for _, n in runs})
    def cpu(recs):
        return med([r.get("cpu_ms") for r in recs])

    def ratio(a, b):
        return fmt(a / b, 1) + "x" if (a and b) else "—"

    print("Medians; ms are wall-clock `timings_ms` from the reports; CPU ms is user + system of the whole process"
          " (/usr/bin/time), peak MB its maximum resident set.\n")
    print("| scan points | deflash total ms | " + " | ".join(STAGES) + " | CPU ms | peak MB | Open3D total ms | "
          "Open3D CPU ms | Open3D peak MB | ratio (wall) | ratio (CPU) |")
    print("|" + "---:|" * (len(STAGES) + 9))
    for n in sizes:
        d, o = runs.get(("deflash", n), []), runs.get(("open3d", n), [])
        dt, ot = stage(d, "total") if d else None, stage(o, "total") if o else None
        dc, oc = cpu(d) if d else None, cpu(o) if o else None
        row = ["%d" % n, fmt(dt)] + [fmt(stage(d, s) if d else None) for s in STAGES]
        row += [fmt(dc), fmt(peak_mb(d) if d else None)]
        row += [fmt(ot), fmt(oc), fmt(peak_mb(o) if o else None), ratio(ot, dt), ratio(oc, dc)]
        print("| " + " | ".join(row) + " |")

    peer = [(n, recs) for (tool, n), recs in runs.items() if tool == "open3d"]
    for n, recs in peer:
        print("\nOpen3D peer, %d scan points, median of %d runs (wall ms, and the process's CPU ms per stage; "
              "the dotted rows are sub-steps, wall ms):\n" % (n, len(recs)))
        print("| stage | wall ms | CPU ms |")
        print("|---|---:|---:|")
        for s in STAGES + ["total"]:
            cpu = med([r["data"].get("cpu_ms", {}).get(s) for r in recs])
            print("| %s | %s | %s |" % (s, fmt(stage(recs, s)), fmt(cpu)))
        details = sorted({k for r in recs for k in r["data"].get("detail_ms", {})})
        for k in details:
            print("| · %s | %s | |" % (k, fmt(med([r["data"]["detail_ms"].get(k) for r in recs]))))

    print("\nRegistration against the truth (worst over runs), flash points and path E_rms (medians); for the peer "
          "also its flash precision / recall against the truth:\n")
    print("| tool | scan points | rotation error deg | translation error mm | flash points | E_rms mm | "
          "precision | recall |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    for (tool, n), recs in sorted(runs.items(), key=lambda kv: (kv[0][1], kv[0][0])):
        errs = [pose_error(transform(tool, r["data"]), r["truth"]) for r in recs]
        errs = [e for e in errs if e is not None]
        precision = recall = None
        if tool == "deflash":
            flash = med([r["data"].get("flash", {}).get("points") for r in recs])
            erms = med([r["data"].get("path", {}).get("validation", {}).get("e_rms_mm") for r in recs])
        else:
            flash = med([r["data"].get("flash_points") for r in recs])
            erms = med([r["data"].get("path", {}).get("e_rms_mm") for r in recs])
            precision = med([r["data"].get("truth", {}).get("flash_precision") for r in recs])
            recall = med([r["data"].get("truth", {}).get("flash_recall") for r in recs])
        print("| %s | %d | %s | %s | %s | %s | %s | %s |" % (
            tool, n, fmt(max(e[0] for e in errs) if errs else None, 4),
            fmt(max(e[1] for e in errs) if errs else None, 4), fmt(flash), fmt(erms, 4), fmt(precision, 4),
            fmt(recall, 4)))


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: summarize.py RESULTS.jsonl")
    main(sys.argv[1])
