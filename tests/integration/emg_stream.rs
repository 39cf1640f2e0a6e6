//! `spinelab emg --stream` (a tidy CSV block by block, in bounded memory)
//! against the in-memory command on the same file: every stage, files longer
//! than two read blocks (so that block ends fall inside the filter's settling
//! and the RMS window), and the errors of rows past the first block.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Rows of the test file: more than two blocks of `emg_stream::BLOCK`.
const ROWS: usize = 150_000;

fn dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("spinelab-stream-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A tidy CSV at 2000 Hz with a time column and two mV channels: noise
/// bursts on an offset, one channel nearly silent for a stretch (the RMS's
/// small values). `bad` replaces one row's text.
fn tidy(path: &Path, rows: usize, bad: Option<(usize, &str)>) {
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
    // a format that is read whole
    let vicon = crate::common::root().join("fixtures/study-small/S01/exo_8kg_1.csv");
    let o = emg(&vicon, &out, &["--stream"]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("--stream") && err.contains("tidy CSV"),
        "{err}"
    );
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
    assert_eq!(columns(&d.join("a.csv")).0, ["t", "TES", "LES"]);
    let o = emg(&untimed, &d.join("c.csv"), &["--stream"]);
    assert_eq!(o.status.code(), Some(2), "no time column and no --fs");
    std::fs::remove_dir_all(d).unwrap();
}
