//! Telling a hung SUMO from a busy one, without a clock inside SUMO: a SUMO that loads or
//! steps uses CPU time, and one that waits for something that never comes (an input that is
//! a pipe nobody writes, a process stopped with SIGSTOP, a client it waits for) uses none.
//! SUMO's own step log cannot tell them apart: written to a file, it is buffered and arrives
//! in 4 KB blocks, minutes apart on a slow network.

use std::time::{Duration, Instant};

/// How long a SUMO that bumpyield waits on may use no CPU time before it is taken for hung
/// (and stopped): loading a city's network or stepping a busy one never pauses for a second.
pub const HUNG_AFTER: Duration = Duration::from_secs(60);

/// How often the watchdog reads the process's CPU time.
const LOOK_EVERY: Duration = Duration::from_millis(500);

/// Watches one process's CPU time (on Linux, from `/proc/PID/stat`; elsewhere it never
/// fires).
#[derive(Debug)]
pub(crate) struct Watchdog {
    pid: u32,
    hung_after: Duration,
    cpu_ticks: Option<u64>,
    /// When its CPU time last changed (or the watch began).
    busy_at: Instant,
    looked_at: Instant,
}

impl Watchdog {
    pub(crate) fn new(pid: u32, hung_after: Duration) -> Self {
        let now = Instant::now();
        Self {
            pid,
            hung_after,
            cpu_ticks: cpu_ticks(pid),
            busy_at: now,
            looked_at: now,
        }
    }

    /// `Some(idle)` once the process has used no CPU time for the watch's bound.
    pub(crate) fn hung(&mut self) -> Option<Duration> {
        let now = Instant::now();
        if now.duration_since(self.looked_at) < LOOK_EVERY {
            return None;
        }
        self.looked_at = now;
        let ticks = cpu_ticks(self.pid)?;
        if self.cpu_ticks != Some(ticks) {
            self.cpu_ticks = Some(ticks);
            self.busy_at = now;
        }
        let idle = now.duration_since(self.busy_at);
        (idle >= self.hung_after).then_some(idle)
    }
}

/// The user and system CPU time a process has used, in clock ticks (`/proc/PID/stat` fields
/// 14 and 15, counted after the command name, which may hold spaces and parentheses).
fn cpu_ticks(pid: u32) -> Option<u64> {
    ticks_in(&std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?)
}

fn ticks_in(stat: &str) -> Option<u64> {
    let after_name = &stat[stat.rfind(')')? + 1..];
    let mut fields = after_name.split_whitespace().skip(11);
    let user: u64 = fields.next()?.parse().ok()?;
    let system: u64 = fields.next()?.parse().ok()?;
    Some(user + system)
}

#[cfg(all(test, target_os = "linux"))]
mod tests {
    use super::*;
    use std::process::Command;

    #[test]
    fn a_sleeping_process_is_hung_and_a_busy_one_is_not() {
        let mut sleeper = Command::new("sleep").arg("30").spawn().expect("sleep");
        let mut busy = Command::new("sh")
            .args(["-c", "while :; do :; done"])
            .spawn()
            .expect("sh");
        let bound = Duration::from_millis(1500);
        let (mut slept, mut worked) = (
            Watchdog::new(sleeper.id(), bound),
            Watchdog::new(busy.id(), bound),
        );
        let start = Instant::now();
        let mut sleeper_hung = None;
        while start.elapsed() < Duration::from_secs(4) {
            sleeper_hung = sleeper_hung.or(slept.hung());
            assert_eq!(worked.hung(), None, "a process at work is never hung");
            std::thread::sleep(Duration::from_millis(50));
        }
        for child in [&mut sleeper, &mut busy] {
            child.kill().ok();
            child.wait().ok();
        }
        assert!(sleeper_hung.is_some_and(|idle| idle >= bound));
    }

    #[test]
    fn cpu_time_is_read_past_a_command_name_with_spaces_and_parentheses() {
        let stat = "4242 (a) b (c)) S 1 4242 4242 0 -1 4194560 120 0 0 0 37 5 0 0 20 0 1 0";
        assert_eq!(ticks_in(stat), Some(42));
        assert!(cpu_ticks(std::process::id()).is_some());
    }
}
