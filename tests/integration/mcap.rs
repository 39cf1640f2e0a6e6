//! MCAP: the official conformance inputs and real ROS 2 bags through `inspect`,
//! truncation and corruption, the JSON profile written and read back, and the
//! reading rules' errors.

use std::collections::{BTreeMap, BTreeSet};
use std::io::Cursor;
use std::path::{Path, PathBuf};

use serde_json::Value;
use spinelab::ingest::ErrorKind;
use spinelab::ingest::mcap::{self as smcap, Role, profile, write as mcap_write};
use spinelab::model::{Channel, Markers, Signal};
use spinelab::units::Unit;

use crate::common::{Lcg, real_data};

fn mcaps_under(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            mcaps_under(&p, out);
        } else if p.extension().is_some_and(|x| x == "mcap") {
            out.push(p);
        }
    }
}

/// (messages, distinct schema ids, distinct channel ids) of an expected listing.
fn expected_counts(json: &Path) -> (u64, usize, usize) {
    let v: Value = serde_json::from_str(&std::fs::read_to_string(json).unwrap()).unwrap();
    let (mut messages, mut schemas, mut channels) = (0, BTreeSet::new(), BTreeSet::new());
    for r in v["records"].as_array().unwrap() {
        let id = || {
            r["fields"]
                .as_array()
                .unwrap()
                .iter()
                .find(|f| f[0] == "id")
                .map(|f| f[1].as_str().unwrap().to_string())
                .unwrap()
        };
        match r["type"].as_str().unwrap() {
            "Message" => messages += 1,
            "Schema" => {
                schemas.insert(id());
            }
            "Channel" => {
                channels.insert(id());
            }
            _ => {}
        }
    }
    (messages, schemas.len(), channels.len())
}

#[test]
fn conformance_files_inspect_with_the_expected_counts() {
    let Some(real) = real_data() else { return };
    let mut files = Vec::new();
    mcaps_under(&real.join("mcap-conformance"), &mut files);
    files.sort();
    assert_eq!(files.len(), 416);
    let (mut messages, mut schemas, mut channels) = (0, 0, 0);
    for f in &files {
        let info = smcap::inspect(f).unwrap_or_else(|e| panic!("{e}"));
        let want = expected_counts(&f.with_extension("json"));
        let got = (info.message_count, info.schema_count, info.channel_count);
        assert_eq!(got, want, "{}", f.display());
        let per_channel: u64 = info.channels.iter().map(|c| c.message_count).sum();
        assert_eq!(per_channel, info.message_count, "{}", f.display());
        messages += got.0;
        schemas += got.1;
        channels += got.2;
    }
    println!(
        "conformance: {} files, {messages} messages, {schemas} schemas, {channels} channels, all as expected",
        files.len()
    );
}

#[test]
fn truncated_conformance_files_always_fail_with_the_offset() {
    let Some(real) = real_data() else { return };
    let mut files = Vec::new();
    mcaps_under(&real.join("mcap-conformance"), &mut files);
    files.sort();
    let mut cuts = 0;
    for f in &files {
        let bytes = std::fs::read(f).unwrap();
        // every offset of every fourth file, every 7th offset of the others
        let step = if cuts % 4 == 0 { 1 } else { 7 };
        for n in (0..bytes.len()).step_by(step) {
            let r = std::panic::catch_unwind(|| {
                smcap::inspect_from(Cursor::new(&bytes[..n]), n as u64, f)
            });
            match r {
                Ok(Err(e)) => {
                    let msg = e.to_string();
                    assert!(matches!(e.kind, ErrorKind::McapCorrupt { .. }), "{msg}");
                    assert!(msg.contains(&format!("of {n}:")), "{msg}");
                }
                Ok(Ok(_)) => panic!(
                    "{} cut at {n} of {} read as whole",
                    f.display(),
                    bytes.len()
                ),
                Err(_) => panic!("{} cut at {n}: panic", f.display()),
            }
            cuts += 1;
        }
    }
    println!(
        "truncation: {cuts} cuts of {} files, all errors",
        files.len()
    );
}

#[test]
fn corrupted_conformance_files_never_panic() {
    let Some(real) = real_data() else { return };
    let mut files = Vec::new();
    mcaps_under(&real.join("mcap-conformance"), &mut files);
    files.sort();
    let (mut runs, mut errors) = (0, 0);
    let mut rng = Lcg(7);
    for f in &files {
        let bytes = std::fs::read(f).unwrap();
        for _ in 0..8 {
            let mut b = bytes.clone();
            for _ in 0..3 {
                let s = rng.next_u64();
                let i = (s >> 33) as usize % b.len();
                b[i] ^= 1 << ((s >> 29) % 8);
            }
            let r = std::panic::catch_unwind(|| {
                smcap::inspect_from(Cursor::new(&b), b.len() as u64, f)
            });
            match r {
                Ok(Err(_)) => errors += 1,
                Ok(Ok(_)) => {}
                Err(_) => panic!("{}: panic on a corrupted copy", f.display()),
            }
            runs += 1;
        }
    }
    println!("corruption: {runs} corrupted copies, {errors} errors, 0 panics");
    assert!(errors > runs / 4);
}

/// Per-topic message counts of a rosbag2 `metadata.yaml` (its
/// `topics_with_message_count` list), with each topic's serialization format.
fn bag_topics(yaml: &str) -> BTreeMap<String, (u64, String)> {
    let section = yaml.split("topics_with_message_count:").nth(1).unwrap();
    let mut out = BTreeMap::new();
    let mut item: Vec<&str> = Vec::new();
    let mut flush = |item: &mut Vec<&str>| {
        let get = |key: &str| {
            item.iter()
                .find_map(|l| l.trim().trim_start_matches("- ").strip_prefix(key))
                .map(|v| v.trim().to_string())
        };
        if let (Some(name), Some(count)) = (get("name:"), get("message_count:")) {
            let fmt = get("serialization_format:").unwrap_or_default();
            out.insert(name, (count.parse().unwrap(), fmt));
        }
        item.clear();
    };
    for line in section.lines() {
        let t = line.trim_start();
        if t.starts_with("- message_count:") || t.starts_with("- topic_metadata:") {
            flush(&mut item);
        }
        if !line.starts_with(' ') && !line.is_empty() && !t.starts_with('-') {
            break;
        }
        item.push(line);
    }
    flush(&mut item);
    out
}

#[test]
fn ros2_bags_inspect_as_their_metadata_says() {
    let Some(real) = real_data() else { return };
    let bags = real.join("rosbag2");
    let mut checked = 0;
    for dir in [
        "talker",
        "cdr_test",
        "wrong_rmw_test",
        "convert_a",
        "test_bag_for_seek",
        "bag_with_topics_and_service_events",
    ] {
        let d = bags.join(dir);
        let yaml = std::fs::read_to_string(d.join("metadata.yaml")).unwrap();
        let want = bag_topics(&yaml);
        let mut files = Vec::new();
        mcaps_under(&d, &mut files);
        let mut got: BTreeMap<String, (u64, String)> = BTreeMap::new();
        for f in &files {
            let info = smcap::inspect(f).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(info.profile, "ros2", "{}", f.display());
            for c in info.channels {
                let e = got
                    .entry(c.topic.clone())
                    .or_insert((0, c.message_encoding.clone()));
                e.0 += c.message_count;
                // none of these is a marker stream: all listed and skipped
                assert_eq!(c.role, Role::Unknown);
            }
        }
        for (topic, (n, fmt)) in &want {
            let g = got
                .get(topic)
                .unwrap_or_else(|| panic!("{dir}: {topic} missing"));
            assert_eq!(g.0, *n, "{dir} {topic}");
            if !fmt.is_empty() {
                assert_eq!(&g.1, fmt, "{dir} {topic}");
            }
            checked += 1;
        }
    }
    // the split bag: three files, no metadata.yaml
    let mut total = 0;
    for k in 0..3 {
        let f = bags.join(format!("multiple_files/multiple_files_{k}.mcap"));
        total += smcap::inspect(&f).unwrap().message_count;
    }
    assert_eq!(total, 1324 + 1324 + 529);
    // the Statistics record of only_topics.mcap undercounts; the records do not
    let o = smcap::inspect(&bags.join("only_topics.mcap")).unwrap();
    assert_eq!((o.schema_count, o.channel_count), (3, 3));
    println!("rosbag2: {checked} topics' counts as metadata.yaml says; split bag {total} messages");
}

fn demo_trial() -> (Signal, Markers) {
    let n = 4000;
    let emg = Signal {
        rate_hz: 2000.0,
        start_s: 0.0,
        channels: ["TES", "LES", "RA"]
            .iter()
            .enumerate()
            .map(|(c, name)| Channel {
                description: String::new(),
                name: name.to_string(),
                component: name.to_string(),
                unit: Unit::volt(),
                data: (0..n)
                    .map(|i| ((i * (c + 3)) as f64 * 0.013).sin() * 1.234567e-4 + 1e-7 / 3.0)
                    .collect(),
            })
            .collect(),
    };
    let frames = 400;
    let mut positions: Vec<Vec<[f64; 3]>> = (0..2)
        .map(|m| {
            (0..frames)
                .map(|f| {
                    [
                        0.1 * m as f64 + f as f64 * 1e-4 / 3.0,
                        -0.80341,
                        1.2209 + m as f64,
                    ]
                })
                .collect()
        })
        .collect();
    positions[1][17] = [f64::NAN; 3];
    let markers = Markers {
        descriptions: Vec::new(),
        events: Vec::new(),
        rate_hz: 200.0,
        first_frame: 1,
        start_s: 0.0,
        names: vec!["T12".into(), "S1".into()],
        positions,
    };
    (emg, markers)
}

/// An MCAP file with EMG blocks of `emg` on `/emg`, each `(first sample,
/// samples, t0_ns)`, values written as given but labelled `unit`.
fn write_emg_blocks(
    path: &Path,
    opts: ::mcap::WriteOptions,
    emg: &Signal,
    blocks: &[(usize, usize, u64)],
    unit: &str,
) {
    write_emg_blocks_between(path, opts, emg, blocks, unit, [None, None]);
}

/// [`write_emg_blocks`] with a `spinelab.trial` record of `time_origin_ns`
/// before the messages and one after them (each when given).
fn write_emg_blocks_between(
    path: &Path,
    opts: ::mcap::WriteOptions,
    emg: &Signal,
    blocks: &[(usize, usize, u64)],
    unit: &str,
    origins: [Option<u64>; 2],
) {
    let trial = |origin: u64| ::mcap::records::Metadata {
        name: profile::TRIAL_METADATA.into(),
        metadata: BTreeMap::from([("time_origin_ns".to_string(), origin.to_string())]),
    };
    let mut w = opts
        .create(std::io::BufWriter::new(
            std::fs::File::create(path).unwrap(),
        ))
        .unwrap();
    let schema = w
        .add_schema(profile::EMG_SCHEMA, "jsonschema", b"{}")
        .unwrap();
    let ch = w
        .add_channel(schema, "/emg", "json", &BTreeMap::new())
        .unwrap();
    if let Some(o) = origins[0] {
        w.write_metadata(&trial(o)).unwrap();
    }
    for (k, &(start, len, t0)) in blocks.iter().enumerate() {
        let samples: Vec<&[f64]> = emg
            .channels
            .iter()
            .map(|c| &c.data[start..start + len])
            .collect();
        let body = serde_json::json!({"t0_ns": t0, "rate_hz": emg.rate_hz, "unit": unit, "channels": ["TES", "LES", "RA"], "samples": samples});
        let h = ::mcap::records::MessageHeader {
            channel_id: ch,
            sequence: k as u32,
            log_time: t0,
            publish_time: t0,
        };
        w.write_to_known_channel(&h, &serde_json::to_vec(&body).unwrap())
            .unwrap();
    }
    if let Some(o) = origins[1] {
        w.write_metadata(&trial(o)).unwrap();
    }
    w.finish().unwrap();
}

fn write_tmp(name: &str, s: Option<&Signal>, m: Option<&Markers>, block: usize) -> PathBuf {
    let path =
        std::env::temp_dir().join(format!("spinelab-mcap-{}-{name}.mcap", std::process::id()));
    let f = std::fs::File::create(&path).unwrap();
    let meta = mcap_write::WriteMeta {
        trial: BTreeMap::from([("subject".into(), "S01".into())]),
        block,
    };
    mcap_write::write(std::io::BufWriter::new(f), s, m, &meta).unwrap();
    path
}

fn same_bits(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

#[test]
fn the_json_profile_reads_back_bit_for_bit() {
    let (emg, markers) = demo_trial();
    let path = write_tmp("roundtrip", Some(&emg), Some(&markers), 333);
    let t = profile::read(&path).unwrap();
    let s = t.signal.unwrap();
    assert_eq!((s.rate_hz, s.start_s), (2000.0, 0.0));
    for (a, b) in s.channels.iter().zip(&emg.channels) {
        assert_eq!(a.name, b.name);
        assert!(same_bits(&a.data, &b.data), "{}", a.name);
    }
    let m = t.markers.unwrap();
    assert_eq!((m.rate_hz, m.first_frame, m.start_s), (200.0, 1, 0.0));
    assert_eq!(m.names, markers.names);
    for (a, b) in m.positions.iter().zip(&markers.positions) {
        let fa: Vec<f64> = a.iter().flatten().copied().collect();
        let fb: Vec<f64> = b.iter().flatten().copied().collect();
        assert!(
            fa.iter()
                .zip(&fb)
                .all(|(x, y)| x.to_bits() == y.to_bits() || (x.is_nan() && y.is_nan()))
        );
    }
    assert_eq!(t.metadata["subject"], "S01");
    // what inspect says of it
    let info = smcap::inspect(&path).unwrap();
    assert_eq!(info.profile, "spinelab");
    let roles: Vec<Role> = info.channels.iter().map(|c| c.role).collect();
    assert_eq!(roles, vec![Role::Markers, Role::Emg]);
    assert_eq!(info.channels[0].message_count, 400);
    assert_eq!(info.channels[1].message_count, 4000_u64.div_ceil(333));
    std::fs::remove_file(path).unwrap();
}

/// The trial reader opens the chunks on the pool, away from the scanner:
/// a flipped bit inside a chunk's compressed records fails its
/// decompression or CRC before any of its records is used, a cut anywhere
/// fails with the offset, and neither panics.
#[test]
fn corrupt_and_cut_chunks_are_errors_with_the_offset() {
    let (emg, markers) = demo_trial();
    let path = write_tmp("corrupt", Some(&emg), Some(&markers), 333);
    let bytes = std::fs::read(&path).unwrap();
    std::fs::remove_file(&path).unwrap();
    let n = bytes.len();
    let read = |b: &[u8]| {
        std::panic::catch_unwind(|| profile::read_in(Cursor::new(b), b.len() as u64, &path))
            .unwrap_or_else(|_| panic!("panic"))
    };
    let corrupt = |e: &spinelab::ingest::IngestError, len: usize| {
        let msg = e.to_string();
        assert!(matches!(e.kind, ErrorKind::McapCorrupt { .. }), "{msg}");
        assert!(msg.contains(&format!("of {len}:")), "{msg}");
    };
    // the middle third of the file is chunk payload (zstd-compressed JSON)
    for k in 0..64 {
        let at = n / 3 + k * (n / 3) / 64;
        for bit in [0, 5] {
            let mut b = bytes.clone();
            b[at] ^= 1 << bit;
            corrupt(&read(&b).unwrap_err(), n);
        }
    }
    for cut in (0..n).step_by(n / 97) {
        corrupt(&read(&bytes[..cut]).unwrap_err(), cut);
    }
    assert!(read(&bytes).is_ok());
}

#[test]
fn emg_blocks_that_overlap_or_leave_a_hole_name_the_topic_and_time() {
    let (emg, _) = demo_trial();
    // the second of two 1 s blocks starts 10 ms early, then 10 ms late
    for (shift, words) in [(-0.01, "overlaps"), (0.01, "leaves a hole")] {
        let path = std::env::temp_dir().join(format!(
            "spinelab-mcap-{}-hole{shift}.mcap",
            std::process::id()
        ));
        let t1 = (1.0 + shift) * 1e9;
        let blocks = [
            (0, 2000, 5_000_000_000),
            (2000, 2000, t1 as u64 + 5_000_000_000),
        ];
        write_emg_blocks(&path, ::mcap::WriteOptions::new(), &emg, &blocks, "V");
        let e = profile::read(&path).unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.contains("topic `/emg` at t = 1.01") || msg.contains("topic `/emg` at t = 0.99"),
            "{msg}"
        );
        assert!(msg.contains(words), "{msg}");
        std::fs::remove_file(path).unwrap();
    }
}

/// An MCAP file of hand-written `/markers` messages, `(log time ns, body)`,
/// on a channel whose metadata gives `rate_hz`.
fn write_marker_messages(
    path: &Path,
    rate_hz: &str,
    messages: impl IntoIterator<Item = (u64, Vec<u8>)>,
) {
    let mut w = ::mcap::WriteOptions::new()
        .create(std::io::BufWriter::new(
            std::fs::File::create(path).unwrap(),
        ))
        .unwrap();
    let schema = w
        .add_schema(profile::MARKERS_SCHEMA, "jsonschema", b"{}")
        .unwrap();
    let md = BTreeMap::from([("rate_hz".into(), rate_hz.into())]);
    let ch = w.add_channel(schema, "/markers", "json", &md).unwrap();
    for (seq, (t, body)) in messages.into_iter().enumerate() {
        let h = ::mcap::records::MessageHeader {
            channel_id: ch,
            sequence: seq as u32,
            log_time: t,
            publish_time: t,
        };
        w.write_to_known_channel(&h, &body).unwrap();
    }
    w.finish().unwrap();
}

#[test]
fn jittering_frames_and_foreign_schemas_are_errors() {
    let path =
        std::env::temp_dir().join(format!("spinelab-mcap-{}-jitter.mcap", std::process::id()));
    // frame 6 comes 4 ms late
    write_marker_messages(
        &path,
        "100",
        (0..10u64).map(|f| {
            let t = 1_000_000_000 + f * 10_000_000 + if f == 6 { 4_000_000 } else { 0 };
            let body = format!(
                "{{\"frame\": {}, \"unit\": \"mm\", \"markers\": {{\"T12\": [1, 2, 3]}}}}",
                f + 1
            );
            (t, body.into_bytes())
        }),
    );
    let msg = profile::read(&path).unwrap_err().to_string();
    assert!(msg.contains("topic `/markers` at t = 0.064000 s"), "{msg}");
    assert!(
        msg.contains("frame interval is 14.000 ms, expected 10.000 ms"),
        "{msg}"
    );
    std::fs::remove_file(&path).unwrap();

    // a schema that is not ours on /markers
    let mut w = ::mcap::WriteOptions::new()
        .create(std::io::BufWriter::new(
            std::fs::File::create(&path).unwrap(),
        ))
        .unwrap();
    let schema = w
        .add_schema("mocap_msgs/msg/Markers", "ros2msg", b"int32 x")
        .unwrap();
    let ch = w
        .add_channel(schema, "/markers", "cdr", &BTreeMap::new())
        .unwrap();
    let h = ::mcap::records::MessageHeader {
        channel_id: ch,
        sequence: 0,
        log_time: 0,
        publish_time: 0,
    };
    w.write_to_known_channel(&h, &[0, 1, 0, 0]).unwrap();
    w.finish().unwrap();
    drop(w);
    let e = profile::read(&path).unwrap_err();
    assert!(matches!(e.kind, ErrorKind::McapSchema { .. }));
    assert!(
        e.to_string().contains("schema `mocap_msgs/msg/Markers`"),
        "{e}"
    );
    std::fs::remove_file(&path).unwrap();
}

#[test]
fn a_ros2_markers_file_from_the_python_writer_reads_back_its_values() {
    // fixtures/mcap/ros2_markers.mcap: written by tools/ros2_markers_fixture.py
    // (Python mcap + mcap-ros2-support), values in ros2_markers.json
    let dir = crate::common::root().join("fixtures/mcap");
    let want: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("ros2_markers.json")).unwrap())
            .unwrap();
    let t = profile::read(&dir.join("ros2_markers.mcap")).unwrap();
    assert!(t.signal.is_none());
    let m = t.markers.unwrap();
    assert_eq!(m.rate_hz, 100.0);
    assert_eq!(m.first_frame, 301);
    assert_eq!(m.start_s, 0.0);
    assert_eq!(m.names, vec!["T12", "S1"]);
    let frames = want["frames"].as_array().unwrap();
    assert_eq!(m.frames(), frames.len());
    let mut checked = 0;
    for (f, fr) in frames.iter().enumerate() {
        for (k, name) in m.names.iter().enumerate() {
            match fr["markers"].get(name) {
                Some(p) => {
                    let p: Vec<f64> = p
                        .as_array()
                        .unwrap()
                        .iter()
                        .map(|v| v.as_f64().unwrap())
                        .collect();
                    assert_eq!(m.positions[k][f].to_vec(), p, "frame {f} {name}");
                    checked += 1;
                }
                None => assert!(
                    m.positions[k][f].iter().all(|v| v.is_nan()),
                    "gap {f} {name}"
                ),
            }
        }
    }
    assert_eq!(checked, 39);
    let info = smcap::inspect(&dir.join("ros2_markers.mcap")).unwrap();
    assert_eq!(info.skipped_topics, vec!["/chatter"]);
    assert_eq!(info.channels[0].role, Role::Ros2Markers);
}

#[test]
fn a_study_converted_to_mcap_gives_the_same_tables_to_the_byte() {
    let fixture = crate::common::root().join("fixtures/study-small");
    let files = crate::common::study_files(&fixture);
    let n_csv = files
        .iter()
        .filter(|(p, _)| p.extension().is_some_and(|e| e == "csv"))
        .count();
    let mcap_files = spinelab::run::convert::study_to_mcap(files).unwrap();
    assert_eq!(
        mcap_files
            .iter()
            .filter(|(p, _)| p.extension().is_some_and(|e| e == "mcap"))
            .count(),
        n_csv
    );
    let tmp = std::env::temp_dir().join(format!("spinelab-mcap-study-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    let study = tmp.join("study");
    spinelab::run::write_files(&study, &mcap_files).unwrap();
    let run = crate::common::run_quiet;
    run(&fixture, &tmp.join("out-csv"));
    run(&study, &tmp.join("out-mcap"));
    let mut compared = 0;
    for e in std::fs::read_dir(tmp.join("out-csv/tables")).unwrap() {
        let p = e.unwrap().path();
        let other = tmp.join("out-mcap/tables").join(p.file_name().unwrap());
        assert_eq!(
            std::fs::read(&p).unwrap(),
            std::fs::read(&other).unwrap(),
            "{}",
            p.display()
        );
        compared += 1;
    }
    assert!(compared >= 5);
    println!("CSV and MCAP study: {compared} tables byte-identical");
    std::fs::remove_dir_all(&tmp).unwrap();
}

#[test]
fn mcap_trials_the_pattern_does_not_name_say_what_they_are() {
    use spinelab::model::TrialKind;
    use spinelab::pipeline::Pipeline;
    use spinelab::run::convert::to_mcap;
    let dir = std::env::temp_dir().join(format!("spinelab-mcap-session-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(
        dir.join("session.toml"),
        "subject = \"S07\"\nmass_kg = 70\nheight_m = 1.75\n",
    )
    .unwrap();
    let (emg, markers) = demo_trial();
    let md = |pairs: &[(&str, &str)]| -> BTreeMap<String, String> {
        pairs
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect()
    };
    let write = |name: &str, m: BTreeMap<String, String>| {
        std::fs::write(
            dir.join(name),
            to_mcap(Some(&emg), Some(&markers), m).unwrap(),
        )
        .unwrap();
    };
    write(
        "max_effort.mcap",
        md(&[
            ("subject", "S07"),
            ("kind", "mvc"),
            ("muscles", "TES, LES,RA"),
        ]),
    );
    write(
        "lift_a.mcap",
        md(&[
            ("subject", "S07"),
            ("kind", "trial"),
            ("exo", "true"),
            ("load_kg", "8"),
            ("repetition", "2"),
        ]),
    );
    // a record without `kind` (as `spinelab convert` writes): skipped
    write("notes.mcap", BTreeMap::new());
    let s = spinelab::ingest::session::load_session(&dir, &Pipeline::default().session_rules())
        .unwrap();
    assert_eq!(s.trials.len(), 1);
    let t = &s.trials[0];
    assert_eq!(
        (t.id.as_str(), t.exo, t.load_kg, t.repetition),
        ("lift_a", true, 8.0, 2)
    );
    assert_eq!(s.mvc.len(), 1);
    assert_eq!(
        s.mvc[0].kind,
        TrialKind::Mvc {
            muscles: vec!["TES".into(), "LES".into(), "RA".into()]
        }
    );
    // a record for another subject is an error that says so
    write(
        "other.mcap",
        md(&[
            ("subject", "S08"),
            ("kind", "trial"),
            ("exo", "false"),
            ("load_kg", "0"),
            ("repetition", "1"),
        ]),
    );
    let e = spinelab::ingest::session::load_session(&dir, &Pipeline::default().session_rules())
        .unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.contains("other.mcap") && msg.contains("subject `S08`, but the session is `S07`"),
        "{msg}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn uncompressed_lz4_and_zstd_chunks_with_or_without_a_summary_read_alike() {
    let (emg, _) = demo_trial();
    let mut seen = Vec::new();
    for compression in [
        None,
        Some(::mcap::Compression::Lz4),
        Some(::mcap::Compression::Zstd),
    ] {
        for summary in [true, false] {
            let path = std::env::temp_dir().join(format!(
                "spinelab-mcap-{}-{compression:?}-{summary}.mcap",
                std::process::id()
            ));
            let opts = ::mcap::WriteOptions::new()
                .compression(compression)
                .chunk_size(Some(64 << 10))
                .emit_summary_records(summary)
                .emit_summary_offsets(summary)
                .emit_statistics(summary)
                .emit_message_indexes(summary)
                .emit_chunk_indexes(summary)
                .emit_metadata_indexes(summary);
            let blocks: Vec<(usize, usize, u64)> = (0..4000)
                .step_by(500)
                .map(|start| (start, 500, 2_000_000_000 + start as u64 * 500_000))
                .collect();
            write_emg_blocks(&path, opts, &emg, &blocks, "mV");
            let t =
                profile::read(&path).unwrap_or_else(|e| panic!("{compression:?} {summary}: {e}"));
            let s = t.signal.unwrap();
            assert!(t.markers.is_none());
            assert_eq!(s.len(), 4000);
            // mV in the file, V in the model: converted once, at ingest
            for (a, b) in s.channels.iter().zip(&emg.channels) {
                assert!(a.data.iter().zip(&b.data).all(|(x, y)| *x == y * 1e-3));
            }
            let info = smcap::inspect(&path).unwrap();
            assert_eq!(info.message_count, 8);
            seen.push((compression, summary));
            std::fs::remove_file(&path).unwrap();
        }
    }
    assert_eq!(seen.len(), 6);
}

#[test]
fn a_marker_named_twice_is_refused_both_ways() {
    // writing: two markers of one name would become one key of the message
    let (emg, mut markers) = demo_trial();
    markers.names[1] = markers.names[0].clone();
    let mut buf = std::io::Cursor::new(Vec::new());
    let e = mcap_write::write(&mut buf, Some(&emg), Some(&markers), &Default::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("markers 1 and 2 are both named"), "{e}");
    assert!(buf.get_ref().is_empty(), "nothing written");
    // reading: a frame naming a marker twice (a JSON object with a repeated
    // key) would keep one of the two positions
    let path =
        std::env::temp_dir().join(format!("spinelab-mcap-{}-twice.mcap", std::process::id()));
    write_marker_messages(&path, "100", (0..3u64).map(|f| {
        let body = format!(
            "{{\"frame\": {}, \"unit\": \"mm\", \"markers\": {{\"T12\": [1, 2, 3], \"T12\": [4, 5, 6]}}}}",
            f + 1
        );
        (1_000_000_000 + f * 10_000_000, body.into_bytes())
    }));
    let msg = profile::read(&path).unwrap_err().to_string();
    assert!(
        msg.contains("marker `T12` appears twice in frame 1"),
        "{msg}"
    );
    std::fs::remove_file(&path).unwrap();
}

#[test]
fn per_channel_units_and_descriptions_travel() {
    // force-plate channels in N and N mm beside EMG: units, file units and
    // descriptions come back (SI values, the file unit recorded)
    let (mut emg, _) = demo_trial();
    emg.channels[1].unit = spinelab::units::parse_unit("N").unwrap();
    emg.channels[2].unit = spinelab::units::parse_unit("N mm").unwrap();
    emg.channels[2].description = "Force plate 1 moment".into();
    let path = write_tmp("units", Some(&emg), None, 400);
    let s = profile::read(&path).unwrap().signal.unwrap();
    let got: Vec<(String, f64, String)> = s
        .channels
        .iter()
        .map(|c| (c.unit.declared.clone(), c.unit.to_si, c.description.clone()))
        .collect();
    assert_eq!(
        got,
        [
            ("V".to_string(), 1.0, String::new()),
            ("N".to_string(), 1.0, String::new()),
            ("N mm".to_string(), 1e-3, "Force plate 1 moment".to_string()),
        ]
    );
    for (a, b) in s.channels.iter().zip(&emg.channels) {
        assert!(
            same_bits(&a.data, &b.data),
            "{}: values are SI both ways",
            a.name
        );
    }
    std::fs::remove_file(&path).unwrap();
}

#[test]
fn blocks_and_frames_out_of_time_order_read_as_in_order() {
    // the reader joins blocks and frames as they come while they follow each
    // other; a file in another order takes the sorting path: same trial
    let (emg, markers) = demo_trial();
    let dir = std::env::temp_dir();
    let path = dir.join(format!("spinelab-mcap-{}-order.mcap", std::process::id()));
    let t = |s: usize| 5_000_000_000 + s as u64 * 500_000;
    let blocks = [
        (3000, 1000, t(3000)),
        (0, 1000, t(0)),
        (1000, 2000, t(1000)),
    ];
    write_emg_blocks(&path, ::mcap::WriteOptions::new(), &emg, &blocks, "V");
    let s = profile::read(&path).unwrap().signal.unwrap();
    assert_eq!(s.start_s, 0.0, "the earliest block is the start");
    for (a, b) in s.channels.iter().zip(&emg.channels) {
        assert!(same_bits(&a.data, &b.data), "{}", a.name);
    }
    // marker frames: the first 100 in order, then the rest from the last back
    let n = markers.frames();
    let order: Vec<usize> = (0..100).chain((100..n).rev()).collect();
    write_marker_messages(
        &path,
        "200.0",
        order.iter().map(|&f| {
            let mut m = serde_json::Map::new();
            for (k, name) in markers.names.iter().enumerate() {
                let p = markers.positions[k][f];
                let v = if p[0].is_nan() {
                    serde_json::Value::Null
                } else {
                    serde_json::json!(p)
                };
                m.insert(name.clone(), v);
            }
            let body = serde_json::json!({"frame": f + 1, "unit": "m", "markers": m});
            (
                7_000_000_000 + f as u64 * 5_000_000,
                serde_json::to_vec(&body).unwrap(),
            )
        }),
    );
    let m = profile::read(&path).unwrap().markers.unwrap();
    assert_eq!((m.first_frame, m.start_s, m.frames()), (1, 0.0, n));
    // (the test's JSON objects list markers by name order)
    assert_eq!(m.names, ["S1", "T12"]);
    for (k, b) in markers.positions.iter().enumerate() {
        let a = &m.positions[m.index(&markers.names[k]).unwrap()];
        let same = a.iter().zip(b).all(|(p, q)| {
            p.iter()
                .zip(q)
                .all(|(x, y)| x.to_bits() == y.to_bits() || (x.is_nan() && y.is_nan()))
        });
        assert!(same);
    }
    std::fs::remove_file(&path).unwrap();
}

/// Every EMG block of the stream read a block at a time (`emg --stream`),
/// joined.
fn streamed(path: &Path) -> Result<Signal, spinelab::ingest::IngestError> {
    let s = smcap::EmgStream::open(path)?.expect("an EMG stream");
    let mut h = s.header().clone();
    s.for_each_block(|b| {
        for (c, v) in h.channels.iter_mut().zip(b) {
            c.data.extend(v);
        }
        Ok::<(), spinelab::ingest::IngestError>(())
    })?;
    Ok(h)
}

/// The EMG stream read a block at a time gives the whole-file reader's
/// signal bit for bit (names, units, rate, start), from a file with a
/// marker stream beside it (blocks of 333 samples) and from one without a
/// trial record (the origin from the first block); a hole or an overlap is
/// the whole-file reader's error; blocks out of time order, which the
/// whole-file reader sorts, are refused with a message that says so.
#[test]
fn the_emg_stream_gives_the_whole_file_readers_signal_and_errors() {
    let (emg, markers) = demo_trial();
    let written = write_tmp("stream", Some(&emg), Some(&markers), 333);
    let plain =
        std::env::temp_dir().join(format!("spinelab-mcap-{}-plain.mcap", std::process::id()));
    let t = |s: usize| 5_000_000_000 + s as u64 * 500_000;
    let blocks = [
        (0, 1000, t(0)),
        (1000, 2000, t(1000)),
        (3000, 1000, t(3000)),
    ];
    write_emg_blocks(&plain, ::mcap::WriteOptions::new(), &emg, &blocks, "mV");
    for path in [&written, &plain] {
        let whole = profile::read(path).unwrap().signal.unwrap();
        let s = streamed(path).unwrap();
        assert_eq!((s.rate_hz, s.start_s), (whole.rate_hz, whole.start_s));
        for (a, b) in whole.channels.iter().zip(&s.channels) {
            assert_eq!(
                (&a.name, &a.component, &a.unit),
                (&b.name, &b.component, &b.unit)
            );
            assert!(same_bits(&a.data, &b.data), "{}", a.name);
        }
    }
    std::fs::remove_file(&written).unwrap();
    // a hole and an overlap: the same error, with the stream's hint
    for shift in [-0.01, 0.01] {
        let t1 = ((1.0 + shift) * 1e9) as u64 + 5_000_000_000;
        write_emg_blocks(
            &plain,
            ::mcap::WriteOptions::new(),
            &emg,
            &[(0, 2000, t(0)), (2000, 2000, t1)],
            "V",
        );
        let a = profile::read(&plain).unwrap_err().to_string();
        let b = streamed(&plain).unwrap_err().to_string();
        assert!(b.starts_with(&a) && b.contains("time order"), "{a}\n{b}");
    }
    // out of time order: read whole, refused by the stream
    let blocks = [
        (3000, 1000, t(3000)),
        (0, 1000, t(0)),
        (1000, 2000, t(1000)),
    ];
    write_emg_blocks(&plain, ::mcap::WriteOptions::new(), &emg, &blocks, "V");
    assert!(profile::read(&plain).is_ok());
    let e = streamed(&plain).unwrap_err().to_string();
    assert!(e.contains("time order") && e.contains("overlaps"), "{e}");
    // the trial record before the messages (the first pass ends at the
    // first block), alone or moved by a second one after them (the whole
    // reader takes the last)
    let blocks = [(0, 2000, t(0)), (2000, 2000, t(2000))];
    let o = ::mcap::WriteOptions::new();
    write_emg_blocks_between(
        &plain,
        o.clone(),
        &emg,
        &blocks,
        "V",
        [Some(4_000_000_000), None],
    );
    let (a, b) = (
        profile::read(&plain).unwrap().signal.unwrap(),
        streamed(&plain).unwrap(),
    );
    assert_eq!((a.start_s, b.start_s), (1.0, 1.0));
    assert!(same_bits(&a.channels[2].data, &b.channels[2].data));
    let later = [Some(4_000_000_000), Some(3_000_000_000)];
    write_emg_blocks_between(&plain, o, &emg, &blocks, "V", later);
    assert_eq!(profile::read(&plain).unwrap().signal.unwrap().start_s, 2.0);
    let e = streamed(&plain).unwrap_err().to_string();
    assert!(e.contains("moves the time origin"), "{e}");
    std::fs::remove_file(&plain).unwrap();
}
