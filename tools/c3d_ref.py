#!/usr/bin/env python3
"""Reference values of the real C3D files in ../shared/data/real, read by py-c3d
(pip install c3d==0.6.0 numpy), for tests/integration/c3d.rs. Run by hand from the
repository root:

    python3 tools/c3d_ref.py > fixtures/ref/c3d.json

Per file that py-c3d reads: the header's counts and rates, and per point and per
analog channel a fingerprint in the file's own units: the number of gap frames
(residual < 0), the sum of the valid coordinates (points) or of the samples
(analog, with py-c3d's scaling (raw - offset) * scale * gen_scale), and the first
valid value; per axis the sum of the valid coordinates, and the coordinates
at up to four valid frames (first, a third, two thirds, last: an axis swap or
a frame-order error shows). The number of points that are markers (the labels not listed as model
outputs in POINT:ANGLES, FORCES, MOMENTS, POWERS, SCALARS or REACTIONS).
Files py-c3d refuses, or where it meets the end of the file before
the header's last frame, are listed with the reason and are left to the tests'
own checks.
"""
import glob
import json
import os
import sys
import warnings

import c3d
import numpy as np

ROOT = os.path.join("..", "shared", "data", "real")


def events(r):
    """EVENT:USED events as (context, label, time in s = 60 * minutes + seconds
    of EVENT:TIMES), in file order; without an EVENT group, py-c3d's header
    events (event_count timings and 4-character labels, no context)."""
    g = r.get("EVENT")
    if g is None or g.get("USED") is None:
        h = r.header
        return [{"context": "", "label": str(h.event_labels[i]).strip(),
                 "time_s": float(h.event_timings[i])} for i in range(int(h.event_count))]
    n = int(g.get("USED").int16_value)
    strings = lambda name: [str(x).strip() for x in np.asarray(g.get(name).string_array).flatten()] if g.get(name) is not None else []
    labels, contexts = strings("LABELS"), strings("CONTEXTS")
    times = np.asarray(g.get("TIMES").float_array, dtype=np.float64).reshape(-1, 2) if g.get("TIMES") is not None else np.zeros((0, 2))
    return [{"context": contexts[i] if i < len(contexts) else "",
             "label": labels[i] if i < len(labels) else "",
             "time_s": float(60.0 * times[i, 0] + times[i, 1])} for i in range(min(n, len(times)))]


def one(path):
    with open(path, "rb") as h, warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        r = c3d.Reader(h)
        pts, ana = [], []
        for _, p, a in r.read_frames():
            pts.append(np.array(p, dtype=np.float64))
            ana.append(np.array(a, dtype=np.float64))
        stopped = [str(x.message) for x in w if "EOF" in str(x.message)]
    frames = len(pts)
    # the points that are model outputs (listed in POINT:ANGLES, FORCES,
    # MOMENTS, POWERS, SCALARS or REACTIONS) are not markers
    outputs = set()
    group = r.get("POINT")
    for name in ("ANGLES", "FORCES", "MOMENTS", "POWERS", "SCALARS", "REACTIONS"):
        param = group.get(name) if group else None
        if param is not None:
            try:
                outputs |= {str(x).strip() for x in np.asarray(param.string_array).flatten()}
            except Exception:  # a group py-c3d cannot read as strings: counted as no outputs
                pass
    kept = sum(1 for l in list(r.point_labels)[: r.point_used] if l.strip() not in outputs) if r.point_used else 0
    if stopped:
        declared = r.last_frame - r.first_frame + 1
        return {"skipped": f"py-c3d stopped at the end of the file after {frames} of {declared} frames"}
    out = {
        "frames": frames,
        "first_frame": int(r.first_frame),
        "point_rate": float(r.point_rate),
        "points": [],
        "marker_points": kept,
        "analog_channels": int(r.analog_used),
        "analog_per_frame": int(r.header.analog_per_frame),
        "analogs": [],
        "events": events(r),
    }
    if frames and r.point_used:
        P = np.stack(pts)  # frames x points x 5
        for i in range(P.shape[1]):
            valid = P[:, i, 3] >= 0
            xyz = P[valid, i, :3]
            frames_i = np.flatnonzero(valid)
            picks = sorted({int(frames_i[k]) for k in (0, len(frames_i) // 3, 2 * len(frames_i) // 3, len(frames_i) - 1)}) if len(frames_i) else []
            out["points"].append({
                "gaps": int((~valid).sum()),
                "sum": float(xyz.sum()),
                "sum_axes": [float(v) for v in xyz.sum(axis=0)],
                "first": [float(v) for v in xyz[0]] if len(xyz) else None,
                "frames_at": [[f] + [float(v) for v in P[f, i, :3]] for f in picks],
            })
    if frames and r.analog_used:
        A = np.concatenate(ana, axis=1)  # channels x samples
        for c in range(A.shape[0]):
            out["analogs"].append({"sum": float(A[c].sum()), "first": float(A[c][0])})
    return out


def main():
    files = sorted(glob.glob(os.path.join(ROOT, "**", "*.[cC]3[dD]"), recursive=True))
    ref = {}
    for f in files:
        key = os.path.relpath(f, ROOT)
        try:
            ref[key] = one(f)
        except Exception as e:  # py-c3d refuses the file
            ref[key] = {"skipped": f"py-c3d: {type(e).__name__}: {e}"[:200]}
    json.dump({"reader": f"py-c3d {c3d.__version__ if hasattr(c3d, '__version__') else '0.6.0'}",
               "files": ref}, sys.stdout, sort_keys=True, separators=(",", ":"))
    sys.stdout.write("\n")


if __name__ == "__main__":
    main()
