//! `spinelab emg --stream` (a tidy CSV, a Vicon Nexus CSV, a C3D or an
//! MCAP file block by block, in bounded memory) against the in-memory command on the
//! same file: every stage, files longer than two read blocks (so that block
//! ends fall inside the filter's settling and the RMS window), and the errors
//! of rows past the first block.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Rows of the test file: more than two blocks of `emg_stream::BLOCK`.
const ROWS: usize = 150_000;

pub(crate) fn dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("spinelab-stream-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A tidy CSV at 2000 Hz with a time column and two mV channels: noise
/// bursts on an offset, one channel nearly silent for a stretch (the RMS's
/// small values). `bad` replaces one row's text.
pub(crate) fn tidy(path: &Path, rows: usize, bad: Option<(usize, &str)>) {
    let mut text = String::from("time,LES [mV],TES [mV]\n");
    let mut s: u64 = 11;
    for i in 0..rows {
        if let Some((row, line)) = bad
            && row == i
        {
            text.push_str(line);
            text.push('\n');
            continue;
        }
        let mut u = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let quiet = if (40_000..70_000).contains(&i) {
            1e-3
        } else {
            1.0
        };
        let (a, b) = (0.2 + 0.3 * u(), 0.1 + quiet * 0.4 * u());
        text.push_str(&format!("{:.4},{a:.6},{b:.6}\n", i as f64 / 2000.0));
    }
    std::fs::write(path, text).unwrap();
}

fn emg(input: &Path, out: &Path, extra: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_spinelab"))
        .arg("emg")
        .arg(input)
        .arg("--out")
        .arg(out)
        .arg("--force") // the tests write one output again and again
        .args(extra)
        .output()
        .unwrap()
}

fn columns(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    let mut cols = vec![Vec::new(); header.len()];
    for l in lines {
        for (c, v) in l.split(',').enumerate() {
            cols[c].push(v.parse().unwrap());
        }
    }
    (header, cols)
}

#[test]
fn streaming_equals_the_in_memory_command_at_every_stage() {
    let d = dir("equal");
    let (input, mvc) = (d.join("task.csv"), d.join("mvc.csv"));
    tidy(&input, ROWS, None);
    tidy(&mvc, 10_000, None);
    let mut worst: f64 = 0.0;
    for stage in ["bandpass", "rectified", "rms", "pct-mvc"] {
        let (a, b) = (
            d.join(format!("{stage}.csv")),
            d.join(format!("{stage}-s.csv")),
        );
        let mut args = vec!["--stage", stage];
        if stage == "pct-mvc" {
            args.extend(["--mvc", mvc.to_str().unwrap()]);
        }
        for (out, extra) in [(&a, &[][..]), (&b, &["--stream"][..])] {
            let o = emg(&input, out, &[&args[..], extra].concat());
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        }
        let ((ha, ca), (hb, cb)) = (columns(&a), columns(&b));
        assert_eq!(ha, hb);
        assert_eq!(ca[0].len(), ROWS);
        assert_eq!(ca[0], cb[0], "{stage}: the time column");
        for c in 1..ca.len() {
            let rms = (ca[c].iter().map(|v| v * v).sum::<f64>() / ROWS as f64).sqrt();
            for (i, (x, y)) in ca[c].iter().zip(&cb[c]).enumerate() {
                let e = (x - y).abs() / rms;
                worst = worst.max(e);
                assert!(e < 1e-12, "{stage} {} row {i}: {x} vs {y}", ha[c]);
            }
        }
    }
    println!("--stream vs in memory: largest |difference| {worst:.1e} of the column's RMS");
    std::fs::remove_dir_all(d).unwrap();
}

#[test]
fn a_bad_row_past_the_first_block_names_its_line_and_writes_nothing() {
    let d = dir("bad");
    let out = d.join("out.csv");
    std::fs::write(&out, "an earlier output\n").unwrap();
    // a time off the grid at row 100 000 (line 100 002: after the header)
    let input = d.join("jitter.csv");
    tidy(&input, ROWS, Some((100_000, "50.0100,0.1,0.1")));
    let o = emg(&input, &out, &["--stream"]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("jitter.csv:100002:1"), "{err}");
    // an empty cell: a gap the filter cannot take, named by channel and time
    let input = d.join("gap.csv");
    tidy(&input, ROWS, Some((120_000, "60.0000,0.1,")));
    let o = emg(&input, &out, &["--stream"]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("TES") && err.contains("60"), "{err}");
    // a format that is read whole (a Delsys export): read whole, said so,
    // the same table as without --stream (issue 38 case 15)
    if let Some(real) = crate::common::real_data() {
        let delsys = real.join("delsys-namburi/emgworks.csv");
        let (streamed, whole) = (d.join("delsys-stream.csv"), d.join("delsys-whole.csv"));
        let o = emg(&delsys, &streamed, &["--stream"]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            err.contains("note:") && err.contains("is read whole"),
            "{err}"
        );
        assert!(emg(&delsys, &whole, &[]).status.success());
        assert_eq!(
            std::fs::read(&streamed).unwrap(),
            std::fs::read(&whole).unwrap()
        );
    }
    // an MCAP file without an EMG stream: as in memory
    let mcap = crate::common::root().join("fixtures/mcap/ros2_markers.mcap");
    let o = emg(&mcap, &out, &["--stream"]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("no analog (EMG) channels"), "{err}");
    // nothing half-written, the earlier output as it was
    assert_eq!(
        std::fs::read_to_string(&out).unwrap(),
        "an earlier output\n"
    );
    let left: Vec<_> = std::fs::read_dir(&d)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains(".tmp-"))
        .collect();
    assert!(left.is_empty(), "{left:?}");
    std::fs::remove_dir_all(d).unwrap();
}

/// Without a time column (`--fs`), with `--channels`, a time column in ms,
/// and `--fs` beside a time column (agreeing, or forced to another rate, when
/// it is the rate and the time grid is not checked, as in memory): the same
/// rows as in memory, and no `t` column where the file had none.
#[test]
fn the_rate_and_the_channels_come_as_in_memory() {
    let d = dir("options");
    let input = d.join("task.csv");
    tidy(&input, 70_000, None);
    let text = std::fs::read_to_string(&input).unwrap();
    // the time column dropped, and one in ms
    let no_time: String = text
        .lines()
        .map(|l| l.split_once(',').unwrap().1.to_string() + "\n")
        .collect();
    let untimed = d.join("untimed.csv");
    std::fs::write(&untimed, no_time).unwrap();
    let ms: String = text
        .lines()
        .enumerate()
        .map(|(i, l)| {
            let rest = l.split_once(',').unwrap().1;
            if i == 0 {
                format!("time [ms],{rest}\n")
            } else {
                format!("{:.1},{rest}\n", (i - 1) as f64 * 0.5)
            }
        })
        .collect();
    let in_ms = d.join("ms.csv");
    std::fs::write(&in_ms, ms).unwrap();
    for (file, extra) in [
        (&untimed, &["--fs", "2000", "--channels", "TES"][..]),
        (&in_ms, &["--fs", "2000"][..]),
        (&in_ms, &["--fs", "1000", "--force-rate"][..]),
        (&in_ms, &["--channels", "TES,LES"][..]),
    ] {
        let (a, b) = (d.join("a.csv"), d.join("b.csv"));
        for (out, s) in [(&a, &[][..]), (&b, &["--stream"][..])] {
            let o = emg(file, out, &[extra, s].concat());
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        }
        let ((ha, ca), (hb, cb)) = (columns(&a), columns(&b));
        assert_eq!(ha, hb, "{}", file.display());
        assert_eq!(ca[0].len(), 70_000);
        for (x, y) in ca.iter().zip(&cb) {
            let rms = (x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).sqrt();
            let worst = x
                .iter()
                .zip(y)
                .map(|(p, q)| (p - q).abs())
                .fold(0.0, f64::max);
            assert!(worst <= 1e-12 * rms, "{}: {worst:e}", file.display());
        }
    }
    // every column says its unit (issue 38 case 8)
    assert_eq!(columns(&d.join("a.csv")).0, ["t", "TES [mV]", "LES [mV]"]);
    let o = emg(&untimed, &d.join("c.csv"), &["--stream"]);
    assert_eq!(o.status.code(), Some(2), "no time column and no --fs");
    std::fs::remove_dir_all(d).unwrap();
}

/// A Vicon Nexus export at 2000 Hz (10 sub frames of a 200 Hz camera, from
/// frame 7: the time origin is not 0) with two mV channels and one marker;
/// `bad` replaces one device row's text (0-based device row).
pub(crate) fn vicon(path: &Path, frames: usize, bad: Option<(usize, &str)>) {
    let mut text = String::from("Devices\n2000\n,,EMG,\nFrame,Sub Frame,LES,TES\n,,mV,mV\n");
    let mut s: u64 = 5;
    let mut u = || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    for i in 0..frames * 10 {
        let (f, sub) = (7 + i / 10, i % 10);
        match bad {
            Some((row, line)) if row == i => text.push_str(line),
            _ => text.push_str(&format!(
                "{f},{sub},{:.5},{:.5}",
                0.3 * u(),
                0.1 + 0.2 * u()
            )),
        }
        text.push('\n');
    }
    text.push_str("\nTrajectories\n200\n,,M1,,\nFrame,Sub Frame,X,Y,Z\n,,mm,mm,mm\n");
    for f in 0..frames {
        text.push_str(&format!("{},0,{:.3},1.000,2.000\n", 7 + f, f as f64 * 0.01));
    }
    std::fs::write(path, text).unwrap();
}

/// The outputs of `--stream` and of the in-memory command on `input` agree:
/// the same header and times, the values to 1e-12 of each column's RMS.
fn stream_agrees(input: &Path, d: &Path, extra: &[&str]) -> f64 {
    let (a, b) = (d.join("a.csv"), d.join("b.csv"));
    for (out, s) in [(&a, &[][..]), (&b, &["--stream"][..])] {
        let o = emg(input, out, &[extra, s].concat());
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let ((ha, ca), (hb, cb)) = (columns(&a), columns(&b));
    assert_eq!(ha, hb, "{}", input.display());
    assert_eq!(ca[0], cb[0], "{}: the time column", input.display());
    let mut worst: f64 = 0.0;
    for (x, y) in ca.iter().zip(&cb).skip(1) {
        assert_eq!(x.len(), y.len());
        let rms = (x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).sqrt();
        for (p, q) in x.iter().zip(y) {
            worst = worst.max((p - q).abs() / rms);
        }
    }
    assert!(worst < 1e-12, "{}: {worst:e}", input.display());
    worst
}

/// A Vicon export longer than two of its read blocks (~4 MB of lines each)
/// and the same trial as C3D (4 MB blocks of frames) and as MCAP (blocks of
/// 1000 samples, decoded in 4 MB batches): every stage streamed
/// as in memory, times from the first camera frame (frame 7), `--channels`
/// by component; and the stream's errors: a bad cell past the first block
/// named by line and column, a last frame cut short, with the earlier output
/// left as it was.
#[test]
fn vicon_c3d_and_mcap_stream_as_in_memory() {
    let d = dir("formats");
    let (csv, c3d) = (d.join("trial.csv"), d.join("trial.c3d"));
    let frames = 45_000; // 450 000 device rows, ~10 MB: three read blocks
    vicon(&csv, frames, None);
    let mcap = d.join("trial.mcap");
    for target in [&c3d, &mcap] {
        let o = Command::new(env!("CARGO_BIN_EXE_spinelab"))
            .args(["convert"])
            .arg(&csv)
            .arg(target)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let mut worst: f64 = 0.0;
    let names = [
        ["EMG - LES", "EMG - TES"],
        ["EMG.LES", "EMG.TES"],
        ["EMG - LES", "EMG - TES"],
    ];
    for (input, names) in [&csv, &c3d, &mcap].into_iter().zip(names) {
        for stage in ["bandpass", "rms"] {
            worst = worst.max(stream_agrees(input, &d, &["--stage", stage]));
        }
        let (h, c) = columns(&d.join("b.csv"));
        let unit = |n: &str| format!("{n} [mV]");
        assert_eq!(h, ["t".to_string(), unit(names[0]), unit(names[1])]);
        // (MCAP keeps time stamps in ns)
        assert!(
            (c[0][0] - 6.0 / 200.0).abs() < 1e-12,
            "frame 7 of a 200 Hz camera"
        );
        assert_eq!(c[0].len(), frames * 10);
        worst = worst.max(stream_agrees(input, &d, &["--channels", "TES"]));
        worst = worst.max(stream_agrees(input, &d, &["--fs", "2000"]));
    }
    // real files: a Nexus export and its C3D (38 analog channels, force
    // plates among them)
    if let Some(real) = crate::common::real_data() {
        for f in ["pyomeca/analogs.csv", "pyomeca/markers_analogs.c3d"] {
            for stage in ["bandpass", "rms"] {
                worst = worst.max(stream_agrees(&real.join(f), &d, &["--stage", stage]));
            }
        }
    }
    println!(
        "--stream vs in memory, Vicon CSV, C3D and MCAP: largest |difference| {worst:.1e} of the column's RMS"
    );

    let out = d.join("out.csv");
    std::fs::write(&out, "an earlier output\n").unwrap();
    // row 250 000 is line 250 006 (five header lines before the first row)
    let bad = d.join("bad.csv");
    vicon(&bad, frames, Some((250_000, "25007,0,0.1,x")));
    let o = emg(&bad, &out, &["--stream"]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("bad.csv:250006:4"), "{err}");
    // the last camera frame with 3 of its 10 sub frames
    let text = std::fs::read_to_string(&csv).unwrap();
    let cut = d.join("cut.csv");
    let (devices, rest) = text.split_once("\n\n").unwrap();
    let keep = devices.lines().count() - 7;
    let head: Vec<&str> = devices.lines().take(keep).collect();
    std::fs::write(&cut, head.join("\n") + "\n\n" + rest).unwrap();
    let o = emg(&cut, &out, &["--stream"]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("3 of 10 sub frames"), "{err}");
    assert_eq!(
        std::fs::read_to_string(&out).unwrap(),
        "an earlier output\n"
    );
    std::fs::remove_dir_all(d).unwrap();
}

/// The device section read a block at a time gives the whole-file reader's
/// channels bit for bit, with its names, units, rate and start time: on the
/// real Nexus export of `../shared/data/real` (no trajectories: the camera
/// rate from the sub frames) and on a fixture trial; and a trial cut inside
/// its device rows gives the stream the whole-file reader's error.
#[test]
fn the_device_stream_gives_the_whole_file_readers_channels_and_errors() {
    use spinelab::ingest::vicon_csv::{self, DeviceStream, ViconOptions};
    let opts = ViconOptions::default();
    let streamed = |path: &Path| -> Result<spinelab::model::Signal, String> {
        let mut s = DeviceStream::open(path, &opts)
            .map_err(|e| e.to_string())?
            .expect("a device section");
        let mut h = s.header();
        while let Some(b) = s.next_block().map_err(|e| e.to_string())? {
            for (c, v) in h.channels.iter_mut().zip(b) {
                c.data.extend(v);
            }
            h.start_s = s.start_s();
        }
        Ok(h)
    };
    let whole = |path: &Path| -> Result<spinelab::model::Signal, String> {
        let v = vicon_csv::read(path, &opts).map_err(|e| e.to_string())?;
        Ok(v.signal().expect("a device section"))
    };
    let fixture = crate::common::root().join("fixtures/study-small/S01/exo_8kg_1.csv");
    let mut files = vec![fixture.clone()];
    if let Some(real) = crate::common::real_data() {
        files.push(real.join("pyomeca/analogs.csv"));
    }
    for f in &files {
        let (a, b) = (whole(f).unwrap(), streamed(f).unwrap());
        assert_eq!(
            (a.rate_hz, a.start_s),
            (b.rate_hz, b.start_s),
            "{}",
            f.display()
        );
        assert_eq!(a.channels.len(), b.channels.len());
        for (x, y) in a.channels.iter().zip(&b.channels) {
            assert_eq!(
                (&x.name, &x.component, &x.unit),
                (&y.name, &y.component, &y.unit)
            );
            let same = x.data.len() == y.data.len()
                && x.data
                    .iter()
                    .zip(&y.data)
                    .all(|(p, q)| p.to_bits() == q.to_bits());
            assert!(same, "{}: {}", f.display(), x.name);
        }
    }
    // cuts inside the device rows (the trajectories kept): the same error
    let text = std::fs::read_to_string(&fixture).unwrap();
    let (devices, rest) = text.split_once("\r\n\r\n").unwrap();
    let d = dir("device-cuts");
    let cut_file = d.join("cut.csv");
    for cut in (40..devices.len()).step_by(devices.len() / 23) {
        std::fs::write(&cut_file, format!("{}\r\n\r\n{rest}", &devices[..cut])).unwrap();
        let (a, b) = (
            whole(&cut_file).map(|_| ()),
            streamed(&cut_file).map(|_| ()),
        );
        assert_eq!(a, b, "cut at byte {cut}");
    }
    std::fs::remove_dir_all(d).unwrap();
}
