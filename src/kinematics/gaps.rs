//! Gap filling: cubic-spline interpolation across gaps of at most
//! `max_gap_frames`, from the valid frames on both sides (a natural cubic spline
//! through every valid frame of the marker, per coordinate). A longer gap, or a
//! gap touching the start or end of the trial, is reported with the marker, the
//! frames and the times.

use crate::model::Markers;
use crate::signal::spline::Spline;

/// A run of gap frames of one marker.
#[derive(Debug, Clone, PartialEq)]
pub struct GapRun {
    /// Marker name.
    pub marker: String,
    /// First gap frame (file numbering).
    pub first_frame: i64,
    /// Last gap frame (file numbering).
    pub last_frame: i64,
    /// Time of the first gap frame, s.
    pub t0: f64,
    /// Time of the last gap frame, s.
    pub t1: f64,
    /// Where it is: interior, or touching the start or end.
    pub place: GapPlace,
}

impl GapRun {
    /// Number of frames.
    pub fn len(&self) -> usize {
        (self.last_frame - self.first_frame + 1) as usize
    }

    /// Never empty.
    pub fn is_empty(&self) -> bool {
        false
    }
}

/// Where a gap is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GapPlace {
    /// Valid frames on both sides.
    Interior,
    /// The trial starts in the gap.
    Start,
    /// The trial ends in the gap.
    End,
}

impl std::fmt::Display for GapRun {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let place = match self.place {
            GapPlace::Interior => "",
            GapPlace::Start => " at the start of the trial",
            GapPlace::End => " at the end of the trial",
        };
        write!(
            f,
            "marker `{}`: gap of {} frames{place}, frames {}-{} ({:.3}-{:.3} s)",
            self.marker,
            self.len(),
            self.first_frame,
            self.last_frame,
            self.t0,
            self.t1
        )
    }
}

/// What filling did to one marker.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FillReport {
    /// Point-frames filled by spline.
    pub filled: usize,
    /// Gaps that could not be filled (too long, or at an end).
    pub unfilled: Vec<GapRun>,
}

/// Runs of gap frames of marker `m` as (start index, length).
pub fn gap_runs(markers: &Markers, m: usize) -> Vec<(usize, usize)> {
    let pos = &markers.positions[m];
    let mut runs = Vec::new();
    let mut i = 0;
    while i < pos.len() {
        if pos[i].iter().any(|v| v.is_nan()) {
            let start = i;
            while i < pos.len() && pos[i].iter().any(|v| v.is_nan()) {
                i += 1;
            }
            runs.push((start, i - start));
        } else {
            i += 1;
        }
    }
    runs
}

/// Fill the gaps of marker `m` that are interior and at most `max_gap` frames
/// long; report the others (left as NaN).
pub fn fill_marker(markers: &mut Markers, m: usize, max_gap: usize) -> FillReport {
    let runs = gap_runs(markers, m);
    let mut report = FillReport::default();
    if runs.is_empty() {
        return report;
    }
    let n = markers.frames();
    let mut fillable = Vec::new();
    for &(start, len) in &runs {
        let place = if start == 0 {
            GapPlace::Start
        } else if start + len == n {
            GapPlace::End
        } else {
            GapPlace::Interior
        };
        if place != GapPlace::Interior || len > max_gap {
            report.unfilled.push(GapRun {
                marker: markers.names[m].clone(),
                first_frame: markers.first_frame + start as i64,
                last_frame: markers.first_frame + (start + len - 1) as i64,
                t0: markers.time_of(start),
                t1: markers.time_of(start + len - 1),
                place,
            });
        } else {
            fillable.push((start, len));
        }
    }
    if fillable.is_empty() {
        return report;
    }
    let pos = &markers.positions[m];
    let valid: Vec<usize> = (0..n)
        .filter(|&f| pos[f].iter().all(|v| !v.is_nan()))
        .collect();
    if valid.len() < 2 {
        return report;
    }
    let t: Vec<f64> = valid.iter().map(|&f| f as f64).collect();
    let splines: Vec<Spline> = (0..3)
        .map(|axis| {
            let y: Vec<f64> = valid.iter().map(|&f| pos[f][axis]).collect();
            Spline::new(&t, &y)
        })
        .collect();
    let pos = &mut markers.positions[m];
    for (start, len) in fillable {
        for f in start..start + len {
            for (axis, s) in splines.iter().enumerate() {
                pos[f][axis] = s.eval(f as f64);
            }
            report.filled += 1;
        }
    }
    report
}

#[cfg(test)]
mod tests {
    use super::*;

    fn markers(n: usize) -> Markers {
        Markers {
            descriptions: Vec::new(),
            events: Vec::new(),
            rate_hz: 100.0,
            first_frame: 11,
            start_s: 0.1,
            names: vec!["T12".into()],
            positions: vec![
                (0..n)
                    .map(|i| [i as f64 * 0.01, (i as f64 * 0.05).sin(), 1.0])
                    .collect(),
            ],
        }
    }

    #[test]
    fn interior_gaps_are_filled_long_and_edge_gaps_reported() {
        let mut m = markers(200);
        let truth = m.positions[0].clone();
        for f in (50..60).chain(0..3).chain(100..130) {
            m.positions[0][f] = [f64::NAN; 3];
        }
        let r = fill_marker(&mut m, 0, 20);
        assert_eq!(r.filled, 10);
        assert_eq!(r.unfilled.len(), 2);
        assert_eq!(r.unfilled[0].place, GapPlace::Start);
        assert_eq!(r.unfilled[1].len(), 30);
        assert_eq!(r.unfilled[1].first_frame, 111);
        assert_eq!(
            r.unfilled[1].to_string(),
            "marker `T12`: gap of 30 frames, frames 111-140 (1.100-1.390 s)"
        );
        for f in 50..60 {
            for a in 0..3 {
                assert!((m.positions[0][f][a] - truth[f][a]).abs() < 2e-3);
            }
        }
    }
}
