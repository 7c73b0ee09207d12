//! What a command shows on the terminal besides its result: the one progress bar and
//! spinner (on stderr), and the clock the window's time to first frame is read from.

use indicatif::{ProgressBar, ProgressStyle};

/// When the program started: the window's time to first frame is measured from it (the
/// binary sets it first thing; unset, from the first call that reads it).
pub static STARTED: std::sync::OnceLock<std::time::Instant> = std::sync::OnceLock::new();

/// The one progress bar of every long command: on stderr (indicatif draws nothing when stderr
/// is not a terminal), counting `unit`s.
pub fn progress(len: u64, message: &str, unit: &str, hidden: bool) -> ProgressBar {
    if hidden {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(len);
    bar.set_style(
        ProgressStyle::with_template(&format!("{{msg}} [{{bar:40}}] {{pos}}/{{len}} {unit}, {{per_sec}}, eta {{eta}}"))
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    bar.set_message(message.to_owned());
    bar
}

/// A spinner with `message` (for steps whose length is not known).
pub fn spinner(message: &str) -> ProgressBar {
    let spinner = ProgressBar::new_spinner().with_message(message.to_owned());
    spinner.enable_steady_tick(std::time::Duration::from_millis(120));
    spinner
}
