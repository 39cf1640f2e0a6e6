//! Helpers shared by the integration tests.

use std::path::PathBuf;

use serde_json::Value;

/// The repository root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Load a reference file from `fixtures/ref/`.
pub fn reference(name: &str) -> Value {
    let path = root().join("fixtures/ref").join(name);
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).expect("reference JSON parses")
}

/// A JSON number, or NaN/inf written as strings.
pub fn num(v: &Value) -> f64 {
    match v {
        Value::Number(n) => n.as_f64().expect("finite"),
        Value::String(s) => match s.as_str() {
            "nan" => f64::NAN,
            "inf" => f64::INFINITY,
            "-inf" => f64::NEG_INFINITY,
            other => panic!("not a number: {other}"),
        },
        other => panic!("not a number: {other}"),
    }
}

/// A JSON array of numbers.
pub fn nums(v: &Value) -> Vec<f64> {
    v.as_array().expect("array").iter().map(num).collect()
}

/// `a` zipped with `b`, which must be as long: a plain `zip` stops at the
/// shorter side, so a result missing its tail would pass unseen.
pub fn zip_eq<'a, A, B>(
    a: &'a [A],
    b: &'a [B],
    what: &str,
) -> impl Iterator<Item = (&'a A, &'a B)> {
    assert_eq!(a.len(), b.len(), "{what}: lengths differ");
    a.iter().zip(b)
}

/// Track the largest deviation seen, for the report printed by each test.
#[derive(Debug, Default)]
pub struct Worst {
    pub abs: f64,
    pub what: String,
}

impl Worst {
    /// Compare `got` with `want` within `tol` (absolute), NaN matching NaN and
    /// infinities matching exactly.
    pub fn check(&mut self, what: &str, got: f64, want: f64, tol: f64) {
        if want.is_nan() || want.is_infinite() {
            assert!(
                (want.is_nan() && got.is_nan()) || got == want,
                "{what}: got {got}, want {want}"
            );
            return;
        }
        let dev = (got - want).abs();
        assert!(
            dev <= tol,
            "{what}: got {got}, want {want} (|diff| {dev:e} > {tol:e})"
        );
        if dev > self.abs {
            self.abs = dev;
            self.what = what.to_string();
        }
    }

    /// Compare a p-value (or any quantity spanning decades): within `tol`
    /// absolute from 1e-3 up, and below it relatively, to `tol · 1e3` of
    /// `want` (the digits an absolute `tol` keeps at 1e-3), so a tiny
    /// reference is still checked rather than passing under an absolute
    /// bound larger than itself.
    pub fn check_p(&mut self, what: &str, got: f64, want: f64, tol: f64) {
        if want.is_finite() && want.abs() < 1e-3 {
            let rel = (got - want).abs() / want.abs().max(f64::MIN_POSITIVE);
            assert!(
                rel <= tol * 1e3 || got == want,
                "{what}: got {got:e}, want {want:e} (relative {rel:e} > {:e})",
                tol * 1e3
            );
            return;
        }
        self.check(what, got, want, tol);
    }

    pub fn report(&self, label: &str) {
        println!("{label}: largest deviation {:e} ({})", self.abs, self.what);
    }
}

/// Real data folder `../shared/data/real`. A missing folder fails the test
/// (a check that cannot run must not pass); `SPINELAB_WITHOUT_SHARED=1` is the
/// explicit opt-out, which skips the real-file checks with a notice.
pub fn real_data() -> Option<PathBuf> {
    let dir = root().join("../shared/data/real");
    if dir.is_dir() {
        return Some(dir);
    }
    if std::env::var("SPINELAB_WITHOUT_SHARED").is_ok_and(|v| v == "1") {
        eprintln!(
            "notice: {} is absent and SPINELAB_WITHOUT_SHARED=1: skipping the real-file checks",
            dir.display()
        );
        return None;
    }
    panic!(
        "{} is missing: the real-file tests need it (set SPINELAB_WITHOUT_SHARED=1 to skip them knowingly)",
        dir.display()
    );
}

/// A deterministic pseudo-random generator for test inputs and damage
/// positions: the 64-bit LCG of `tools/refgen.py` (Knuth's MMIX constants).
pub struct Lcg(pub u64);

impl Lcg {
    /// The next state.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        self.0
    }

    /// Uniform in [0, 1), from the top 53 bits.
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / 2f64.powi(53)
    }

    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }

    /// An index below `n`, from the top 31 bits.
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() >> 33) as usize % n
    }
}

/// The deterministic test input of `tools/refgen.py` (`lcg_signal`): a 64-bit
/// LCG mapped to [-0.5, 0.5), amplitude-modulated by a triangle of 400 samples,
/// offset by 0.25 — the same doubles as numpy computes.
pub fn lcg_signal(n: usize, seed: u64) -> Vec<f64> {
    let mut rng = Lcg(seed);
    (0..n)
        .map(|i| {
            let u = rng.unit() - 0.5;
            let tri = (i % 400) as f64 / 400.0;
            u * (1.0 + 3.0 * tri) + 0.25
        })
        .collect()
}

/// Every file under `dir` as (path relative to `dir`, bytes), sorted.
pub fn study_files(dir: &std::path::Path) -> Vec<(PathBuf, Vec<u8>)> {
    fn collect(dir: &std::path::Path, base: &std::path::Path, out: &mut Vec<(PathBuf, Vec<u8>)>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                collect(&p, base, out);
            } else {
                out.push((
                    p.strip_prefix(base).unwrap().to_path_buf(),
                    std::fs::read(&p).unwrap(),
                ));
            }
        }
    }
    let mut files = Vec::new();
    collect(dir, dir, &mut files);
    files.sort();
    files
}

/// Run the study at `src` into `out` with the default pipeline, quietly;
/// every trial must succeed.
pub fn run_quiet(src: &std::path::Path, out: &std::path::Path) {
    use spinelab::pipeline::Pipeline;
    use spinelab::run::{RunOptions, run_study};
    let opts = RunOptions {
        out: out.to_path_buf(),
        signals: false,
        base: None,
        strict: false,
        force: false,
    };
    let r = run_study(src, &Pipeline::default(), &opts, &spinelab::run::Quiet).unwrap();
    assert!(r.failures.is_empty(), "{:?}", r.failures);
}
