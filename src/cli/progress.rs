//! Progress of a stage: a named bar with elapsed time, ETA and rate on a terminal, a plain line
//! every tenth of the way otherwise (with the time elapsed and the ETA), nothing with
//! `--quiet`.

use std::io::IsTerminal;
use std::sync::atomic::{AtomicUsize, Ordering};

pub struct Progress {
    bar: Option<indicatif::ProgressBar>,
    plain: bool,
    stage: String,
    unit: &'static str,
    total: usize,
    said: AtomicUsize,
    started: std::time::Instant,
}

impl Progress {
    /// `stage` names the stage ("weekday batch"), `unit` what is counted ("site-days").
    pub fn new(stage: &str, unit: &'static str, total: usize, quiet: bool) -> Self {
        let terminal = !quiet && std::io::stderr().is_terminal();
        let bar = terminal.then(|| {
            let bar = indicatif::ProgressBar::new(total as u64);
            let style = indicatif::ProgressStyle::with_template(&format!(
                "{{prefix}} [{{bar:30}}] {{pos}}/{{len}} {unit} ({{elapsed}} elapsed, ETA {{eta}}, {{per_sec}})"
            ))
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar());
            bar.set_style(style);
            bar.set_prefix(stage.to_string());
            bar
        });
        Self {
            bar,
            plain: !quiet && !terminal,
            stage: stage.to_string(),
            unit,
            total,
            said: AtomicUsize::new(0),
            started: std::time::Instant::now(),
        }
    }

    /// `done` of the total are done.
    pub fn set(&self, done: usize) {
        if let Some(bar) = &self.bar {
            bar.set_position(done as u64);
            return;
        }
        let tenth = done * 10 / self.total.max(1);
        if self.plain && self.said.fetch_max(tenth + 1, Ordering::Relaxed) < tenth + 1 {
            let elapsed = self.started.elapsed().as_secs_f64();
            let eta = if done > 0 && done < self.total {
                format!(
                    ", ETA {:.0} s",
                    elapsed * (self.total - done) as f64 / done as f64
                )
            } else {
                String::new()
            };
            crate::note!(
                "{}: {done}/{} {} ({elapsed:.1} s elapsed{eta})",
                self.stage,
                self.total,
                self.unit
            );
        }
    }

    pub fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}
