//! The sagittal plane and the projection of markers into it.
//!
//! Axes: `up` is the lab's vertical (Vicon: +Z); `anterior` is the horizontal
//! direction the subject faces, from the pelvis markers (the horizontal part of
//! PSIS -> ASIS, averaged over the standing phase) unless the pipeline fixes it.
//! Planar coordinates are x = p·anterior (forward), y = p·up, in metres.

use crate::model::Markers;

/// The sagittal frame of a trial.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SagittalFrame {
    /// Unit vertical.
    pub up: [f64; 3],
    /// Unit anterior, perpendicular to `up`.
    pub anterior: [f64; 3],
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Anterior direction from the mean of `to - from` over frames `0..standing`,
/// with its vertical part removed. `None` when a marker has no valid frame there
/// or the horizontal part is shorter than 1 cm.
pub fn anterior_from(
    markers: &Markers,
    from: usize,
    to: usize,
    standing: usize,
    up: [f64; 3],
) -> Option<[f64; 3]> {
    let mut sum = [0.0; 3];
    let mut count = 0;
    for f in 0..standing.min(markers.frames()) {
        let (a, b) = (markers.positions[from][f], markers.positions[to][f]);
        if a.iter().chain(b.iter()).any(|v| v.is_nan()) {
            continue;
        }
        for k in 0..3 {
            sum[k] += b[k] - a[k];
        }
        count += 1;
    }
    if count == 0 {
        return None;
    }
    let v = sum.map(|s| s / count as f64);
    let vu = dot(v, up);
    let h = [v[0] - vu * up[0], v[1] - vu * up[1], v[2] - vu * up[2]];
    let norm = dot(h, h).sqrt();
    if !(norm >= 0.01) {
        return None;
    }
    Some(h.map(|c| c / norm))
}

/// Planar marker trajectories.
#[derive(Debug, Clone, PartialEq)]
pub struct Planar {
    /// Rate, Hz.
    pub rate_hz: f64,
    /// Time of frame 0, s.
    pub start_s: f64,
    /// Marker names.
    pub names: Vec<String>,
    /// `points[m][f] = [x, y]`, metres.
    pub points: Vec<Vec<[f64; 2]>>,
}

impl Planar {
    /// Index of a marker.
    pub fn index(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }

    /// Number of frames.
    pub fn frames(&self) -> usize {
        self.points.first().map_or(0, Vec::len)
    }
}

/// Project markers into the sagittal frame.
pub fn project(markers: &Markers, frame: &SagittalFrame) -> Planar {
    Planar {
        rate_hz: markers.rate_hz,
        start_s: markers.start_s,
        names: markers.names.clone(),
        points: markers
            .positions
            .iter()
            .map(|traj| {
                traj.iter()
                    .map(|p| [dot(*p, frame.anterior), dot(*p, frame.up)])
                    .collect()
            })
            .collect(),
    }
}
