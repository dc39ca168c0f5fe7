//! Commands in flight: the latency line between a command's arrival and
//! the motors, a ring of fixed capacity so the 1 kHz loop never allocates.
//!
//! Only the last command that has arrived matters to a motor, so commands
//! due on the same tick collapse into one entry. With a latency of `L`
//! ticks, the entries waiting after a step are due on at most the next
//! `L + 1` ticks, which bounds the ring at `L + 1` entries.

use randpol_go2_sdk::MotorCmd;
use randpol_go2_sdk::motor::NUM_LEG_MOTORS;

/// The leg motors' part of a command.
pub type LegCommand = [MotorCmd; NUM_LEG_MOTORS];

#[derive(Debug, Clone, Copy)]
struct Entry {
    due: u64,
    cmd: LegCommand,
}

/// A FIFO of commands by due tick, non-decreasing.
#[derive(Debug, Clone)]
pub(crate) struct CommandQueue {
    ring: Vec<Entry>,
    head: usize,
    len: usize,
}

impl CommandQueue {
    /// Room for commands `latency_ticks` ahead.
    pub(crate) fn new(latency_ticks: u32) -> Self {
        let cap = latency_ticks as usize + 1;
        let empty = Entry {
            due: 0,
            cmd: [MotorCmd::default(); NUM_LEG_MOTORS],
        };
        Self {
            ring: vec![empty; cap],
            head: 0,
            len: 0,
        }
    }

    pub(crate) fn clear(&mut self) {
        self.head = 0;
        self.len = 0;
    }

    pub(crate) fn len(&self) -> usize {
        self.len
    }

    /// Queues `cmd` to take effect at tick `due` (never before the last
    /// queued one's). Returns true when it replaced a command due on the
    /// same tick, which then never reaches the motors.
    pub(crate) fn push(&mut self, due: u64, cmd: &LegCommand) -> bool {
        let cap = self.ring.len();
        if self.len > 0 {
            let last = &mut self.ring[(self.head + self.len - 1) % cap];
            debug_assert!(due >= last.due, "commands are queued in arrival order");
            if last.due >= due {
                last.cmd = *cmd;
                return true;
            }
        }
        if self.len == cap {
            // Unreachable while the caller pops every tick (see the module
            // docs); if not, the oldest is overtaken rather than the ring grown.
            self.head = (self.head + 1) % cap;
            self.len -= 1;
        }
        self.ring[(self.head + self.len) % cap] = Entry { due, cmd: *cmd };
        self.len += 1;
        false
    }

    /// Removes every command due by `tick` and returns the newest of them:
    /// the one the motors run from this tick on.
    pub(crate) fn pop_due(&mut self, tick: u64) -> Option<LegCommand> {
        let cap = self.ring.len();
        let mut out = None;
        while self.len > 0 && self.ring[self.head].due <= tick {
            out = Some(self.ring[self.head].cmd);
            self.head = (self.head + 1) % cap;
            self.len -= 1;
        }
        out
    }
}
