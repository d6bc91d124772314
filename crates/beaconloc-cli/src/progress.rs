//! Progress bars on a terminal, silence when piped.

use std::io::IsTerminal;

use indicatif::{ProgressBar, ProgressStyle};

/// A [`beaconloc::pipeline::LocateObserver`] that drives an indicatif bar,
/// shown only when stderr is a terminal.
pub struct Bar {
    bar: Option<ProgressBar>,
}

impl Bar {
    pub fn new(label: &str) -> Self {
        if !std::io::stderr().is_terminal() {
            return Bar { bar: None };
        }
        let bar = ProgressBar::new(1000);
        if let Ok(style) = ProgressStyle::with_template("{prefix:>22} [{bar:30}] {percent:>3}% {elapsed}") {
            bar.set_style(style.progress_chars("=> "));
        }
        bar.set_prefix(label.to_string());
        Bar { bar: Some(bar) }
    }
}

impl beaconloc::pipeline::LocateObserver for Bar {
    fn progress(&mut self, done_s: f64, total_s: f64) {
        if let Some(b) = &self.bar {
            if total_s > 0.0 {
                b.set_position(((done_s / total_s).clamp(0.0, 1.0) * 1000.0) as u64);
            }
        }
    }
}

impl Drop for Bar {
    fn drop(&mut self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}
