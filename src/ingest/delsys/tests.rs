use super::*;

fn read_text(text: &str) -> Result<Export, IngestError> {
    read_from(text.as_bytes(), Path::new("t.csv"))
}

/// A Discover 1.6 export: two sensors, EMG at 26 and ACC at 1 sample per
/// 13.5 ms frame, the ACC ending first (its cells left empty), a bare LF
/// last line.
const DISCOVER: &str = "Application:, Trigno Discover (1.6.4)\r\n\
Date/Time:, 12/6/2024 12:37:52 PM\r\n\
Collection Length (seconds):, 0.001038\r\n\
EMG 01 04498 (54717), , EMG 02 04284 (55240), \r\n\
sensor mode: 45, , sensor mode: 45, \r\n\
EMG 1 (mV), ACC X (G), EMG 1 (mV), ACC X (G)\r\n\
1925.9259 Hz, 74.0741 Hz, 1925.9259 Hz, 74.0741 Hz\r\n\
1.5,0.25,-2,1\r\n\
2.5,,-3,\r\n\
3.5,,-4,\n";

#[test]
fn discover_rows_are_samples_of_every_channel_grouped_by_rate() {
    let e = read_text(DISCOVER).unwrap();
    assert_eq!(e.layout, Layout::Discover);
    assert_eq!(e.application, "Trigno Discover (1.6.4)");
    assert_eq!(e.collection_length_s, Some(0.001038));
    assert_eq!(e.signals.len(), 2);
    let emg = &e.signals[0];
    assert_eq!(emg.rate_hz, 26.0 / 0.0135);
    assert_eq!(emg.start_s, 0.0);
    assert_eq!(emg.len(), 3);
    assert_eq!(emg.channels[0].name, "EMG 01 04498 (54717): EMG 1");
    assert_eq!(emg.channels[1].name, "EMG 02 04284 (55240): EMG 1");
    assert_eq!(emg.channels[0].component, "EMG 1");
    // mV to V once
    assert_eq!(emg.channels[0].data, vec![1.5e-3, 2.5e-3, 3.5e-3]);
    assert_eq!(emg.channels[0].unit.declared, "mV");
    let acc = &e.signals[1];
    assert_eq!((acc.rate_hz, acc.len()), (1.0 / 0.0135, 1));
    assert_eq!(acc.channels[1].data, vec![1.0]);
    assert_eq!(acc.channels[1].unit.declared, "G");
    assert_eq!(e.emg_index(), Some(0));
    assert!(e.unread.is_empty());
}

#[test]
fn discover_1_4_takes_the_rate_from_the_label_and_assumes_the_unit() {
    let text = "Application:, Trigno Discover (1.4.2)\r\n\
Date/Time:, 4/12/2022 5:23:09 PM\r\n\
Collection Length (seconds):, 0.056256\r\n\
EMG 01 04498 (54717), , Analog 12 00125 trigger (62202), \r\n\
sensor mode: 55, , sensor mode: 423, \r\n\
EMG 1 (1259Hz), ACC X (148Hz), Analog I (4444Hz), \r\n\
-0.5, 0.25, 1\r\n\
0.5, 0.5, 2\r\n";
    let e = read_text(text).unwrap();
    assert_eq!(e.signals.len(), 3);
    let emg = &e.signals[e.emg_index().unwrap()];
    assert_eq!(emg.rate_hz, 17.0 / 0.0135);
    let c = &emg.channels[0];
    assert_eq!(c.data, vec![-0.5e-3, 0.5e-3]);
    assert!(
        c.description.contains("mV assumed for EMG"),
        "{}",
        c.description
    );
    assert_eq!(e.signals[2].rate_hz, 60.0 / 0.0135);
    assert_eq!(e.signals[2].channels[0].unit.declared, "V");
}

#[test]
fn time_series_give_the_start_and_are_checked_against_the_rate() {
    let head = "Application:, Trigno Discover (1.6.4)\r\n\
Date/Time:, x\r\n\
Collection Length (seconds):, 0.1\r\n\
EMG 01 04498 (54717), , VO2 Master  (5), \r\n\
sensor mode: 45, , sensor mode: 0, \r\n\
EMG 1 Time Series (s), EMG 1 (mV), Heart Rate Time Series (s), Heart Rate (BPM)\r\n\
, 1925.9259 Hz, , -1 Hz\r\n";
    let good = format!("{head}0.5,1,0.1,70\r\n0.5005192,2,,\r\n0.5010385,3,,\r\n");
    let e = read_text(&good).unwrap();
    assert_eq!(e.signals.len(), 1);
    assert_eq!(e.signals[0].start_s, 0.5);
    assert_eq!(e.signals[0].len(), 3);
    assert_eq!(
        e.unread,
        vec![(
            "VO2 Master  (5): Heart Rate".to_string(),
            1,
            Unread::Irregular
        )]
    );
    let late = format!("{head}0.5,1,,\r\n0.5005192,2,,\r\n0.5020,3,,\r\n");
    let err = read_text(&late).unwrap_err();
    assert_eq!((err.line, err.column), (Some(10), Some(1)));
    assert!(matches!(err.kind, ErrorKind::Jitter { .. }), "{err}");
}

#[test]
fn emgworks_rates_come_from_each_time_column() {
    let text = "X[s],\"Avanti sensor 1: EMG 1\",X[s],\"Avanti sensor 1: ACC.X 1\"\r\n\
0.000000,1e-5,0.000000,0.5\r\n\
0.0005192308,2e-5,0.00675,0.25\r\n\
0.001038462,3e-5,,\r\n";
    let e = read_text(text).unwrap();
    assert_eq!(e.layout, Layout::EmgWorks);
    assert_eq!(e.signals.len(), 2);
    let emg = &e.signals[0];
    assert_eq!(emg.rate_hz, 26.0 / 0.0135);
    assert_eq!(emg.channels[0].name, "Avanti sensor 1: EMG 1");
    assert_eq!(emg.channels[0].component, "EMG 1");
    assert_eq!(emg.channels[0].data, vec![1e-5, 2e-5, 3e-5]);
    assert_eq!(e.signals[1].rate_hz, 2.0 / 0.0135);
    assert_eq!(e.signals[1].channels[0].unit.declared, "g");
}

#[test]
fn bad_cells_and_cut_files_name_line_and_column() {
    let bad = DISCOVER.replace("2.5,,-3,", "2.5,,x3,");
    let e = read_text(&bad).unwrap_err();
    assert_eq!((e.line, e.column), (Some(9), Some(3)));
    assert!(e.to_string().contains("EMG 02 04284 (55240): EMG 1"), "{e}");
    let cut = DISCOVER.trim_end_matches("3.5,,-4,\n").to_string() + "3.5,,";
    let e = read_text(&cut).unwrap_err();
    assert!(matches!(e.kind, ErrorKind::TooShort { .. }), "{e}");
    let wide = DISCOVER.replace("1.5,0.25,-2,1", "1.5,0.25,-2,1,7");
    let e = read_text(&wide).unwrap_err();
    assert!(matches!(e.kind, ErrorKind::TooWide { .. }), "{e}");
    let no_rates = DISCOVER.replace("1925.9259 Hz, 74.0741 Hz, 1925.9259 Hz, 74.0741 Hz\r\n", "");
    let e = read_text(&no_rates).unwrap_err();
    assert!(matches!(e.kind, ErrorKind::BadRate { .. }), "{e}");
    let orphan = "X[s],\"Avanti sensor 1: EMG 1\",X[s]\r\n0,1,0\r\n";
    assert!(read_text(orphan).is_err());
}
