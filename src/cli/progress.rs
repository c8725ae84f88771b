//! Progress of a stage: a named bar with elapsed time, ETA and rate on a terminal, a plain line
//! every tenth of the way otherwise (with the time elapsed and the ETA), nothing with
//! `--quiet`. Once interrupted a stage counts no more (work that stops would count as done),
//! and its end says where it stopped.

use crate::cancel::Cancel;
use std::io::IsTerminal;
use std::sync::atomic::{AtomicUsize, Ordering};

pub struct Progress {
    bar: Option<indicatif::ProgressBar>,
    plain: bool,
    stage: String,
    unit: &'static str,
    total: usize,
    said: AtomicUsize,
    /// The most done before an interrupt.
    done: AtomicUsize,
    cancel: Cancel,
    started: std::time::Instant,
}

impl Progress {
    /// `stage` names the stage ("weekday batch"), `unit` what is counted ("site-days");
    /// counting stops at `cancel`.
    pub fn new(
        stage: &str,
        unit: &'static str,
        total: usize,
        quiet: bool,
        cancel: &Cancel,
    ) -> Self {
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
            done: AtomicUsize::new(0),
            cancel: cancel.clone(),
            started: std::time::Instant::now(),
        }
    }

    /// `done` of the total are done (not heard once interrupted).
    pub fn set(&self, done: usize) {
        if self.cancel.is_cancelled() {
            return;
        }
        self.done.fetch_max(done, Ordering::Relaxed);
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

    /// The stage's end; interrupted, it says how far the stage got.
    pub fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
        if let Some(line) = self.stopped() {
            crate::note!("{line}");
        }
    }

    /// How far an interrupted stage got (None when it was not interrupted, or is quiet).
    fn stopped(&self) -> Option<String> {
        let shown = self.bar.is_some() || self.plain;
        (shown && self.cancel.is_cancelled()).then(|| {
            format!(
                "{}: stopped at {}/{} {} ({:.1} s elapsed)",
                self.stage,
                self.done.load(Ordering::Relaxed),
                self.total,
                self.unit,
                self.started.elapsed().as_secs_f64()
            )
        })
    }
}
