//! `spinelab convert --stream` (the analog channels of a recording of any
//! length, block by block, into MCAP) against `convert` on the same file:
//! the same bytes, MCAP and C3D, from a tidy CSV, a Vicon Nexus CSV, a C3D
//! and an MCAP file longer than several read blocks; and what it refuses (a
//! file that also holds markers) or stops on (a bad row past the first
//! block), never leaving an output behind.

use std::collections::BTreeMap;
use std::path::Path;
use std::process::{Command, Output};

use crate::emg_stream::{dir, tidy, vicon};

fn convert(input: &Path, out: &Path, extra: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_spinelab"))
        .arg("convert")
        .arg(input)
        .arg(out)
        .args(extra)
        .output()
        .unwrap()
}

/// `convert --stream` writes what `convert` writes, as MCAP and as C3D:
/// the same bytes.
fn same_as_in_memory(input: &Path, d: &Path) {
    for ext in ["mcap", "c3d"] {
        let (a, b) = (d.join(format!("a.{ext}")), d.join(format!("b.{ext}")));
        for (out, extra) in [(&a, &["--force"][..]), (&b, &["--force", "--stream"][..])] {
            let o = convert(input, out, extra);
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        }
        let (x, y) = (std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
        assert!(x == y, "{}: the streamed {ext} differs", input.display());
    }
}

/// A one-line error (exit 2) containing `expected`, and no `out` written.
fn refused(input: &Path, out: &Path, expected: &str) {
    let o = convert(input, out, &["--stream"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains(expected), "{err}");
    assert!(!out.exists(), "{}", out.display());
}

/// The Vicon export without its trajectories section.
fn devices_only(with_markers: &Path, out: &Path) {
    let text = std::fs::read_to_string(with_markers).unwrap();
    let (devices, _) = text.split_once("\n\nTrajectories").unwrap();
    std::fs::write(out, format!("{devices}\n")).unwrap();
}

/// Byte-identical output from the four formats, analog channels only: a
/// tidy CSV (150 000 rows, three read blocks), a Vicon device section
/// (300 000 rows, from camera frame 7: the start is not 0), that trial as
/// C3D and as MCAP, and the real Nexus export (40 channels).
#[test]
fn the_stream_writes_the_same_mcap_as_the_whole_file_conversion() {
    let d = dir("convert");
    let t = d.join("tidy.csv");
    tidy(&t, 150_000, None);
    same_as_in_memory(&t, &d);
    let (with, csv) = (d.join("with.csv"), d.join("trial.csv"));
    vicon(&with, 30_000, None);
    devices_only(&with, &csv);
    same_as_in_memory(&csv, &d);
    for ext in ["c3d", "mcap"] {
        let other = d.join(format!("trial.{ext}"));
        let o = convert(&csv, &other, &[]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        same_as_in_memory(&other, &d);
    }
    if let Some(real) = crate::common::real_data() {
        same_as_in_memory(&real.join("pyomeca/analogs.csv"), &d);
    }
    std::fs::remove_dir_all(d).unwrap();
}

/// An MCAP file whose marker channel is declared after its first EMG block
/// (the first pass stops there): the end of the stream finds it.
fn late_markers(path: &Path) {
    use spinelab::ingest::mcap::profile;
    let mut w = ::mcap::WriteOptions::new()
        .create(std::io::BufWriter::new(
            std::fs::File::create(path).unwrap(),
        ))
        .unwrap();
    let trial = BTreeMap::from([("time_origin_ns".to_string(), "0".to_string())]);
    w.write_metadata(&::mcap::records::Metadata {
        name: profile::TRIAL_METADATA.into(),
        metadata: trial,
    })
    .unwrap();
    let mut message = |schema: &str, topic: &str, body: &str, t: u64| {
        let s = w.add_schema(schema, "jsonschema", b"{}").unwrap();
        let md = BTreeMap::from([("rate_hz".to_string(), "100".to_string())]);
        let ch = w.add_channel(s, topic, "json", &md).unwrap();
        let h = ::mcap::records::MessageHeader {
            channel_id: ch,
            sequence: 0,
            log_time: t,
            publish_time: t,
        };
        w.write_to_known_channel(&h, body.as_bytes()).unwrap();
    };
    let emg =
        r#"{"t0_ns":0,"rate_hz":2000,"unit":"V","channels":["LES"],"samples":[[0.1,0.2,0.3]]}"#;
    message(profile::EMG_SCHEMA, "/emg", emg, 0);
    let m = r#"{"frame":1,"unit":"m","markers":{"M1":[0,0,1]}}"#;
    message(profile::MARKERS_SCHEMA, "/markers", m, 0);
    w.finish().unwrap();
}

/// What the stream would drop is refused, in one line, with no output:
/// trajectories in a Vicon export, points in a C3D, marker columns in a
/// tidy CSV, a marker stream in an MCAP file (declared before or after the
/// first EMG block); and a bad row past the first block names its line,
/// leaving the earlier output as it was.
#[test]
fn what_the_stream_would_drop_or_cannot_write_is_refused() {
    let d = dir("convert-refused");
    let out = d.join("out.mcap");
    let with = d.join("with.csv");
    vicon(&with, 2_000, None);
    refused(&with, &out, "holds a trajectories (marker) section besides");
    let (c3d, mcap) = (d.join("with.c3d"), d.join("with.mcap"));
    for f in [&c3d, &mcap] {
        assert!(convert(&with, f, &[]).status.success());
    }
    refused(&c3d, &out, "holds 1 point (marker) besides");
    refused(&mcap, &out, "holds a marker stream (`/markers`) besides");
    let late = d.join("late.mcap");
    late_markers(&late);
    refused(&late, &out, "holds a marker stream (`/markers`) besides");
    let t = d.join("markers.csv");
    std::fs::write(
        &t,
        "time,LES [mV],M1_x,M1_y,M1_z\n0,1,0,0,0\n0.0005,2,0,0,0\n",
    )
    .unwrap();
    refused(&t, &out, "holds 1 marker (`_x/_y/_z` columns) besides");
    // a bad row in the third read block
    let bad = d.join("bad.csv");
    tidy(&bad, 150_000, Some((140_000, "70.0000,0.1,oops")));
    std::fs::write(&out, "an earlier output\n").unwrap();
    let o = convert(&bad, &out, &["--stream", "--force"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("bad.csv:140002:3"), "{err}");
    assert_eq!(
        std::fs::read_to_string(&out).unwrap(),
        "an earlier output\n"
    );
    let staged = std::fs::read_dir(&d)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().starts_with(".out.mcap.tmp"))
        .count();
    assert_eq!(staged, 0, "a staged file was left behind");
    std::fs::remove_dir_all(d).unwrap();
}
