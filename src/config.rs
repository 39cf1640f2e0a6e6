//! What every configuration section shares: the error type of the
//! configuration files (`pipelines/*.toml`, `session.toml`, `study.toml`), a
//! collector that lets each section report all of its problems at once, and
//! [`Pattern`], a regular expression compiled once when the file is read.
//!
//! This module sits at the bottom of the layers (beside `model` and `units`):
//! the stage modules own their sections (`emg::EmgCfg`, `kinematics::PlaneCfg`,
//! ...) and validate them with a [`Problems`]; the pipeline composes them.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// A pipeline or session file that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("{}: cannot read: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// TOML syntax, an unknown key, or a value of the wrong type.
    #[error("{}:{line}:{column}: {message}", path.display())]
    Syntax {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// The parser's message, on one line.
        message: String,
    },
    /// A value that parses but cannot be used.
    #[error("{}: `{key}`: {message}", path.display())]
    Invalid {
        /// The file.
        path: PathBuf,
        /// The key, e.g. `emg.bandpass_hz` or `trial[3].file`.
        key: String,
        /// What is wrong and what was expected.
        message: String,
    },
    /// Several problems of one file, in file order (one line each).
    #[error("{}", .0.iter().map(ToString::to_string).collect::<Vec<_>>().join("\n"))]
    Many(Vec<ConfigError>),
}

impl ConfigError {
    /// An invalid value.
    pub fn invalid(path: &Path, key: impl Into<String>, message: impl Into<String>) -> Self {
        ConfigError::Invalid {
            path: path.to_path_buf(),
            key: key.into(),
            message: message.into(),
        }
    }

    /// Turn a `toml` error into a one-line error with line and column.
    pub fn from_toml(path: &Path, text: &str, err: &toml::de::Error) -> Self {
        let (line, column) = err.span().map_or((1, 1), |span| line_col(text, span.start));
        ConfigError::Syntax {
            path: path.to_path_buf(),
            line,
            column,
            message: plain_types(err.message().replace('\n', " ").trim()),
        }
    }
}

/// The parser's type names in words a user of the file knows.
fn plain_types(message: &str) -> String {
    let mut m = message.to_string();
    for (rust, plain) in [
        ("expected usize", "expected a whole number >= 0"),
        ("expected u32", "expected a whole number >= 0"),
        ("expected u64", "expected a whole number >= 0"),
        ("expected f64", "expected a number"),
        ("expected a boolean", "expected true or false"),
    ] {
        m = m.replace(rust, plain);
    }
    m
}

/// Collects the problems of a configuration file, so that a file with several
/// mistakes reports all of them (one line each) instead of the first.
#[derive(Debug)]
pub struct Problems<'a> {
    path: &'a Path,
    found: Vec<ConfigError>,
}

impl<'a> Problems<'a> {
    /// No problems yet, for the file `path`.
    pub fn new(path: &'a Path) -> Problems<'a> {
        Problems {
            path,
            found: Vec::new(),
        }
    }

    /// Record a problem with `key`.
    pub fn bad(&mut self, key: impl Into<String>, message: impl Into<String>) {
        self.found
            .push(ConfigError::invalid(self.path, key, message));
    }

    /// Record a problem with `key` unless `ok`.
    pub fn require(&mut self, ok: bool, key: &str, message: impl FnOnce() -> String) {
        if !ok {
            self.bad(key, message());
        }
    }

    /// How many problems `check` finds (for the sections' tests).
    #[cfg(test)]
    pub fn count(check: impl FnOnce(&mut Problems<'_>)) -> usize {
        let mut p = Problems::new(Path::new("p.toml"));
        check(&mut p);
        p.found.len()
    }

    /// `Ok` without problems, the problem itself for one, [`ConfigError::Many`]
    /// for several.
    pub fn finish(mut self) -> Result<(), ConfigError> {
        match self.found.len() {
            0 => Ok(()),
            1 => Err(self.found.remove(0)),
            _ => Err(ConfigError::Many(self.found)),
        }
    }
}

/// A regular expression of a configuration file, compiled once when the file
/// is read (a bad pattern is a parse error with its line and column); it
/// serialises back to the text it was written as.
#[derive(Debug, Clone)]
pub struct Pattern {
    text: String,
    regex: regex::Regex,
}

impl Pattern {
    /// Compile `text`.
    pub fn new(text: &str) -> Result<Pattern, regex::Error> {
        Ok(Pattern {
            text: text.to_string(),
            regex: regex::Regex::new(text)?,
        })
    }

    /// The compiled expression.
    pub fn regex(&self) -> &regex::Regex {
        &self.regex
    }

    /// The text as written.
    pub fn as_str(&self) -> &str {
        &self.text
    }
}

impl PartialEq for Pattern {
    fn eq(&self, other: &Pattern) -> bool {
        self.text == other.text
    }
}

impl Serialize for Pattern {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&self.text)
    }
}

impl<'de> Deserialize<'de> for Pattern {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Pattern, D::Error> {
        let text = String::deserialize(d)?;
        Pattern::new(&text).map_err(|e| serde::de::Error::custom(e.to_string().replace('\n', " ")))
    }
}

/// 1-based line and column of a byte offset.
fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before
        .rfind('\n')
        .map_or(before.len(), |i| before.len() - i - 1)
        + 1;
    (line, column)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn problems_reports_all_in_order() {
        let path = Path::new("p.toml");
        let mut p = Problems::new(path);
        p.bad("a", "first");
        p.require(false, "b", || "second".into());
        p.require(true, "c", || "never".into());
        let e = p.finish().unwrap_err();
        assert_eq!(e.to_string(), "p.toml: `a`: first\np.toml: `b`: second");
        assert!(Problems::new(path).finish().is_ok());
    }

    #[test]
    fn patterns_round_trip_and_refuse_bad_regexes() {
        let p: Pattern = serde_json::from_str(r#""^a(b)$""#).unwrap();
        assert!(p.regex().is_match("ab"));
        assert_eq!(serde_json::to_string(&p).unwrap(), r#""^a(b)$""#);
        assert!(serde_json::from_str::<Pattern>(r#""(""#).is_err());
    }

    #[test]
    fn type_names_are_in_words() {
        #[derive(Debug, serde::Deserialize)]
        #[allow(dead_code)]
        struct S {
            order: usize,
        }
        let text = "order = -1\n";
        let e = toml::from_str::<S>(text).unwrap_err();
        let msg = ConfigError::from_toml(Path::new("p.toml"), text, &e).to_string();
        assert!(
            msg.contains("expected a whole number >= 0") && !msg.contains("usize"),
            "{msg}"
        );
    }

    #[test]
    fn line_col_counts_from_one() {
        assert_eq!(super::line_col("ab\ncd", 0), (1, 1));
        assert_eq!(super::line_col("ab\ncd", 4), (2, 2));
    }
}
