#!/usr/bin/env python3
"""The Python peers of benches/throughput.rs, on the same files (DIR as given to
the Rust benchmark, which writes them). Prints `name seconds` lines.

1. csv:   pandas.read_csv of the 16-channel, 600 s Devices section.
2. emg:   scipy.signal.sosfiltfilt (butter 4, 20-450 Hz) -> abs -> centred 50 ms
          RMS (cumulative sums) -> %MVC, on the same 16 x 1.2 M samples.
(the curve tests: spm1d on the difference curves the Rust benchmark writes
to DIR/spm_pairs.json, RFT and the exact permutation test per variable and
load: `study_spm`.)
3. study: the 8-subject demo study from its Vicon CSV files: the same EMG chain
          per trial and MVC trial, peak %MVC, subject means, and per muscle and
          load the paired t-test, Shapiro-Wilk and Wilcoxon (scipy.stats).
          (spinelab also does the kinematics, the dynamics, figures and the
          other tables in its time; the peer does only this part.)
"""
import glob
import io
import os
import re
import sys
import time

import numpy as np
import pandas as pd
import scipy.signal as sig
import scipy.stats as st

FS = 2000.0


def best(reps, f):
    times = []
    for _ in range(reps):
        t = time.perf_counter()
        f()
        times.append(time.perf_counter() - t)
    return min(times)


def rms(x, h):
    """Centred moving RMS over 2h+1 samples along the last axis, edges over the
    samples that exist."""
    n = x.shape[-1]
    sq = np.concatenate([np.zeros(x.shape[:-1] + (1,)), np.cumsum(x * x, axis=-1)], axis=-1)
    idx = np.arange(n)
    lo = np.maximum(idx - h, 0)
    hi = np.minimum(idx + h, n - 1) + 1
    return np.sqrt((sq[..., hi] - sq[..., lo]) / (hi - lo))


def chain(x, fs=FS):
    sos = sig.butter(4, (20.0, 450.0), "bandpass", fs=fs, output="sos")
    y = np.abs(sig.sosfiltfilt(sos, x, axis=-1))
    return rms(y, int(np.floor(50.0 * fs / 2000.0 + 0.5)))


def devices(path):
    text = open(path, newline="").read()
    end = text.find("\r\n\r\n")
    block = text[: end if end > 0 else len(text)]
    df = pd.read_csv(io.StringIO(block), skiprows=5, header=None, usecols=[2, 3, 4])
    return df.to_numpy().T  # TES, LES, RA


def study(root):
    muscles = ["TES", "LES", "RA"]
    values = {}
    for sdir in sorted(glob.glob(os.path.join(root, "S*"))):
        subject = os.path.basename(sdir)
        ref = {}
        for k, m in enumerate(muscles):
            env = chain(devices(os.path.join(sdir, f"mvc_{m}.csv")))
            ref[m] = env[k].max()
        for f in sorted(glob.glob(os.path.join(sdir, "*exo_*kg_*.csv"))):
            g = re.match(r"(exo|noexo)_([0-9.]+)kg_([0-9]+)\.csv", os.path.basename(f))
            exo, load = g.group(1) == "exo", float(g.group(2))
            env = chain(devices(f))
            for k, m in enumerate(muscles):
                values.setdefault((m, load, subject, exo), []).append(100.0 * env[k].max() / ref[m])
    rows = []
    for m in muscles:
        for load in sorted({k[1] for k in values}):
            subs = sorted({k[2] for k in values if k[0] == m and k[1] == load})
            a = np.array([np.mean(values[(m, load, s, True)]) for s in subs])
            b = np.array([np.mean(values[(m, load, s, False)]) for s in subs])
            t = st.ttest_rel(a, b)
            rows.append((m, load, a.mean(), b.mean(), t.statistic, t.pvalue, st.shapiro(a - b).pvalue, st.wilcoxon(a, b).pvalue))
    return rows


def main():
    d = sys.argv[1]
    csv = os.path.join(d, "devices_16ch_600s.csv")
    t = best(2, lambda: pd.read_csv(csv, skiprows=5, header=None))
    print(f"csv {t:.4f}")
    x = np.fromfile(os.path.join(d, "emg.f64"), dtype="<f8").reshape(16, -1)

    def emg():
        env = chain(x)
        return env / env.max(axis=1, keepdims=True) * 100.0
    t = best(2, emg)
    print(f"emg {t:.4f}")
    print(f"emg_msamples_per_s {x.size / t / 1e6:.1f}")
    t = best(2, lambda: study(os.path.join(d, "study")))
    print(f"study {t:.4f}")
    pairs = os.path.join(d, "spm_pairs.json")
    if os.path.exists(pairs):
        t = best(2, lambda: spm_step(pairs))
        print(f"study_spm {t:.4f}")


def spm_step(path):
    """spm1d on the demo study's difference curves: both methods per test."""
    import json
    import spm1d
    for test in json.load(open(path)):
        d = np.asarray(test["d"])
        spm1d.stats.ttest(d).inference(0.05, two_tailed=True, interp=True)
        spm1d.stats.nonparam.ttest(d, 0).inference(0.05, two_tailed=True, iterations=-1)


if __name__ == "__main__":
    main()
