//! The statistics tables as CSV (full precision) and Markdown (rounded for
//! reading). Column order of the CSV is fixed:
//!
//! `variable,load_kg,n,mean_noexo,sd_noexo,mean_exo,sd_exo,change_pct,ks_p_noexo,
//! ks_p_exo,ks_p_diff,lilliefors_p_diff,shapiro_p_diff,t,df,p,ci_low,ci_high,dz,dav,
//! wilcoxon_p,p_holm,test_used,unit,mean_diff,sd_diff,excluded,notes,family,
//! family_size,sign_p`
//!
//! `test_used` is `t`, `wilcoxon` or `sign` (the exact sign test of a 0/1
//! outcome, whose p is `sign_p`, NaN for the other rows); `p_holm` adjusts
//! the p of the test used.
//!
//! `unit` is the unit of the means, SDs, differences and CI; `excluded` lists the
//! subjects without both conditions (`;`-separated); `family` and
//! `family_size` name the Holm family of `p_holm` and how many p-values it
//! holds.

use crate::format::{field, fixed, num, pvalue};
use crate::stats::config::{MIN_N_PRETEST, StatsCfg, TestChoice};
use crate::stats::frames::FrameError;
use crate::stats::table::{ComparisonRow, StatsTable};

/// CSV column names.
pub const COLUMNS: [&str; 31] = [
    "variable",
    "load_kg",
    "n",
    "mean_noexo",
    "sd_noexo",
    "mean_exo",
    "sd_exo",
    "change_pct",
    "ks_p_noexo",
    "ks_p_exo",
    "ks_p_diff",
    "lilliefors_p_diff",
    "shapiro_p_diff",
    "t",
    "df",
    "p",
    "ci_low",
    "ci_high",
    "dz",
    "dav",
    "wilcoxon_p",
    "p_holm",
    "test_used",
    "unit",
    "mean_diff",
    "sd_diff",
    "excluded",
    "notes",
    "family",
    "family_size",
    "sign_p",
];

/// A text cell as polars writes it: an empty string is `""` (a null would be
/// empty).
fn text(s: &str) -> String {
    if s.is_empty() {
        "\"\"".into()
    } else {
        field(s)
    }
}

fn numbers(r: &ComparisonRow) -> [f64; 22] {
    [
        r.load_kg,
        r.n as f64,
        r.mean_noexo,
        r.sd_noexo,
        r.mean_exo,
        r.sd_exo,
        r.change_pct,
        r.ks_p_noexo,
        r.ks_p_exo,
        r.ks_p_diff,
        r.lilliefors_p_diff,
        r.shapiro_p_diff,
        r.t.t,
        r.t.df,
        r.t.p_value,
        r.t.ci_low,
        r.t.ci_high,
        r.t.dz,
        r.t.dav,
        r.wilcoxon_p,
        r.p_holm,
        f64::NAN, // placeholder, not written (test_used)
    ]
}

/// The table as CSV, written by spinelab's own writer.
pub fn to_csv_plain(t: &StatsTable) -> String {
    let mut out = COLUMNS.join(",");
    out.push('\n');
    for r in &t.rows {
        let v = numbers(r);
        let mut cells = vec![text(&r.variable)];
        for (k, x) in v.iter().enumerate().take(21) {
            cells.push(if k == 1 { r.n.to_string() } else { num(*x) });
        }
        cells.push(r.test_used.name().to_string());
        cells.push(text(&r.unit));
        cells.push(num(r.t.mean_diff));
        cells.push(num(r.t.sd_diff));
        cells.push(text(&r.excluded.join(";")));
        cells.push(text(&r.notes.join("; ")));
        cells.push(text(&r.family));
        cells.push(r.family_size.to_string());
        cells.push(num(r.sign_p));
        out.push_str(&cells.join(","));
        out.push('\n');
    }
    out
}

/// The table as CSV (polars' writer with the `tables` feature, spinelab's
/// otherwise; the same bytes, tested against each other).
pub fn to_csv(t: &StatsTable) -> Result<String, FrameError> {
    #[cfg(feature = "tables")]
    {
        crate::stats::frames::table_csv(t, &COLUMNS, numbers)
    }
    #[cfg(not(feature = "tables"))]
    {
        Ok(to_csv_plain(t))
    }
}

/// The unit shared by all rows (after dropping consecutive repeats), if one.
fn common_unit(t: &StatsTable) -> Option<&str> {
    let mut units: Vec<&str> = t.rows.iter().map(|r| r.unit.as_str()).collect();
    units.dedup();
    if units.len() == 1 {
        Some(units[0])
    } else {
        None
    }
}

/// The Markdown header cells; the unit goes into the headers when shared,
/// else into its own column.
fn markdown_head(one_unit: Option<&str>, ci_level: f64) -> Vec<String> {
    let u = |label: &str| match one_unit {
        Some(unit) => format!("{label} ({unit})"),
        None => label.to_string(),
    };
    let ci = format!("{:.0} % CI", ci_level * 100.0);
    let mut head = vec![
        "Variable".to_string(),
        "Load (kg)".into(),
        "n".into(),
        u("No exo, mean ± SD"),
        u("Exo, mean ± SD"),
        "Change (%)".into(),
        "KS p (no exo / exo / diff)".into(),
        "Lilliefors p (diff)".into(),
        "Shapiro–Wilk p (diff)".into(),
        "t (df)".into(),
        "p (t)".into(),
        u(&ci),
        "d_z".into(),
        "d_av".into(),
        "Wilcoxon p".into(),
        "p (Holm)".into(),
        "Test".into(),
    ];
    if one_unit.is_none() {
        head.insert(1, "Unit".into());
    }
    head
}

/// The rounded Markdown cells of one row (`*` marks p (Holm) < α).
fn markdown_cells(r: &ComparisonRow, alpha: f64, one_unit: Option<&str>) -> Vec<String> {
    let sig = if r.p_holm < alpha { " *" } else { "" };
    let mut cells = vec![
        r.variable.clone(),
        fixed(r.load_kg, 0),
        r.n.to_string(),
        format!("{} ± {}", fixed(r.mean_noexo, 2), fixed(r.sd_noexo, 2)),
        format!("{} ± {}", fixed(r.mean_exo, 2), fixed(r.sd_exo, 2)),
        fixed(r.change_pct, 1),
        format!(
            "{} / {} / {}",
            pvalue(r.ks_p_noexo),
            pvalue(r.ks_p_exo),
            pvalue(r.ks_p_diff)
        ),
        pvalue(r.lilliefors_p_diff),
        pvalue(r.shapiro_p_diff),
        format!("{} ({})", fixed(r.t.t, 2), fixed(r.t.df, 0)),
        pvalue(r.t.p_value),
        format!("[{}, {}]", fixed(r.t.ci_low, 2), fixed(r.t.ci_high, 2)),
        fixed(r.t.dz, 2),
        fixed(r.t.dav, 2),
        pvalue(r.wilcoxon_p),
        format!("{}{sig}", pvalue(r.p_holm)),
        r.test_used.name().to_string(),
    ];
    if one_unit.is_none() {
        cells.insert(1, r.unit.clone());
    }
    cells
}

/// The test rule and the Holm families of a table, as a footer sentence.
fn test_and_family_text(t: &StatsTable, cfg: &StatsCfg) -> String {
    let test = match cfg.test {
        TestChoice::Auto => format!(
            "Test: auto, the paired t-test unless Shapiro–Wilk rejects normality of the differences at α with n ≥ {MIN_N_PRETEST}, then Wilcoxon (a data-driven choice)."
        ),
        TestChoice::T => "Test: the paired t-test, pre-specified.".to_string(),
        TestChoice::Wilcoxon => "Test: the Wilcoxon signed-rank test, pre-specified.".to_string(),
    };
    // (family, m, this table's rows of the family without a p-value)
    let mut families: Vec<(&str, usize, usize)> = Vec::new();
    for r in &t.rows {
        let undefined = usize::from(r.p_to_read().is_nan());
        match families.iter_mut().find(|(f, _, _)| *f == r.family) {
            Some((_, _, u)) => *u += undefined,
            None => families.push((&r.family, r.family_size, undefined)),
        }
    }
    let list: Vec<String> = families
        .iter()
        .map(|(f, m, u)| match u {
            0 => format!("`{f}` (m = {m})"),
            u => format!(
                "`{f}` (m = {m} p-values adjusted; {} of this table without a p-value, in no family)",
                crate::format::count(*u, "row", "rows")
            ),
        })
        .collect();
    format!("{test} Holm family: {}.", list.join(", "))
}

/// Appends the row's exclusions and notes, labelled with variable and load.
fn push_row_notes(r: &ComparisonRow, notes: &mut Vec<String>) {
    let label = format!("{} at {} kg", r.variable, fixed(r.load_kg, 0));
    if !r.excluded.is_empty() {
        notes.push(format!(
            "{label}: excluded (a condition missing): {}",
            r.excluded.join(", ")
        ));
    }
    for n in &r.notes {
        notes.push(format!("{label}: {n}"));
    }
}

/// The table as Markdown, rounded for reading, with its notes.
pub fn to_markdown(t: &StatsTable, cfg: &StatsCfg) -> String {
    let (alpha, ci_level) = (cfg.alpha, cfg.ci_level);
    let one_unit = common_unit(t);
    let mut out = format!("# {}\n\n", t.title);
    let head = markdown_head(one_unit, ci_level);
    out.push_str(&format!("| {} |\n", head.join(" | ")));
    out.push_str(&format!(
        "|{}\n",
        head.iter().map(|_| "---|").collect::<String>()
    ));
    let mut notes = Vec::new();
    for r in &t.rows {
        let cells = markdown_cells(r, alpha, one_unit);
        out.push_str(&format!("| {} |\n", cells.join(" | ")));
        push_row_notes(r, &mut notes);
    }
    out.push_str(&format!(
        "\nDifferences are exo − no exo. A subject's value is the mean over repetitions of \
         each trial's mean over its cycles (onset to end on the cycle angle); a variable \
         without per-cycle values (spectra over the active phase or the trial) uses one \
         value per trial. * = p (Holm) < {alpha} for the test used.\n"
    ));
    out.push_str(&format!("{}\n", test_and_family_text(t, cfg)));
    if !notes.is_empty() {
        out.push_str("\nNotes:\n\n");
        for n in notes {
            out.push_str(&format!("- {n}\n"));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stats::StatsCfg;
    use crate::stats::aggregate::SubjectMean;

    fn table() -> StatsTable {
        let mut means = Vec::new();
        for (i, (a, b)) in [(40.0, 37.5), (50.0, 46.0), (30.0, 29.0), (45.5, 41.0)]
            .iter()
            .enumerate()
        {
            for (exo, v) in [(false, *a), (true, *b)] {
                means.push(SubjectMean {
                    subject: format!("S0{i}"),
                    variable: "peak_pct_mvc_LES".into(),
                    unit: "%MVC".into(),
                    load_kg: 8.0,
                    exo,
                    value: v,
                    trials: 6,
                });
            }
        }
        let cfg = StatsCfg::default();
        crate::stats::table::build_table(&cfg.table[0], &means, &cfg)
    }

    #[test]
    fn polars_and_plain_csv_are_the_same_bytes() {
        let t = table();
        let plain = to_csv_plain(&t);
        assert_eq!(to_csv(&t).unwrap(), plain);
        #[cfg(feature = "tables")]
        assert_eq!(
            crate::stats::frames::table_csv(&t, &COLUMNS, numbers).unwrap(),
            plain
        );
        assert!(plain.starts_with("variable,load_kg,n,mean_noexo"));
    }

    #[test]
    fn markdown_has_units_in_headers() {
        let md = to_markdown(&table(), &StatsCfg::default());
        assert!(md.contains("No exo, mean ± SD (%MVC)"), "{md}");
        assert!(md.contains("| peak_pct_mvc_LES | 8 | 4 |"), "{md}");
    }
}
