//! Malformed inputs: each must fail with one line that names the file, the line
//! and (where there is one) the column, and what was expected — never a panic.

use std::path::Path;
use std::process::Command;

use spinelab::ingest::tidy_csv::{self, TidyOptions};
use spinelab::ingest::vicon_csv::{self, ViconOptions};
use spinelab::ingest::{ErrorKind, IngestError};

const GOOD: &str = "Trajectories,,,,,,,,\n100,,,,,,,,\n,,Sub:T12,,,Sub:S1,,,\nFrame,Sub Frame,X,Y,Z,X,Y,Z,\n,,mm,mm,mm,mm,mm,mm,\n1,0,1,2,3,4,5,6,\n2,0,1.5,2.5,3.5,4.5,5.5,6.5,\n3,0,2,3,4,5,6,7,\n";

fn vicon(text: &str) -> IngestError {
    vicon_csv::read_from(
        text.as_bytes(),
        Path::new("bad.csv"),
        &ViconOptions::default(),
    )
    .expect_err("must fail")
}

fn tidy(text: &str) -> IngestError {
    tidy_csv::read_from(
        text.as_bytes(),
        Path::new("bad.csv"),
        &TidyOptions::default(),
    )
    .expect_err("must fail")
}

/// Assert the error sits at (line, column) and its message has `words`.
fn at(e: &IngestError, line: usize, column: Option<usize>, words: &str) {
    let msg = e.to_string();
    assert_eq!(e.line, Some(line), "{msg}");
    assert_eq!(e.column, column, "{msg}");
    assert!(msg.starts_with("bad.csv:"), "{msg}");
    assert!(msg.contains(words), "`{words}` not in: {msg}");
    assert!(!msg.contains('\n'), "one line: {msg}");
}

#[test]
fn the_good_file_reads() {
    let v = vicon_csv::read_from(
        GOOD.as_bytes(),
        Path::new("good.csv"),
        &ViconOptions::default(),
    )
    .unwrap();
    assert_eq!(v.sections[0].frames, 3);
}

#[test]
fn non_numeric_cell() {
    let e = vicon(&GOOD.replace("2,0,1.5,2.5", "2,0,1.5,abc"));
    at(&e, 7, Some(4), "`abc` is not a number in column `T12 Y`");
}

#[test]
fn wrong_row_width_beyond_padding() {
    let e = vicon(&GOOD.replace("3,0,2,3,4,5,6,7,", "3,0,2,3,4,5,6,7,8"));
    at(&e, 8, Some(9), "beyond the header's 8 columns");
}

#[test]
fn missing_components_row() {
    let e = vicon(&GOOD.replace("Frame,Sub Frame,X,Y,Z,X,Y,Z,\n", ""));
    at(
        &e,
        4,
        Some(1),
        "expected the components row starting `Frame,Sub Frame`",
    );
}

#[test]
fn missing_units_row() {
    let e = vicon(&GOOD.replace(",,mm,mm,mm,mm,mm,mm,\n", ""));
    at(&e, 5, None, "expected the units row");
}

#[test]
fn rate_zero_or_negative_or_text() {
    for bad in ["0", "-100", "fast"] {
        let e = vicon(&GOOD.replacen("100,", &format!("{bad},"), 1));
        at(
            &e,
            2,
            Some(1),
            &format!("the rate must be a number > 0 Hz, found `{bad}`"),
        );
    }
}

#[test]
fn sub_frame_inconsistent_with_the_rates() {
    let text = "Devices,,\n1000,,\n,,EMG,\nFrame,Sub Frame,LES\n,,V\n1,0,1\n1,1,2\n2,0,3\n2,1,4\n\nTrajectories,,,\n200,,,\n,,T12,,\nFrame,Sub Frame,X,Y,Z\n,,mm,mm,mm\n1,0,1,2,3\n2,0,1,2,3\n";
    let e = vicon(text);
    at(
        &e,
        2,
        Some(1),
        "has 2 sub frames per camera frame, but its rate 1000 Hz / camera rate 200 Hz = 5",
    );
}

#[test]
fn sub_frame_out_of_sequence() {
    let text = "Devices,,\n1000,,\n,,EMG,\nFrame,Sub Frame,LES\n,,V\n1,0,1\n1,1,2\n2,0,3\n2,2,4\n";
    let e = vicon(text);
    at(&e, 9, Some(2), "sub frame 2 in frame 2 (expected 1");
}

#[test]
fn duplicate_marker_names() {
    let e = vicon(&GOOD.replace("Sub:S1", "Other:T12"));
    at(&e, 3, Some(6), "duplicate name `T12` (first at column 3)");
}

#[test]
fn empty_file_and_blank_lines_only() {
    for text in ["", "\n\n,,,\n\r\n"] {
        let e = vicon(text);
        assert!(matches!(e.kind, ErrorKind::Empty), "{e}");
        assert!(
            e.to_string().starts_with("bad.csv: the file is empty"),
            "{e}"
        );
    }
}

#[test]
fn truncated_last_row() {
    let text = &GOOD[..GOOD.len() - 6];
    let e = vicon(text);
    at(
        &e,
        8,
        Some(7),
        "the row ends after 6 of 8 columns (truncated file?)",
    );
}

#[test]
fn unknown_unit() {
    let e = vicon(&GOOD.replacen(",,mm,mm,mm,mm,mm,mm", ",,mm,mm,mm,furlong,mm,mm", 1));
    at(&e, 5, Some(6), "unknown unit `furlong` for column `S1 X`");
}

#[test]
fn marker_unit_that_is_not_a_length() {
    let text = GOOD.replacen(",,mm,mm,mm,mm,mm,mm", ",,V,V,V,mm,mm,mm", 1);
    let v = vicon_csv::read_from(
        text.as_bytes(),
        Path::new("bad.csv"),
        &ViconOptions::default(),
    )
    .unwrap();
    let e = v.markers(Path::new("bad.csv")).unwrap_err();
    at(&e, 5, Some(3), "unit `V` of column `T12 X` is not a length");
}

#[test]
fn frames_that_skip() {
    let e = vicon(&GOOD.replace("3,0,2,3", "5,0,2,3"));
    at(&e, 8, Some(1), "frame 5 follows frame 2 (expected 3)");
}

#[test]
fn trajectories_without_xyz() {
    let e = vicon(&GOOD.replace(
        "Frame,Sub Frame,X,Y,Z,X,Y,Z,",
        "Frame,Sub Frame,X,Y,Q,X,Y,Z,",
    ));
    at(
        &e,
        4,
        None,
        "marker `T12` has components `X,Y,Q` (expected X,Y,Z)",
    );
}

#[test]
fn section_without_data() {
    let e = vicon(&GOOD[..GOOD.find("1,0,1").unwrap()]);
    at(&e, 1, None, "section `Trajectories` has no data rows");
}

#[test]
fn data_column_without_a_name() {
    let e = vicon(&GOOD.replace(",,Sub:T12,,,Sub:S1,,,", ",,,,,Sub:S1,,,"));
    at(&e, 3, Some(3), "column 3 has no marker or device name");
}

#[test]
fn frame_that_is_not_an_integer() {
    let e = vicon(&GOOD.replace("2,0,1.5", "2.5,0,1.5"));
    at(&e, 7, Some(1), "`2.5` is not an integer in column `Frame`");
}

#[test]
fn tidy_non_numeric_and_duplicate_and_jitter_and_no_time() {
    let e = tidy("time,LES,TES\n0,1,2\n0.001,x,2\n");
    at(&e, 3, Some(2), "`x` is not a number in column `LES`");
    let e = tidy("time,LES,LES\n0,1,2\n");
    at(&e, 1, Some(3), "duplicate name `LES` (first at column 2)");
    let e = tidy("t,a\n0,1\n0.01,1\n0.026,1\n0.03,1\n");
    at(&e, 4, Some(1), "is not on the uniform grid");
    let e = tidy("a,b\n1,2\n");
    assert!(matches!(e.kind, ErrorKind::NoTime), "{e}");
    let e = tidy("t,LES [parsec]\n0,1\n");
    at(&e, 1, Some(2), "unknown unit `parsec`");
}

#[test]
fn the_command_line_says_one_line_and_exits_2() {
    let dir = std::env::temp_dir().join(format!("spinelab-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join("bad.csv");
    std::fs::write(&f, GOOD.replace("2,0,1.5,2.5", "2,0,1.5,abc")).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_spinelab"))
        .arg("inspect")
        .arg(&f)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("bad.csv:7:4: `abc` is not a number"), "{err}");
    // a pipeline with an unknown key: exit 2, the key and its line
    let p = dir.join("p.toml");
    std::fs::write(&p, "[emg]\nbandpas_hz = [20.0, 450.0]\n").unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_spinelab"))
        .args(["stats", "/nonexistent", "--pipeline"])
        .arg(&p)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("p.toml:2:1") && err.contains("bandpas_hz"),
        "{err}"
    );
    std::fs::remove_dir_all(dir).unwrap();
}

/// A Devices section of `rows` rows (~27 bytes each), so that several read
/// blocks (4 MB) are needed; rows are 1-based from line 6.
fn long_devices(rows: usize) -> String {
    let mut s =
        String::from("Devices\n1000\n,,EMG - TES,EMG - LES\nFrame,Sub Frame,TES,LES\n,,V,V\n");
    for i in 0..rows {
        s.push_str(&format!("{},{},1.25E-04,-3.5E-05\n", i / 10 + 1, i % 10));
    }
    s
}

#[test]
fn a_bad_cell_blocks_into_a_long_file_names_its_line() {
    // the rows are read in blocks while the previous block is parsed; the
    // error must still name the first bad cell in file order
    let rows = 700_000;
    let good = long_devices(rows);
    let r = vicon_csv::read_from(
        good.as_bytes(),
        Path::new("bad.csv"),
        &ViconOptions::default(),
    )
    .unwrap();
    assert_eq!(r.sections[0].samples(), rows);
    for bad_row in [30_000, 400_000, rows - 20_001] {
        let line = 6 + bad_row;
        let mut lines: Vec<String> = good.lines().map(str::to_string).collect();
        lines[line - 1] = lines[line - 1].replacen("-3.5E-05", "-3.5E-0x", 1);
        // a second bad cell further on must not be the one reported
        let later = (line + 20_000).min(lines.len() - 1);
        lines[later] = lines[later].replacen("1.25E-04", "oops", 1);
        let e = vicon(&(lines.join("\n") + "\n"));
        at(&e, line, Some(4), "-3.5E-0x");
    }
    // truncated in the middle of the last row, several blocks in
    let e = vicon(&good[..good.len() - 10]);
    at(&e, 5 + rows, Some(4), "truncated file?");
}

#[test]
fn a_frame_error_is_reported_before_a_bad_cell_in_a_later_block() {
    // a block's frame numbers are checked while the next block is parsed; the
    // earlier error in the file still wins, blocks apart or in the same block
    // (where the bad cell used to be reported first)
    let rows = 700_000;
    let good = long_devices(rows);
    for (bad_row, gap) in [(200_000, 600), (200_000, 20_000), (100_000, 300_000)] {
        let line = 6 + bad_row;
        let mut lines: Vec<String> = good.lines().map(str::to_string).collect();
        let frame = bad_row / 10 + 1;
        lines[line - 1] = lines[line - 1].replacen(&format!("{frame},"), "7,", 1);
        lines[line - 1 + gap] = lines[line - 1 + gap].replacen("1.25E-04", "oops", 1);
        let e = vicon(&(lines.join("\n") + "\n"));
        let want = format!("frame 7 follows frame {} (expected {frame})", frame - 1);
        at(&e, line, Some(1), &want);
    }
}

/// Copies of `text` damaged in every way the tests above do not spell out:
/// cut at every third byte of the first 1500 bytes after each of `regions`
/// (the header rows) and at 150 places in all, 400 single bytes replaced by
/// delimiters, line ends, signs, points, letters or bytes that are not text
/// (half of them in the header regions), and 100 single bytes deleted.
fn damaged(text: &[u8], regions: &[usize]) -> Vec<Vec<u8>> {
    let mut copies: Vec<Vec<u8>> = Vec::new();
    for &region in regions {
        for cut in (region..(region + 1500).min(text.len())).step_by(3) {
            copies.push(text[..cut].to_vec());
        }
    }
    for k in 0..150 {
        copies.push(text[..k * text.len() / 150].to_vec());
    }
    let mut rng = crate::common::Lcg(0x9E37_79B9_7F4A_7C15);
    let mut next = |n: usize| rng.below(n);
    let bytes = b",;\n\r-+.Ee9 x\0\xff\"";
    for _ in 0..400 {
        let mut t = text.to_vec();
        let at = if next(2) == 0 {
            (regions[next(regions.len())] + next(600)).min(t.len() - 1)
        } else {
            next(t.len())
        };
        t[at] = bytes[next(bytes.len())];
        copies.push(t);
    }
    for _ in 0..100 {
        let mut t = text.to_vec();
        t.remove(next(t.len()));
        copies.push(t);
    }
    copies
}

/// Read every copy with `read` (Ok: it read, and converted to the model, or
/// refused to; Err: the message), and assert that nothing panicked and every
/// refusal is one line naming `name`. Returns (read, refused).
fn read_all<F>(copies: &[Vec<u8>], name: &str, read: F) -> (usize, usize)
where
    F: Fn(&[u8]) -> Result<(), String> + std::panic::RefUnwindSafe,
{
    let (mut ok, mut refused) = (0, 0);
    for (i, t) in copies.iter().enumerate() {
        match std::panic::catch_unwind(|| read(t)) {
            Ok(Ok(())) => ok += 1,
            Ok(Err(msg)) => {
                assert!(msg.starts_with(name), "copy {i}: {msg}");
                assert!(!msg.contains('\n'), "copy {i}: one line: {msg}");
                refused += 1;
            }
            Err(_) => panic!("copy {i} of {name} made the reader panic"),
        }
    }
    (ok, refused)
}

/// A trial of the fixture study (Devices and Trajectories sections), damaged:
/// every copy reads, or fails with one line that names the file, never
/// panics; what reads also converts to the trial model without panicking.
#[test]
fn damaged_vicon_exports_fail_with_one_line_and_never_panic() {
    let path = crate::common::root().join("fixtures/study-small/S01/exo_8kg_1.csv");
    let text = std::fs::read(&path).unwrap();
    let traj = text
        .windows(12)
        .position(|w| w == b"Trajectories")
        .expect("a Trajectories section");
    let copies = damaged(&text, &[0, traj]);
    let name = "damaged/exo_8kg_1.csv";
    let (read, refused) = read_all(&copies, name, |t| {
        let v = vicon_csv::read_from(t, Path::new(name), &ViconOptions::default())
            .map_err(|e| e.to_string())?;
        // the conversions may refuse (a damaged unit, say), never panic
        let _ = v.markers(Path::new(name));
        let _ = v.signal();
        Ok(())
    });
    println!(
        "damaged Vicon exports: {} copies, {read} read, {refused} refused with one line, 0 panics",
        copies.len()
    );
    assert!(refused > copies.len() / 2, "most damage must be refused");
}

/// The same for a tidy CSV file with channels and markers, units in the
/// headers.
#[test]
fn damaged_tidy_files_fail_with_one_line_and_never_panic() {
    let mut text = String::from("time,TES [mV],LES [mV],T12_x [mm],T12_y [mm],T12_z [mm]\n");
    for i in 0..400 {
        let t = i as f64 / 200.0;
        text.push_str(&format!(
            "{t:.3},{:.4},{:.4},{:.2},{:.2},{:.2}\n",
            (t * 40.0).sin() * 0.3,
            (t * 55.0).cos() * 0.2,
            -643.374 + t,
            22.274,
            1273.677 - t
        ));
    }
    let copies = damaged(text.as_bytes(), &[0]);
    let name = "damaged/tidy.csv";
    let (read, refused) = read_all(&copies, name, |t| {
        tidy_csv::read_from(t, Path::new(name), &TidyOptions::default())
            .map(|_| ())
            .map_err(|e| e.to_string())
    });
    println!(
        "damaged tidy files: {} copies, {read} read, {refused} refused with one line, 0 panics",
        copies.len()
    );
    assert!(refused > copies.len() / 5, "damage must be refused");
}

#[test]
fn a_huge_cell_is_echoed_cut_with_its_length() {
    let cell = format!("12{}", "x".repeat(5_000_000));
    let e = tidy(&format!("t,LES\n0,1\n0.001,{cell}\n"));
    let msg = e.to_string();
    at(&e, 3, Some(2), "… (5,000,002 characters)` is not a number");
    assert!(msg.len() < 300, "{} bytes", msg.len());
    assert!(msg.contains(&format!("`12{}…", "x".repeat(58))), "{msg}");
}

#[test]
fn utf16_text_is_named_not_parsed() {
    let dir = std::env::temp_dir().join(format!("spinelab-utf16-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("export.csv");
    // UTF-16 LE with its byte-order mark, as "Unicode text" from a spreadsheet
    let mut bytes = vec![0xFF, 0xFE];
    bytes.extend("t,LES\r\n0,1\r\n".encode_utf16().flat_map(u16::to_le_bytes));
    std::fs::write(&path, &bytes).unwrap();
    let e = spinelab::ingest::detect(&path).unwrap_err().to_string();
    assert!(
        e.ends_with("export.csv: the file is UTF-16 text, which is not read; save it as UTF-8"),
        "{e}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn line_ends_in_any_mix_read_as_uniform() {
    // LF, CRLF, and both alternating line by line: the same trial
    let mixed = |text: &str| -> String {
        text.lines()
            .enumerate()
            .map(|(i, l)| format!("{l}{}", if i % 2 == 0 { "\r\n" } else { "\n" }))
            .collect()
    };
    let lf = vicon_csv::read_from(
        GOOD.as_bytes(),
        Path::new("a.csv"),
        &ViconOptions::default(),
    )
    .unwrap();
    let crlf = GOOD.replace('\n', "\r\n");
    for text in [crlf, mixed(GOOD)] {
        let v = vicon_csv::read_from(
            text.as_bytes(),
            Path::new("b.csv"),
            &ViconOptions::default(),
        )
        .unwrap();
        assert_eq!(format!("{v:?}"), format!("{lf:?}"));
    }
    let tidy_text: String = (0..50)
        .map(|i| format!("{},{}\n", i as f64 / 100.0, i as f64 * 1e-4))
        .collect();
    let tidy_text = format!("t,LES\n{tidy_text}");
    let read = |t: &str| {
        tidy_csv::read_from(t.as_bytes(), Path::new("t.csv"), &TidyOptions::default()).unwrap()
    };
    let (a, b) = (read(&tidy_text), read(&mixed(&tidy_text)));
    assert_eq!(format!("{:?}", a.signal), format!("{:?}", b.signal));
    assert_eq!(a.signal.unwrap().len(), 50);
}

/// `[exo]` that cannot work: an unknown segment and a zero-length lever are
/// refused with the pipeline, a pivot on a missing marker and a rod that
/// cannot reach fail their trials; each one line naming what is wrong, and
/// exit 2.
#[test]
fn an_exoskeleton_that_cannot_be_built_says_why() {
    let dir = std::env::temp_dir().join(format!("spinelab-bad-exo-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let session = dir.join("S01");
    std::fs::create_dir_all(&session).unwrap();
    let fixture = crate::common::root().join("fixtures/study-small/S01");
    for f in ["session.toml", "mvc_all.csv", "exo_8kg_1.csv"] {
        std::fs::copy(fixture.join(f), session.join(f)).unwrap();
    }
    let on = "[exo]\nmodel = \"traction-lever\"\n";
    let cases = [
        (
            "segment",
            format!("{on}[exo.chest_pad]\non = \"pelvis\"\nalong_m = 0.1\nnormal_m = 0.0\n"),
            "`exo.chest_pad`: `on = \"pelvis\"` is not a chain segment (the segments are lumbar, thorax_hat)",
        ),
        (
            "lever",
            format!("{on}lever_arm_back_m = 0.0\n"),
            "`exo.lever_arm_back_m`: a zero-length or negative lever or rod: 0 m",
        ),
        (
            "marker",
            format!("{on}[exo.pivot]\non = [\"HIP\", \"GT\"]\nalong_m = 0.0\nnormal_m = 0.0\n"),
            "exo_8kg_1.csv: kinematics: marker `GT` (file label `GT`), needed by the exoskeleton's pivot (exo.pivot.on), is not in the file",
        ),
        (
            "rod",
            format!("{on}rod_m = 0.02\n"),
            "exo_8kg_1.csv: dynamics: the exoskeleton cannot be assembled at t = 1.000 s",
        ),
    ];
    for (name, text, want) in cases {
        let p = dir.join(format!("{name}.toml"));
        std::fs::write(&p, text).unwrap();
        let out = Command::new(env!("CARGO_BIN_EXE_spinelab"))
            .arg("process")
            .arg(&session)
            .arg("--out")
            .arg(dir.join(format!("out-{name}")))
            .arg("--pipeline")
            .arg(&p)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{name}");
        let err = String::from_utf8_lossy(&out.stderr);
        let lines: Vec<&str> = err.lines().filter(|l| l.contains(want)).collect();
        assert_eq!(lines.len(), 1, "{name}: {err}");
    }
    std::fs::remove_dir_all(dir).unwrap();
}
