//! The command line's progress display (part of the `spinelab` binary, not of
//! the library): an indicatif bar on a terminal, one line per session
//! otherwise.

use std::io::IsTerminal;
use std::sync::OnceLock;

use spinelab::run::Progress;

/// Progress on stderr.
#[derive(Debug, Default)]
pub struct Terminal {
    bar: OnceLock<Option<indicatif::ProgressBar>>,
}

impl Progress for Terminal {
    fn start(&self, total: usize) {
        let bar = std::io::stderr().is_terminal().then(|| {
            let bar = indicatif::ProgressBar::new(total as u64);
            bar.set_style(
                indicatif::ProgressStyle::with_template(
                    "{spinner} [{elapsed_precise}] {bar:30} {pos}/{len} sessions {msg}",
                )
                .expect("valid template"),
            );
            bar
        });
        let _ = self.bar.set(bar);
    }

    fn session(&self, name: &str, detail: &str) {
        match self.bar.get() {
            Some(Some(b)) => {
                b.set_message(name.to_string());
                b.inc(1);
            }
            _ => eprintln!("spinelab: {name}: {detail}"),
        }
    }

    fn finish(&self) {
        if let Some(Some(b)) = self.bar.get() {
            b.finish_and_clear();
        }
    }
}
