//! Flexion–extension cycles and time normalisation.
//!
//! A cycle starts when the cycle angle (default: trunk) rises above `onset_deg`,
//! has its maximum flexion in between, and ends when the angle falls back below
//! `onset_deg`. Crossing times are interpolated linearly between frames.
//! Excursions shorter than `min_duration_s` are not cycles.
//!
//! Normalisation to `points` samples (101 = 0..100 %): `piecewise` maps onset ->
//! maximum to 0-50 % and maximum -> end to 50-100 %; `linear` maps onset -> end to
//! 0-100 %. A curve is read at the warped times by linear interpolation, whatever
//! its own rate (EMG 2000 Hz, markers 200 Hz), on the shared time base.

use serde::{Deserialize, Serialize};

/// Time normalisation of a cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Warp {
    /// Onset -> max flexion = 0-50 %, max flexion -> end = 50-100 %.
    Piecewise,
    /// Onset -> end = 0-100 % linearly.
    Linear,
}

/// One cycle, in seconds on the trial's time base.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cycle {
    /// Onset time.
    pub t_onset: f64,
    /// Time of maximum flexion.
    pub t_max: f64,
    /// End time.
    pub t_end: f64,
    /// Maximum of the cycle angle, degrees.
    pub max_deg: f64,
}

/// Find the cycles of `angle_deg` sampled at `rate_hz` from `start_s`.
pub fn find_cycles(
    angle_deg: &[f64],
    rate_hz: f64,
    start_s: f64,
    onset_deg: f64,
    min_duration_s: f64,
) -> Vec<Cycle> {
    let n = angle_deg.len();
    let t = |i: f64| start_s + i / rate_hz;
    let cross = |i: usize| -> f64 {
        // crossing between frames i-1 and i
        let (a, b) = (angle_deg[i - 1], angle_deg[i]);
        let frac = if b != a {
            (onset_deg - a) / (b - a)
        } else {
            0.0
        };
        t(i as f64 - 1.0 + frac)
    };
    let mut cycles = Vec::new();
    let mut i = 1;
    while i < n {
        if angle_deg[i - 1] <= onset_deg && angle_deg[i] > onset_deg {
            let on = i;
            let mut j = i;
            while j < n && angle_deg[j] > onset_deg {
                j += 1;
            }
            if j == n {
                break; // never returned: not a complete cycle
            }
            let (kmax, vmax) = (on..j).fold((on, f64::NEG_INFINITY), |b, k| {
                if angle_deg[k] > b.1 {
                    (k, angle_deg[k])
                } else {
                    b
                }
            });
            let c = Cycle {
                t_onset: cross(on),
                t_max: t(kmax as f64),
                t_end: cross(j),
                max_deg: vmax,
            };
            if c.t_end - c.t_onset >= min_duration_s {
                cycles.push(c);
            }
            i = j + 1;
        } else {
            i += 1;
        }
    }
    cycles
}

/// Whether `e` is the event `name`: its label, or its context and label
/// (`Left Foot Strike`).
pub fn event_is(e: &crate::model::Event, name: &str) -> bool {
    let name = name.trim();
    e.label == name || format!("{} {}", e.context, e.label).trim() == name
}

/// The cycles the events mark: each `start` event to the first `end` event
/// after it (the next cycle may start only after that end); the time of
/// maximum flexion is the `max` event between them when one is named and
/// present, else the maximum of `angle_deg` (sampled at `rate_hz` from
/// `start_s`) between them. A cycle without an end, or shorter than
/// `min_duration_s`, is not one.
pub fn from_events(
    events: &[crate::model::Event],
    names: (&str, &str, Option<&str>),
    angle_deg: &[f64],
    rate_hz: f64,
    start_s: f64,
    min_duration_s: f64,
) -> Vec<Cycle> {
    let (start, end, max) = names;
    let mut ev: Vec<&crate::model::Event> = events.iter().collect();
    ev.sort_by(|a, b| a.time_s.total_cmp(&b.time_s));
    let mut cycles = Vec::new();
    let mut after = f64::NEG_INFINITY;
    for (i, s) in ev.iter().enumerate() {
        if !event_is(s, start) || s.time_s < after {
            continue;
        }
        let Some(e) = ev[i + 1..].iter().find(|e| event_is(e, end)) else {
            break;
        };
        let (t0, t1) = (s.time_s, e.time_s);
        after = t1;
        // the angle's maximum over the frames between the two events
        let frame = |t: f64| ((t - start_s) * rate_hz).clamp(0.0, angle_deg.len() as f64);
        let (from, to) = (frame(t0).ceil() as usize, frame(t1).floor() as usize);
        let window = &angle_deg[from.min(to)..(to + 1).min(angle_deg.len())];
        let (k, max_deg) = window
            .iter()
            .enumerate()
            .fold(
                (0, f64::NEG_INFINITY),
                |b, (k, &v)| if v > b.1 { (k, v) } else { b },
            );
        let marked = max.and_then(|m| {
            ev.iter()
                .find(|x| event_is(x, m) && x.time_s > t0 && x.time_s < t1)
        });
        let t_max = marked.map_or(start_s + (from + k) as f64 / rate_hz, |x| x.time_s);
        if t1 - t0 >= min_duration_s && max_deg.is_finite() {
            cycles.push(Cycle {
                t_onset: t0,
                t_max,
                t_end: t1,
                max_deg,
            });
        }
    }
    cycles
}

/// The time of normalised point k of `points` in a cycle.
pub fn warp_time(c: &Cycle, k: usize, points: usize, warp: Warp) -> f64 {
    let p = k as f64 / (points - 1) as f64;
    match warp {
        Warp::Linear => c.t_onset + p * (c.t_end - c.t_onset),
        Warp::Piecewise => {
            if p <= 0.5 {
                c.t_onset + 2.0 * p * (c.t_max - c.t_onset)
            } else {
                c.t_max + (2.0 * p - 1.0) * (c.t_end - c.t_max)
            }
        }
    }
}

/// Linear interpolation of a uniformly sampled curve at time `time`.
pub fn sample_at(x: &[f64], rate_hz: f64, start_s: f64, time: f64) -> f64 {
    if x.is_empty() {
        return f64::NAN;
    }
    let pos = ((time - start_s) * rate_hz).clamp(0.0, (x.len() - 1) as f64);
    let i = pos.floor() as usize;
    if i + 1 >= x.len() {
        return x[x.len() - 1];
    }
    let f = pos - i as f64;
    x[i] + f * (x[i + 1] - x[i])
}

/// Normalise a curve over a cycle to `points` samples.
pub fn normalise(
    x: &[f64],
    rate_hz: f64,
    start_s: f64,
    c: &Cycle,
    points: usize,
    warp: Warp,
) -> Vec<f64> {
    (0..points)
        .map(|k| sample_at(x, rate_hz, start_s, warp_time(c, k, points, warp)))
        .collect()
}

/// Sample indices `[from, to)` of a curve inside a cycle's time window.
pub fn window(c: &Cycle, rate_hz: f64, start_s: f64, len: usize) -> (usize, usize) {
    let from = ((c.t_onset - start_s) * rate_hz).ceil().max(0.0) as usize;
    let to = (((c.t_end - start_s) * rate_hz).floor() as usize + 1).min(len);
    (from.min(len), to)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ev(context: &str, label: &str, time_s: f64) -> crate::model::Event {
        crate::model::Event {
            context: context.into(),
            label: label.into(),
            time_s,
        }
    }

    #[test]
    fn events_mark_cycles_from_start_to_the_next_end() {
        // two stoops at 100 Hz from t = 0.5 s: peaks of 60 deg at 2.0 s and 6.0 s
        let angle: Vec<f64> = (0..900)
            .map(|i| {
                let t = 0.5 + i as f64 / 100.0;
                60.0 * ((-(t - 2.0f64).powi(2)).exp() + (-(t - 6.0f64).powi(2)).exp())
            })
            .collect();
        let events = [
            ev("General", "Start", 5.0),
            ev("General", "End", 7.2),
            ev("General", "Start", 1.0),
            ev("General", "Start", 1.1), // inside a cycle: not a second one
            ev("General", "End", 3.0),
            ev("General", "Bottom", 5.9),
            ev("General", "Start", 8.0), // no end after it
        ];
        let c = from_events(&events, ("Start", "End", None), &angle, 100.0, 0.5, 1.0);
        let got: Vec<(f64, f64, f64)> = c.iter().map(|c| (c.t_onset, c.t_max, c.t_end)).collect();
        assert_eq!(got, [(1.0, 2.0, 3.0), (5.0, 6.0, 7.2)]);
        assert!((c[0].max_deg - 60.0).abs() < 1e-3);
        // a marked maximum, context and label, and the minimum duration
        let names = ("General Start", "General End", Some("Bottom"));
        let c = from_events(&events, names, &angle, 100.0, 0.5, 2.1);
        assert_eq!(c.len(), 1);
        assert_eq!((c[0].t_onset, c[0].t_max, c[0].t_end), (5.0, 5.9, 7.2));
        assert!(
            from_events(
                &events,
                ("Left Start", "End", None),
                &angle,
                100.0,
                0.5,
                1.0
            )
            .is_empty()
        );
    }

    fn bump(n: usize, rate: f64) -> Vec<f64> {
        // 0 until 1 s, then a half sine of 4 s peaking at 3 s with 80 deg
        (0..n)
            .map(|i| {
                let t = i as f64 / rate;
                if (1.0..5.0).contains(&t) {
                    80.0 * (std::f64::consts::PI * (t - 1.0) / 4.0).sin()
                } else {
                    0.0
                }
            })
            .collect()
    }

    #[test]
    fn finds_a_cycle_at_the_known_times() {
        let x = bump(1200, 200.0);
        let c = find_cycles(&x, 200.0, 0.0, 5.0, 1.0);
        assert_eq!(c.len(), 1);
        let on = 1.0 + 4.0 / std::f64::consts::PI * (5.0f64 / 80.0).asin();
        assert!((c[0].t_onset - on).abs() < 1.0 / 200.0, "{c:?}");
        assert!((c[0].t_max - 3.0).abs() <= 1.0 / 200.0);
        assert!((c[0].t_end - (6.0 - on)).abs() < 1.0 / 200.0);
        let curve = normalise(&x, 200.0, 0.0, &c[0], 101, Warp::Piecewise);
        assert!((curve[50] - 80.0).abs() < 1e-6);
        assert!((curve[0] - 5.0).abs() < 0.1 && (curve[100] - 5.0).abs() < 0.1);
    }

    #[test]
    fn short_and_incomplete_excursions_are_not_cycles() {
        let mut x = vec![0.0; 400];
        for v in x.iter_mut().skip(100).take(50) {
            *v = 10.0;
        }
        for v in x.iter_mut().skip(350) {
            *v = 10.0;
        }
        assert!(find_cycles(&x, 200.0, 0.0, 5.0, 0.5).is_empty());
        assert_eq!(find_cycles(&x, 200.0, 0.0, 5.0, 0.1).len(), 1);
    }
}
