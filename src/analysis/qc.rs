//! QC flags where people look: the counts per condition
//! ([`crate::outcome::qc_counts`]) go to the console and to
//! `provenance.json`, and here as a note onto the table rows they concern
//! when the compared conditions differ ([`annotate`]): a flag that affects one condition far more than the
//! other can make a difference between them (a mains line that dominates a
//! weaker signal pulls its median frequency towards 50 Hz).

use crate::model::Variable;
use crate::outcome::{QcCount, QcItem};
use crate::stats::table::StatsTable;

pub use crate::outcome::QC_NOTE_SHARE as NOTE_SHARE;

/// What a flag puts in doubt: the EMG variables of its muscle (spectral ones
/// only for line noise).
fn concerns(item: QcItem, muscle: &str, v: &Variable) -> bool {
    let emg = matches!(
        v,
        Variable::PeakPctMvc(_)
            | Variable::MeanPctMvc(_)
            | Variable::PeakTime(_)
            | Variable::Mdf(_)
            | Variable::Mnf(_)
    );
    let spectral = matches!(v, Variable::Mdf(_) | Variable::Mnf(_));
    v.subject() == Some(muscle)
        && match item {
            QcItem::EmgLineRatio => spectral,
            QcItem::EmgSdV | QcItem::EmgClipFraction | QcItem::Above100Pct => emg,
            _ => false,
        }
}

fn what(item: QcItem) -> &'static str {
    match item {
        QcItem::EmgLineRatio => "line noise",
        QcItem::EmgSdV => "flat channel",
        QcItem::EmgClipFraction => "clipping",
        QcItem::Above100Pct => "samples above 100 %MVC",
        _ => "flag",
    }
}

/// Add a note to every table row a flag concerns when, at the row's load,
/// the two conditions' flagged counts differ and one reaches [`NOTE_SHARE`]:
/// "RA line noise: 30/48 exo vs 1/48 no exo trials flagged".
pub fn annotate(tables: &mut [StatsTable], counts: &[QcCount]) {
    for pair in counts.chunks(2) {
        let [no, yes] = pair else { continue };
        let share = |c: &QcCount| c.flagged as f64 / c.trials.max(1) as f64;
        if no.flagged == yes.flagged || share(no).max(share(yes)) < NOTE_SHARE {
            continue;
        }
        let note = format!(
            "{} {}: {}/{} exo vs {}/{} no exo trials flagged — read with care",
            no.name,
            what(no.item),
            yes.flagged,
            yes.trials,
            no.flagged,
            no.trials
        );
        for row in tables.iter_mut().flat_map(|t| &mut t.rows) {
            let concerned = row
                .variable
                .parse::<Variable>()
                .is_ok_and(|v| concerns(no.item, &no.name, &v));
            if concerned && row.load_kg == no.load_kg {
                row.notes.push(note.clone());
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn count(exo: bool, flagged: usize) -> QcCount {
        QcCount {
            item: QcItem::EmgLineRatio,
            name: "RA".into(),
            exo,
            load_kg: 8.0,
            flagged,
            trials: 48,
        }
    }

    #[test]
    fn line_noise_concerns_the_spectra_of_its_muscle_only() {
        assert!(concerns(
            QcItem::EmgLineRatio,
            "RA",
            &Variable::Mdf("RA".into())
        ));
        assert!(!concerns(
            QcItem::EmgLineRatio,
            "RA",
            &Variable::PeakPctMvc("RA".into())
        ));
        assert!(!concerns(
            QcItem::EmgLineRatio,
            "RA",
            &Variable::Mdf("LES".into())
        ));
        assert!(concerns(
            QcItem::EmgSdV,
            "RA",
            &Variable::PeakPctMvc("RA".into())
        ));
    }

    #[test]
    fn a_note_only_when_the_conditions_differ() {
        use crate::stats::aggregate::SubjectMean;
        use crate::stats::{StatsCfg, TableCfg};
        let mut means = Vec::new();
        for (s, exo, v) in [
            ("A", false, 1.0),
            ("A", true, 2.0),
            ("B", false, 1.5),
            ("B", true, 2.1),
        ] {
            means.push(SubjectMean {
                subject: s.into(),
                variable: "mdf_hz_RA".into(),
                unit: "Hz".into(),
                load_kg: 8.0,
                exo,
                value: v,
                trials: 1,
            });
        }
        let cfg = StatsCfg::default();
        let t = TableCfg {
            name: "s".into(),
            title: "S".into(),
            metrics: vec!["mdf_hz_*".into()],
        };
        let mut tables = vec![crate::stats::table::build_table(&t, &means, &cfg)];
        annotate(&mut tables, &[count(false, 2), count(true, 2)]);
        let before = tables[0].rows[0].notes.len();
        annotate(&mut tables, &[count(false, 1), count(true, 30)]);
        let notes = &tables[0].rows[0].notes;
        assert_eq!(notes.len(), before + 1);
        assert!(
            notes[before].starts_with("RA line noise: 30/48 exo vs 1/48 no exo"),
            "{notes:?}"
        );
    }
}
