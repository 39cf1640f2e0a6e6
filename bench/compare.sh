#!/usr/bin/env bash
# Run spinelab's throughput benchmark and the Python peers on the same files, in
# one run, and print the ratios (peer time / spinelab time). Absolute times on
# these shared machines are noisy; the ratios of one run are what to report.
# Needs: pip install numpy scipy pandas
set -euo pipefail
cd "$(dirname "$0")/.."
dir=${1:-$(mktemp -d)}
mkdir -p "$dir"
cargo bench --bench throughput -- "$dir" | tee "$dir/rust.txt"
python3 bench/peers.py "$dir" | tee "$dir/python.txt"
# the whole `spinelab emg` job (read, chain, %MVC, write) against pandas + scipy
cargo build --release --quiet
python3 bench/emg_job.py make "$dir"
python3 bench/emg_job.py time "$dir" target/release/spinelab | tee -a "$dir/rust.txt"
python3 bench/emg_job.py peer "$dir" | sed 's/^emg_job_peer/emg_job/' | tee -a "$dir/python.txt"
python3 - "$dir" <<'PY'
import sys
d = sys.argv[1]
read = lambda f: dict((l.split()[0], float(l.split()[1])) for l in open(f) if l.strip())
r, p = read(f"{d}/rust.txt"), read(f"{d}/python.txt")
print("\nratio (peer time / spinelab time), one run:")
for k, label in (("csv", "Vicon CSV reader vs pandas.read_csv"),
                 ("emg", "EMG chain vs scipy/numpy (1 thread)"),
                 ("study", "demo study, CSV to tables, vs pandas+scipy"),
                 ("study_spm", "curve tests of the demo study vs spm1d"),
                 ("emg_job", "spinelab emg CSV -> %MVC CSV, 16 ch x 120 s")):
    if k not in r or k not in p:
        continue
    print(f"  {label:45s} {p[k] / r[k]:6.1f}x   (spinelab {r[k]:.3f} s, peer {p[k]:.3f} s)")
print(f"  spinelab EMG chain: {r['emg_msamples_per_s']:.0f} M samples/s; scipy: {p['emg_msamples_per_s']:.0f} M samples/s")
if "emg_floor" in r:
    print(f"  EMG memory floor (a copy into fresh memory + 2 read-write passes, no arithmetic): "
          f"{r['emg_floor']:.3f} s, peer / floor {p['emg'] / r['emg_floor']:.1f}x")
if "study_read" in r:
    print(f"  study: reading its CSV files alone takes {r['study_read']:.3f} s of spinelab's "
          f"{r['study']:.3f} s; peer / read time {p['study'] / r['study_read']:.1f}x")
if "mcap_read" in r:
    print("\none trial read from MCAP, C3D and CSV (spinelab only):")
    for k in ("mcap_read", "mcap_c3d_read", "mcap_csv_read"):
        if k not in r:
            continue
        print(f"  {k:14s} {r[k]:.3f} s, {r[k + '_mb_per_s']:.0f} MB/s, peak {r[k + '_peak_mb']:.0f} MB, file {r[k + '_file_mb']:.0f} MB")
PY
