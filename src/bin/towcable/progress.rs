//! Progress on stderr: a bar on a terminal, plain lines into a log (a job's stderr, a pipe),
//! nothing with `--quiet`.

use std::io::IsTerminal;
use std::sync::Mutex;
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// A plain line at least every tenth of the work, and at most one every this long.
const PLAIN_EVERY: Duration = Duration::from_secs(10);

/// Progress of one long job, counted in `unit`s.
pub struct Progress {
    bar: Option<ProgressBar>,
    plain: Option<Mutex<Plain>>,
}

struct Plain {
    label: String,
    unit: &'static str,
    length: u64,
    position: u64,
    message: String,
    start: Instant,
    last: Option<Instant>,
    last_tenth: u64,
    scale: f64,
}

impl Plain {
    fn report(&mut self, force: bool) {
        let tenth = (10 * self.position).checked_div(self.length).unwrap_or(0);
        let now = Instant::now();
        let due = self.last.is_none_or(|l| now - l >= PLAIN_EVERY);
        if force || (tenth > self.last_tenth && due) {
            let pct = (100 * self.position).checked_div(self.length).unwrap_or(0);
            let (pos, len) = (self.position as f64 / self.scale, self.length as f64 / self.scale);
            let msg = if self.message.is_empty() { String::new() } else { format!("  {}", self.message) };
            eprintln!(
                "{}: {pct:>3}% ({pos:.0}/{len:.0} {}){msg} [{:.0} s]",
                self.label,
                self.unit,
                (now - self.start).as_secs_f64()
            );
            self.last = Some(now);
            self.last_tenth = tenth;
        }
    }
}

impl Progress {
    /// `label` names the job in plain lines; `template` is the bar's (indicatif's syntax);
    /// positions are counted in `unit`s times `scale` (e.g. tenths of a second).
    pub fn new(quiet: bool, label: &str, unit: &'static str, scale: f64, template: &str) -> Self {
        if quiet {
            return Self { bar: None, plain: None };
        }
        if std::io::stderr().is_terminal() {
            let bar = ProgressBar::with_draw_target(None, ProgressDrawTarget::stderr());
            bar.set_style(ProgressStyle::with_template(template).unwrap_or_else(|_| ProgressStyle::default_bar()));
            return Self { bar: Some(bar), plain: None };
        }
        let plain = Plain {
            label: label.to_string(),
            unit,
            length: 0,
            position: 0,
            message: String::new(),
            start: Instant::now(),
            last: None,
            last_tenth: 0,
            scale,
        };
        Self { bar: None, plain: Some(Mutex::new(plain)) }
    }

    fn with_plain(&self, f: impl FnOnce(&mut Plain)) {
        if let Some(p) = &self.plain {
            if let Ok(mut p) = p.lock() {
                f(&mut p);
            }
        }
    }

    pub fn set_length(&self, length: u64) {
        if let Some(b) = &self.bar {
            b.set_length(length);
        }
        self.with_plain(|p| p.length = length);
    }

    pub fn set_position(&self, position: u64) {
        if let Some(b) = &self.bar {
            b.set_position(position);
        }
        self.with_plain(|p| {
            p.position = position;
            p.report(false);
        });
    }

    pub fn inc(&self, by: u64) {
        if let Some(b) = &self.bar {
            b.inc(by);
        }
        self.with_plain(|p| {
            p.position += by;
            p.report(false);
        });
    }

    pub fn set_message(&self, message: String) {
        self.with_plain(|p| p.message.clone_from(&message));
        if let Some(b) = &self.bar {
            b.set_message(message);
        }
    }

    /// Clears the bar; a log gets the last line.
    pub fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
        self.with_plain(|p| {
            if p.last.is_none() || p.last_tenth < 10 {
                p.report(true);
            }
        });
    }
}
