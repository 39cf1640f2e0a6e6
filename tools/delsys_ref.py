#!/usr/bin/env python3
"""Reference figures of the real Delsys exports for tests/integration/real_files.rs.

    python3 tools/delsys_ref.py > fixtures/ref/delsys.json

Written apart from spinelab's reader, with the csv module: for every file of
../shared/data/real/delsys-namburi/ it gives the layout, the number of
signals read and not read, and for two channels (the first EMG channel and
the last channel read at another rate) the rate, start, sample count and the
first and last values in SI units.

The facts it relies on, and how each is checked here rather than assumed:
- row n is sample n of every channel, so a channel is its filled cells from
  the top: where a file has time columns (EMGworks, Discover "with Time
  Series") the script asserts that the times step by 1/rate row by row;
- rates are k / 13.5 ms (the Trigno frame): the rate written in the header
  (or measured from the time column) is snapped to that grid, and where a
  time column exists the measured rate must agree with the header's to 1e-4;
- when the `delsys` package (Namburi, PyPI) is installed, its native-rate
  reading must give the same rates, and for Discover files its samples
  (which it cuts at the header's Collection Length) must be the first of ours.
"""

import csv
import json
import math
import re
import sys
from pathlib import Path

DIR = Path(__file__).resolve().parents[1].parent / "shared/data/real/delsys-namburi"
FRAME_S = 0.0135
TO_SI = {"mV": 1e-3, "V": 1.0}


def snap(hz):
    k = round(hz * FRAME_S)
    grid = k / FRAME_S
    return grid if k >= 1 and abs(grid - hz) <= 0.5 else hz


def filled(rows, j):
    col = [r[j].strip() if j < len(r) else "" for r in rows]
    while col and col[-1] == "":
        col.pop()
    return [float(c) if c else math.nan for c in col]


def check_times(times, hz, what):
    for i, t in enumerate(times):
        assert abs(t - (times[0] + i / hz)) <= 0.5 / hz, (what, i, t)


def discover(rows):
    labels = [c.strip() for c in rows[5]]
    while labels and labels[-1] == "":
        labels.pop()
    sensors, last = [], ""
    for j in range(len(labels)):
        c = rows[3][j].strip() if j < len(rows[3]) else ""
        last = c or last
        sensors.append(last)
    in_label = any(re.search(r"\(\d+Hz\)$", l) for l in labels)
    data = rows[6:] if in_label else rows[7:]
    out = []
    for j, lab in enumerate(labels):
        if lab.endswith("Time Series (s)"):
            continue
        m = re.match(r"^(.*?) \((.*)\)$", lab)
        comp, inner = m.group(1), m.group(2)
        if in_label:
            hz, unit = float(inner[:-2]), ("mV" if comp.split()[0] in ("EMG", "EKG") else "?")
        else:
            cell = rows[6][j].strip()
            hz, unit = float(cell.split()[0]), inner
        values = filled(data, j)
        if hz <= 0 or not values:
            out.append({"name": f"{sensors[j]}: {comp}", "read": False, "samples": len(values)})
            continue
        hz, start = snap(hz), 0.0
        if j > 0 and labels[j - 1] == f"{comp} Time Series (s)":
            times = filled(data, j - 1)
            measured = (len(times) - 1) / (times[-1] - times[0])
            assert abs(snap(measured) - hz) <= 1e-4 * hz, (lab, measured, hz)
            check_times(times, hz, lab)
            start = times[0]
        out.append(channel(f"{sensors[j]}: {comp}", comp, hz, start, values, TO_SI.get(unit, 1.0)))
    return out


def emgworks(rows):
    head, data, out = rows[0], rows[1:], []
    for j in range(0, len(head), 2):
        assert head[j].strip() == "X[s]"
        name = head[j + 1].strip()
        times, values = filled(data, j), filled(data, j + 1)
        hz = snap((len(times) - 1) / (times[-1] - times[0]))
        check_times(times, hz, name)
        comp = name.rsplit(": ", 1)[1]
        out.append(channel(name, comp, hz, times[0], values, 1.0))
    return out


def channel(name, comp, hz, start, values, to_si):
    return {"name": name, "component": comp, "read": True, "rate_hz": hz,
            "start_s": start, "samples": len(values), "first": values[0] * to_si,
            "last": values[-1] * to_si, "_raw": values}


def groups(chans):
    keys = []
    for c in chans:
        k = (c["rate_hz"], c["start_s"], c["samples"])
        if k not in keys:
            keys.append(k)
    return keys


def cross_check(path, layout, chans):
    """The delsys package's native-rate reading against ours."""
    try:
        import delsys
        import numpy as np
    except ImportError:
        return "not cross-checked: the delsys package is not installed"
    from delsys._constants import TARGET_SR
    link = ("VO2", "HR", "SmO2", "Thb")  # the package needs a grid for these
    native = {k: (v if k in link else None) for k, v in TARGET_SR.items()}
    log = delsys.Log(str(path), target_sr=native)
    ours = {}
    for c in chans:
        ours.setdefault(round(c["rate_hz"], 6), []).append(np.array(c["_raw"]))
    n = 0
    for s in log.signals:
        if s.sr in (1, 5):  # link devices, resampled by the package
            continue
        same_rate = ours[round(s.sr, 6)]
        if layout == "discover":
            v = np.asarray(s())
            assert any(len(o) >= len(v) and np.array_equal(o[: len(v)], v) for o in same_rate), (
                path.name, s.sr)
        n += 1
    return f"delsys {delsys.__version__}: {n} signals at our rates" + (
        ", each the first samples of one of ours" if layout == "discover" else "")


def main():
    files = {}
    for path in sorted(DIR.glob("*.csv")):
        rows = list(csv.reader(path.open(newline="")))
        layout = "emgworks" if rows[0][0].strip() == "X[s]" else "discover"
        chans = emgworks(rows) if layout == "emgworks" else discover(rows)
        read = [c for c in chans if c["read"]]
        emg = next(c for c in read if c["component"].startswith("EMG"))
        other = [c for c in read if c["rate_hz"] != emg["rate_hz"]][-1]
        files[path.name] = {
            "format": f"delsys-{layout}",
            "signals": len(groups(read)),
            "channels": len(read),
            "unread": len(chans) - len(read),
            "check": cross_check(path, layout, read),
            "channels_checked": [{k: v for k, v in c.items() if k != "_raw"} for c in (emg, other)],
        }
    json.dump(files, sys.stdout, indent=1)
    print()


if __name__ == "__main__":
    main()
