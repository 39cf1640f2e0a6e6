//! `provenance.json`: what produced the outputs — tool version, the resolved
//! pipeline, the sha256 of every input file (paths relative to the study), the
//! MVC audit, gap and flag counts, and the failures. No timestamps, no absolute
//! paths: the file is byte-identical across runs.

use std::path::Path;

use serde_json::{Value, json};

use crate::pipeline::config::Pipeline;
use crate::pipeline::runner::{Failure, SessionOutput};

fn rel(path: &Path, base: &Path) -> String {
    let p = path.strip_prefix(base).unwrap_or(path);
    p.to_string_lossy().replace('\\', "/")
}

/// The provenance document.
pub fn provenance(
    p: &Pipeline,
    sessions: &[SessionOutput],
    failures: &[Failure],
    input: &Path,
    base: &Path,
) -> String {
    let pipeline = serde_json::to_value(p).expect("a pipeline serialises");
    let mut inputs = Vec::new();
    let mut subjects = Vec::new();
    for s in sessions {
        let folder = input.join(&s.subject.id);
        let dir = if folder.is_dir() {
            folder
        } else {
            input.to_path_buf()
        };
        for (file, sha) in &s.inputs {
            inputs.push(json!({"file": rel(&dir.join(file), base), "sha256": sha}));
        }
        let filled: f64 =
            s.qc.iter()
                .filter(|q| q.item == "filled_frames")
                .map(|q| q.value)
                .sum();
        let flags = s.qc.iter().filter(|q| q.flag).count();
        subjects.push(json!({
            "subject": s.subject.id,
            "mass_kg": s.subject.mass_kg,
            "height_m": s.subject.height_m,
            "trials_processed": s.curves.len(),
            "trials_failed": s.failures.len(),
            "filled_point_frames": filled,
            "flags": flags,
            "mvc": s.mvc,
        }));
    }
    let failures: Vec<Value> = failures
        .iter()
        .map(|f| json!({"session": f.session, "trial": f.trial, "error": f.error_relative()}))
        .collect();
    let doc = json!({
        "tool": "spinelab",
        "version": env!("CARGO_PKG_VERSION"),
        "features": {"tables": cfg!(feature = "tables")},
        "pipeline": pipeline,
        "inputs": inputs,
        "subjects": subjects,
        "failures": failures,
    });
    let mut s = serde_json::to_string_pretty(&doc).expect("JSON serialises");
    s.push('\n');
    s
}
