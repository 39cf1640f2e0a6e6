//! Throughput benchmarks (`cargo bench --bench throughput -- DIR`), run beside the
//! Python peers by `bench/compare.sh`, which reports the ratios of one run.
//!
//! 1. `csv`: the Vicon reader on a Devices section of 16 channels × 2000 Hz ×
//!    600 s (19.2 M cells), written once into DIR.
//! 2. `emg`: band-pass (4th order, zero phase) -> rectify -> 50 ms RMS -> %MVC on
//!    16 channels × 2000 Hz × 600 s in memory, one thread. The samples are also
//!    written to DIR/emg.f64 for the peer.
//! 3. `study`: the 8-subject demo study (spinelab synth --seed 1, in DIR/study)
//!    from the CSV files to the tables, all stages, two threads.
//! 4. `mcap`: one 10-minute trial of 16 EMG channels (2000 Hz) and 40 markers
//!    (100 Hz) read into the trial model from MCAP (JSON profile), from the
//!    same trial as C3D (float) and as Vicon CSV: time (best of 3, in this
//!    process) and peak resident memory (each read once in a fresh child
//!    process, VmHWM).
//!
//! 5. `stream` (only when named): `spinelab emg` (stage rms) on 8 channels ×
//!    2000 Hz × 10 min, 1 h and 2 h as a tidy CSV with a time column, as a
//!    Vicon Nexus export, and as C3D and MCAP (converted from the export), `--stream`
//!    and (10 min only) in memory, each once in a fresh child process: wall
//!    time and peak resident memory (VmHWM). Then `spinelab convert` of the
//!    tidy CSV (analog channels only) to MCAP, `--stream` and (10 min) in
//!    memory, timed the same way.
//!
//! Each is timed as the best of a few repetitions; the result is printed as
//! `name seconds` lines.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

use spinelab::emg::{self, EmgDesign, Stage};
use spinelab::ingest::vicon_csv::{self, ViconOptions};
use spinelab::model::{Channel, Signal};
use spinelab::pipeline::Pipeline;
use spinelab::run::{self as runner, Quiet, RunOptions};
use spinelab::units::Unit;

const CHANNELS: usize = 16;
const FS: f64 = 2000.0;
const SECONDS: usize = 600;

fn lcg(seed: u64, n: usize) -> Vec<f64> {
    let mut s = seed;
    (0..n)
        .map(|i| {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let u = (s >> 11) as f64 / 2f64.powi(53) - 0.5;
            // an EMG-like amplitude modulation, ~0.1-1 mV
            u * 1e-3 * (1.0 + ((i / 4000) % 5) as f64) + 2e-4
        })
        .collect()
}

fn emg_data() -> Vec<Vec<f64>> {
    (0..CHANNELS)
        .map(|c| lcg(1000 + c as u64, FS as usize * SECONDS))
        .collect()
}

fn write_csv(path: &Path, data: &[Vec<f64>]) {
    let mut f = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    let per = 20; // 2000 Hz devices under a 100 Hz camera
    write!(f, "Devices\r\n{FS}\r\n,,EMG Device,").unwrap();
    for _ in 1..CHANNELS {
        write!(f, ",").unwrap();
    }
    write!(f, "\r\nFrame,Sub Frame").unwrap();
    for c in 0..CHANNELS {
        write!(f, ",EMG{}", c + 1).unwrap();
    }
    write!(f, "\r\n,").unwrap();
    for _ in 0..CHANNELS {
        write!(f, ",V").unwrap();
    }
    write!(f, "\r\n").unwrap();
    let n = data[0].len();
    for i in 0..n {
        write!(f, "{},{}", i / per + 1, i % per).unwrap();
        for ch in data {
            // Nexus writes 6 significant digits
            write!(f, ",{:.5E}", ch[i]).unwrap();
        }
        write!(f, "\r\n").unwrap();
    }
}

/// A Vicon export of `emg` (2000 Hz) and `markers` (mm) at `rate`.
fn write_trial_csv(path: &Path, emg: &[Vec<f64>], markers: &[Vec<[f64; 3]>], rate: f64) {
    let mut f = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    let per = (FS / rate) as usize;
    write!(f, "Devices\r\n{FS}\r\n,,EMG Device").unwrap();
    for _ in 1..emg.len() {
        write!(f, ",").unwrap();
    }
    write!(f, "\r\nFrame,Sub Frame").unwrap();
    for c in 0..emg.len() {
        write!(f, ",EMG{}", c + 1).unwrap();
    }
    write!(f, "\r\n,").unwrap();
    for _ in 0..emg.len() {
        write!(f, ",V").unwrap();
    }
    write!(f, "\r\n").unwrap();
    for i in 0..emg[0].len() {
        write!(f, "{},{}", i / per + 1, i % per).unwrap();
        for ch in emg {
            write!(f, ",{:.5E}", ch[i]).unwrap();
        }
        write!(f, "\r\n").unwrap();
    }
    write!(f, "\r\nTrajectories\r\n{rate}\r\n,").unwrap();
    for m in 0..markers.len() {
        write!(f, ",Sub:M{m},,").unwrap();
    }
    write!(f, "\r\nFrame,Sub Frame").unwrap();
    for _ in 0..markers.len() {
        write!(f, ",X,Y,Z").unwrap();
    }
    write!(f, "\r\n,").unwrap();
    for _ in 0..markers.len() {
        write!(f, ",mm,mm,mm").unwrap();
    }
    write!(f, "\r\n").unwrap();
    for fr in 0..markers[0].len() {
        write!(f, "{},0", fr + 1).unwrap();
        for m in markers {
            let p = m[fr];
            write!(f, ",{:.3},{:.3},{:.3}", p[0] * 1e3, p[1] * 1e3, p[2] * 1e3).unwrap();
        }
        write!(f, "\r\n").unwrap();
    }
}

/// Peak resident memory (kB) of this process.
fn peak_kb() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1)?.parse().ok())
        })
        .unwrap_or(0)
}

fn best<F: FnMut()>(reps: usize, mut f: F) -> f64 {
    (0..reps)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min)
}

/// The curve tests of the demo study alone (issue 16: under 50 ms), and
/// their difference curves written to `DIR/spm_pairs.json` for the spm1d
/// peer of `bench/peers.py`.
fn spm_step(study: &Path, p: &Pipeline, dir: &Path) {
    use spinelab::analysis::spm::{curve_tests, pairs};
    let opts = RunOptions {
        out: dir.join("out-spm"),
        signals: false,
        base: None,
        strict: false,
        force: false,
    };
    let r = runner::run_study(study, p, &opts, &Quiet).unwrap();
    let t = best(5, || {
        std::hint::black_box(curve_tests(&r.sessions, &p.spm, p.stats.ci_level));
    });
    println!("study_spm {t:.4}");
    let per: Vec<_> = r
        .sessions
        .iter()
        .map(|s| (s.subject.id.clone(), s.condition_curves()))
        .collect();
    let tests: Vec<serde_json::Value> = r
        .curve_tests
        .iter()
        .map(|t| {
            let d = pairs(&per, &t.variable, t.load_kg.to_bits()).d;
            serde_json::json!({"variable": t.variable.to_string(), "load_kg": t.load_kg, "d": d})
        })
        .collect();
    std::fs::write(
        dir.join("spm_pairs.json"),
        serde_json::to_string(&tests).unwrap(),
    )
    .unwrap();
}

/// A tidy CSV of `ch` channels × 2000 Hz × `seconds` with a time column
/// (noise bursts on an offset, in mV), written row by row.
fn write_tidy(path: &Path, ch: usize, seconds: usize) {
    let mut f = std::io::BufWriter::with_capacity(1 << 20, std::fs::File::create(path).unwrap());
    let names: Vec<String> = (0..ch).map(|c| format!("EMG{c} [mV]")).collect();
    writeln!(f, "time,{}", names.join(",")).unwrap();
    let mut s: u64 = 7;
    let mut line = String::new();
    for i in 0..seconds * FS as usize {
        line.clear();
        let t = i as f64 / FS;
        line.push_str(&format!("{t:.4}"));
        push_samples(&mut line, &mut s, t, ch);
        line.push('\n');
        f.write_all(line.as_bytes()).unwrap();
    }
}

/// One row's samples of the stream benchmark's signal (noise bursts on an
/// offset, in mV), each after a comma; `s` is the generator's state.
fn push_samples(line: &mut String, s: &mut u64, t: f64, ch: usize) {
    for c in 0..ch {
        *s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let u = (*s >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
        let a = 0.2 + 0.1 * ((t * 0.5 + c as f64).sin() + 1.0);
        line.push_str(&format!(",{:.5}", 0.2 + a * u));
    }
}

/// The same signal as [`write_tidy`] as a Vicon Nexus export (2000 Hz under
/// a 100 Hz camera, with a one-marker trajectory section), row by row.
fn write_vicon(path: &Path, ch: usize, seconds: usize) {
    let mut f = std::io::BufWriter::with_capacity(1 << 20, std::fs::File::create(path).unwrap());
    let per = 20;
    write!(f, "Devices\r\n{FS}\r\n,,EMG Device{}", ",".repeat(ch - 1)).unwrap();
    write!(f, "\r\nFrame,Sub Frame").unwrap();
    for c in 0..ch {
        write!(f, ",EMG{c}").unwrap();
    }
    write!(f, "\r\n,{}\r\n", ",mV".repeat(ch)).unwrap();
    let mut s: u64 = 7;
    let mut line = String::new();
    let n = seconds * FS as usize;
    for i in 0..n {
        line.clear();
        let t = i as f64 / FS;
        line.push_str(&format!("{},{}", i / per + 1, i % per));
        push_samples(&mut line, &mut s, t, ch);
        line.push_str("\r\n");
        f.write_all(line.as_bytes()).unwrap();
    }
    write!(
        f,
        "\r\nTrajectories\r\n100\r\n,,M1,,\r\nFrame,Sub Frame,X,Y,Z\r\n,,mm,mm,mm\r\n"
    )
    .unwrap();
    for fr in 0..n / per {
        write!(f, "{},0,{:.3},1.000,2.000\r\n", fr + 1, fr as f64 * 0.01).unwrap();
    }
}

/// Child mode of the `stream` benchmark: `spinelab emg` once, then the
/// wall time and the peak memory (kB).
fn emg_child(path: &str, stream: bool, out: &Path) {
    let args = spinelab::run::emg_tool::EmgArgs {
        input: PathBuf::from(path),
        channels: None,
        fs: None,
        force_rate: false,
        stream,
        band: [20.0, 450.0],
        order: 4,
        rms_ms: 50.0,
        mvc: None,
        mvc_rule: spinelab::run::emg_tool::MvcRule::BestWindow,
        mvc_window_ms: 500.0,
        stage: None,
        out: out.to_path_buf(),
        force: true,
    };
    let t = Instant::now();
    spinelab::run::emg_tool::run(&args).unwrap();
    println!("{} {}", t.elapsed().as_secs_f64(), peak_kb());
}

/// The `stream` benchmark (see the module docs).
fn stream_bench(dir: &Path) {
    for (label, seconds) in [("10min", 600), ("1h", 3600), ("2h", 7200)] {
        let tidy = dir.join(format!("tidy_8ch_{label}.csv"));
        if !tidy.is_file() {
            write_tidy(&tidy, 8, seconds);
        }
        let vicon = dir.join(format!("vicon_8ch_{label}.csv"));
        if !vicon.is_file() {
            write_vicon(&vicon, 8, seconds);
        }
        let (c3d, mcap) = (
            dir.join(format!("c3d_8ch_{label}.c3d")),
            dir.join(format!("mcap_8ch_{label}.mcap")),
        );
        for target in [&c3d, &mcap] {
            if !target.is_file() {
                let cfg = spinelab::ingest::IngestCfg::default();
                spinelab::run::convert::convert(&vicon, target, &cfg, false).unwrap();
            }
        }
        let modes: &[(&str, bool)] = if seconds == 600 {
            &[("stream", true), ("memory", false)]
        } else {
            &[("stream", true)]
        };
        // the tidy CSV's lines keep their names of session 10
        let inputs = [
            ("", &tidy),
            ("vicon_", &vicon),
            ("c3d_", &c3d),
            ("mcap_", &mcap),
        ];
        for (format, input) in inputs {
            for &(mode, stream) in modes {
                let key = format!("emg_{mode}_{format}{label}");
                child(dir, input, stream, ("SPINELAB_BENCH_EMG", &key));
            }
        }
        for &(mode, stream) in modes {
            let key = format!("convert_{mode}_tidy_{label}");
            child(dir, &tidy, stream, ("SPINELAB_BENCH_CONVERT", &key));
        }
    }
}

/// Child mode of the `stream` benchmark: `spinelab convert` of `path` to
/// MCAP once, then the wall time and the peak memory (kB).
fn convert_child(path: &str, stream: bool, out: &Path) {
    let (input, cfg) = (Path::new(path), spinelab::ingest::IngestCfg::default());
    let t = Instant::now();
    if stream {
        spinelab::run::convert::convert_stream(input, out, &cfg, true).unwrap();
    } else {
        spinelab::run::convert::convert(input, out, &cfg, true).unwrap();
    }
    println!("{} {}", t.elapsed().as_secs_f64(), peak_kb());
}

/// One run of the child mode `mode` (`SPINELAB_BENCH_EMG` or
/// `SPINELAB_BENCH_CONVERT`) on `input` in a fresh process: its `_s`,
/// `_peak_mb` and `_file_mb` lines under `key`.
fn child(dir: &Path, input: &Path, stream: bool, (mode, key): (&str, &str)) {
    let out_name = if mode == "SPINELAB_BENCH_EMG" {
        "emg_out.csv"
    } else {
        "convert_out.mcap"
    };
    let out = std::process::Command::new(std::env::current_exe().unwrap())
        .env(mode, input)
        .env("SPINELAB_BENCH_EMG_STREAM", if stream { "1" } else { "0" })
        .env("SPINELAB_BENCH_EMG_OUT", dir.join(out_name))
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    let v: Vec<f64> = text
        .split_whitespace()
        .filter_map(|x| x.parse().ok())
        .collect();
    let mb = std::fs::metadata(input).unwrap().len() as f64 / 1e6;
    println!("{key}_s {:.3}", v.first().copied().unwrap_or(f64::NAN));
    println!(
        "{key}_peak_mb {:.1}",
        v.get(1).copied().unwrap_or(f64::NAN) / 1024.0
    );
    println!("{key}_file_mb {mb:.1}");
}

fn main() {
    // child mode of the `stream` benchmark
    if let Ok(path) = std::env::var("SPINELAB_BENCH_EMG") {
        let stream = std::env::var("SPINELAB_BENCH_EMG_STREAM").as_deref() == Ok("1");
        let out = PathBuf::from(std::env::var("SPINELAB_BENCH_EMG_OUT").unwrap());
        emg_child(&path, stream, &out);
        return;
    }
    if let Ok(path) = std::env::var("SPINELAB_BENCH_CONVERT") {
        let stream = std::env::var("SPINELAB_BENCH_EMG_STREAM").as_deref() == Ok("1");
        let out = PathBuf::from(std::env::var("SPINELAB_BENCH_EMG_OUT").unwrap());
        convert_child(&path, stream, &out);
        return;
    }
    // child mode of the `mcap` benchmark: read one file, report the peak memory
    if let Ok(path) = std::env::var("SPINELAB_BENCH_READ") {
        let base = peak_kb();
        let (s, m) = spinelab::ingest::read_parts(Path::new(&path), &Default::default()).unwrap();
        std::hint::black_box((&s, &m));
        println!("{base} {}", peak_kb());
        return;
    }
    // `-- DIR [csv] [emg] [study]`: all three when none is named
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with('-'))
        .collect();
    let dir = args
        .first()
        .map(PathBuf::from)
        .unwrap_or_else(|| std::env::temp_dir().join("spinelab-bench"));
    let want = |name: &str| args.len() <= 1 || args[1..].iter().any(|a| a == name);
    std::fs::create_dir_all(&dir).unwrap();
    // `stream` writes 2.4 GB of inputs: only when named
    let named = |name: &str| args.iter().skip(1).any(|a| a == name);
    if named("stream") {
        stream_bench(&dir);
        if args[1..].iter().all(|a| a == "stream") {
            return;
        }
    }
    let data = emg_data();
    let csv = dir.join("devices_16ch_600s.csv");
    if !csv.is_file() {
        write_csv(&csv, &data);
    }
    let raw = dir.join("emg.f64");
    if !raw.is_file() {
        let mut f = std::io::BufWriter::new(std::fs::File::create(&raw).unwrap());
        for ch in &data {
            for v in ch {
                f.write_all(&v.to_le_bytes()).unwrap();
            }
        }
    }
    let study = dir.join("study");
    if !study.join("S01").is_dir() {
        let s = spinelab::synth::synthesize(&spinelab::synth::SynthOptions::default());
        runner::write_files(&study, &s.files).unwrap();
    }

    // 1. CSV reader
    if want("csv") {
        let t_csv = best(3, || {
            let v = vicon_csv::read(&csv, &ViconOptions::default()).unwrap();
            assert_eq!(v.sections[0].samples(), FS as usize * SECONDS);
        });
        println!("csv {t_csv:.4}");
    }

    // 2. EMG chain, one thread
    if want("emg") {
        let signal = Signal {
            rate_hz: FS,
            start_s: 0.0,
            channels: data
                .iter()
                .enumerate()
                .map(|(c, d)| Channel {
                    description: String::new(),
                    name: format!("EMG{}", c + 1),
                    component: format!("EMG{}", c + 1),
                    unit: Unit::volt(),
                    data: d.clone(),
                })
                .collect(),
        };
        let cfg = Pipeline::default().emg;
        let d = EmgDesign::new(&cfg, FS).unwrap();
        let idx: Vec<usize> = (0..CHANNELS).collect();
        let names: Vec<String> = signal.channels.iter().map(|c| c.name.clone()).collect();
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let t_emg = pool.install(|| {
            best(3, || {
                let e = emg::envelopes(&signal, &idx, &names, &d, false).unwrap();
                let refs: Vec<f64> = e.peaks.iter().map(|p| p.0).collect();
                let (pct, _) = emg::normalise(e.envelope, &refs);
                assert_eq!(pct.len(), FS as usize * SECONDS);
            })
        });
        println!("emg {t_emg:.4}");
        // where the time goes (best of 3 per stage), on stderr: the one
        // kernel (band-pass, RMS, peaks), the %MVC pass, and the same numbers
        // the two-pass way (band-pass, then the envelope over its output)
        let t_kernel = best(3, || {
            std::hint::black_box(emg::envelopes(&signal, &idx, &names, &d, false).unwrap());
        });
        let e = emg::envelopes(&signal, &idx, &names, &d, false).unwrap();
        let refs: Vec<f64> = e.peaks.iter().map(|p| p.0).collect();
        let t_norm = (0..3)
            .map(|_| {
                let env = e.envelope.clone();
                let t = Instant::now();
                std::hint::black_box(emg::normalise(env, &refs));
                t.elapsed().as_secs_f64()
            })
            .fold(f64::INFINITY, f64::min);
        let t_two = best(3, || {
            let f = emg::bandpass(&signal, &idx, &names, &d).unwrap();
            std::hint::black_box(emg::envelope(f, &d, Stage::Envelope).unwrap());
        });
        eprintln!(
            "emg stages: band-pass + RMS + peaks in one kernel {t_kernel:.4} s, %MVC {t_norm:.4} s; band-pass then RMS in two passes {t_two:.4} s"
        );
        // The memory traffic no exact chain that keeps its input (as scipy's
        // does) can avoid, with no arithmetic: the forward pass must write all
        // of its output (into fresh memory) before the backward pass can
        // start, and %MVC needs the envelope's maximum, known only after its
        // last sample, so at least a copy into fresh memory and two read-write
        // passes over it. peer / floor bounds the ratio of such a chain on
        // this machine (one that overwrote its input could skip the fresh
        // memory).
        let t_floor = best(3, || {
            let mut out: Vec<Vec<f64>> = data.iter().map(|c| c.to_vec()).collect();
            for _ in 0..2 {
                for c in out.iter_mut() {
                    for v in c.iter_mut() {
                        *v *= 0.5;
                    }
                }
            }
            std::hint::black_box(&out);
        });
        println!("emg_floor {t_floor:.4}");
        println!(
            "emg_msamples_per_s {:.1}",
            (CHANNELS * FS as usize * SECONDS) as f64 / t_emg / 1e6
        );
    }

    // 3. the demo study, CSV to tables
    if want("study") {
        let p = Pipeline::default();
        let out = dir.join("out");
        let t_study = best(3, || {
            let opts = RunOptions {
                out: out.clone(),
                signals: false,
                base: None,
                strict: false,
                force: false,
            };
            let r = runner::run_study(&study, &p, &opts, &Quiet).unwrap();
            assert!(r.failures.is_empty());
        });
        println!("study {t_study:.4}");
        spm_step(&study, &p, &dir);
        // reading the study's CSV files alone (both threads, one file each at
        // a time, as the runner does): the part of the study time that is the
        // reader's, whatever the later stages cost
        let mut files = Vec::new();
        for s in std::fs::read_dir(&study).unwrap() {
            let s = s.unwrap().path();
            if s.is_dir() {
                for f in std::fs::read_dir(&s).unwrap() {
                    let f = f.unwrap().path();
                    if f.extension().is_some_and(|e| e == "csv") {
                        files.push(f);
                    }
                }
            }
        }
        let cfg = Default::default();
        let t_read = best(3, || {
            use rayon::prelude::*;
            files.par_iter().for_each(|f| {
                std::hint::black_box(spinelab::ingest::read_parts(f, &cfg).unwrap());
            });
        });
        println!("study_read {t_read:.4}");
    }

    // 4. one long trial from MCAP, C3D and CSV
    if want("mcap") {
        let rate = 100.0;
        let frames = SECONDS * rate as usize;
        let markers: Vec<Vec<[f64; 3]>> = (0..40)
            .map(|m| {
                (0..frames)
                    .map(|f| {
                        let t = f as f64 / rate;
                        [
                            0.1 * m as f64 + 0.05 * (t * 0.7).sin(),
                            -0.8 + 0.001 * m as f64,
                            1.0 + 0.3 * (t * 0.5).cos(),
                        ]
                    })
                    .collect()
            })
            .collect();
        let csv = dir.join("trial_16ch_40m_600s.csv");
        if !csv.is_file() {
            write_trial_csv(&csv, &data, &markers, rate);
        }
        let mcap = dir.join("trial_16ch_40m_600s.mcap");
        if !mcap.is_file() {
            spinelab::run::convert::convert(&csv, &mcap, &Default::default(), true).unwrap();
        }
        let c3d = dir.join("trial_16ch_40m_600s.c3d");
        if !c3d.is_file() {
            spinelab::run::convert::convert(&csv, &c3d, &Default::default(), true).unwrap();
        }
        let cfg = Default::default();
        for (name, path) in [
            ("mcap_read", &mcap),
            ("mcap_c3d_read", &c3d),
            ("mcap_csv_read", &csv),
        ] {
            let t = best(3, || {
                let (s, m) = spinelab::ingest::read_parts(path, &cfg).unwrap();
                assert_eq!(s.unwrap().len(), FS as usize * SECONDS);
                assert_eq!(m.unwrap().frames(), frames);
            });
            let bytes = std::fs::metadata(path).unwrap().len();
            println!("{name} {t:.4}");
            println!("{name}_mb_per_s {:.1}", bytes as f64 / t / 1e6);
            let out = std::process::Command::new(std::env::current_exe().unwrap())
                .env("SPINELAB_BENCH_READ", path)
                .output()
                .unwrap();
            let text = String::from_utf8_lossy(&out.stdout);
            let v: Vec<u64> = text
                .split_whitespace()
                .filter_map(|x| x.parse().ok())
                .collect();
            println!(
                "{name}_peak_mb {:.1}",
                v.get(1).copied().unwrap_or(0) as f64 / 1024.0
            );
            println!("{name}_file_mb {:.1}", bytes as f64 / 1e6);
        }
    }
}
