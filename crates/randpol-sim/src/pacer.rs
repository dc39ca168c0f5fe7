//! Keeping a loop on wall-clock time: [`Pacer`].
//!
//! The simulator itself runs as fast as it is called; a bridge that should
//! look like a robot to its peers (1 kHz `LowState`) paces its loop with
//! this. Deadlines are absolute (start + k periods), so sleep overshoot
//! does not accumulate into drift; a loop body that takes longer than its
//! period is an overrun, counted, and the schedule restarts from now
//! rather than bursting to catch up (a robot never reports faster than its
//! rate), so the simulated clock then lags the wall clock by the overrun.

use std::time::{Duration, Instant};

/// What one [`Pacer::wait`] found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PaceTick {
    /// The deadline had already passed by more than a period: the loop
    /// body overran and the schedule was restarted.
    pub overrun: bool,
    /// How late the deadline was when `wait` was called (zero when on
    /// time).
    pub late: Duration,
}

/// Sleeps a loop to a fixed period on the monotonic clock.
#[derive(Debug, Clone)]
pub struct Pacer {
    period: Duration,
    next: Instant,
    ticks: u64,
    overruns: u64,
    max_late: Duration,
    lag: Duration,
}

impl Pacer {
    /// A pacer whose first deadline is one `period` from now.
    pub fn new(period: Duration) -> Self {
        assert!(!period.is_zero(), "a pacer needs a period > 0");
        Self {
            period,
            next: Instant::now() + period,
            ticks: 0,
            overruns: 0,
            max_late: Duration::ZERO,
            lag: Duration::ZERO,
        }
    }

    /// The 1 kHz pacer of a robot bridge (a 1 ms physics step per tick).
    pub fn khz() -> Self {
        Self::new(Duration::from_millis(1))
    }

    /// Sleeps until the next deadline and schedules the one after it.
    pub fn wait(&mut self) -> PaceTick {
        let now = Instant::now();
        self.ticks += 1;
        if now < self.next {
            std::thread::sleep(self.next - now);
            self.next += self.period;
            PaceTick {
                overrun: false,
                late: Duration::ZERO,
            }
        } else {
            let late = now - self.next;
            self.max_late = self.max_late.max(late);
            if late > self.period {
                // Restart from now: the periods missed are not made up.
                self.overruns += 1;
                self.lag += late;
                self.next = now + self.period;
                PaceTick {
                    overrun: true,
                    late,
                }
            } else {
                // Less than a period late: keep the absolute schedule, the
                // next wait absorbs it.
                self.next += self.period;
                PaceTick {
                    overrun: false,
                    late,
                }
            }
        }
    }

    pub fn period(&self) -> Duration {
        self.period
    }

    /// Waits so far.
    pub fn ticks(&self) -> u64 {
        self.ticks
    }

    /// Waits that found the loop more than a period behind.
    pub fn overruns(&self) -> u64 {
        self.overruns
    }

    /// The latest any deadline was found.
    pub fn max_late(&self) -> Duration {
        self.max_late
    }

    /// Wall-clock time lost to overruns: how far a loop that advances one
    /// step per tick has fallen behind real time.
    pub fn lag(&self) -> Duration {
        self.lag
    }
}
