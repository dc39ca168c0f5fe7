//! What `randpol train` prints while it runs: a progress bar on a terminal,
//! one plain line per log interval otherwise (logs stay greppable and free
//! of escape codes), and every log interval a summary block in the spirit
//! of rsl_rl's console output.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use randpol_core::runner::IterationLog;
use std::fmt::Write as _;
use std::io::{IsTerminal, Write as _};

/// A statistic that may not exist yet (no finished episode).
pub fn or_dash(v: Option<f64>, decimals: usize) -> String {
    v.map(|x| format!("{x:.decimals$}"))
        .unwrap_or_else(|| "-".into())
}

/// `3725.4` -> `"01:02:05"`; runs past a day keep counting hours.
pub fn hms(secs: f64) -> String {
    let s = secs.max(0.0).round() as u64;
    format!("{:02}:{:02}:{:02}", s / 3600, s / 60 % 60, s % 60)
}

/// Mean seconds per iteration of this invocation times the iterations left.
pub fn eta_secs(elapsed_here: f64, done_here: usize, remaining: usize) -> f64 {
    if done_here == 0 {
        return 0.0;
    }
    elapsed_here / done_here as f64 * remaining as f64
}

fn steps_per_sec(log: &IterationLog, steps_per_iter: usize) -> f64 {
    steps_per_iter as f64 / (log.collection_time + log.learning_time).max(1e-12)
}

/// The one-line progress report used when stdout is not a terminal.
pub fn plain_line(log: &IterationLog, max_it: usize, steps_per_iter: usize) -> String {
    format!(
        "it {:>5}/{max_it} | steps {:>10} | mean reward {:>9} | ep len {:>6} | {:>8.0} steps/s | collect {:.3}s learn {:.3}s",
        log.iteration,
        log.total_steps,
        or_dash(log.mean_reward, 2),
        or_dash(log.mean_episode_length, 1),
        steps_per_sec(log, steps_per_iter),
        log.collection_time,
        log.learning_time,
    )
}

const WIDTH: usize = 80;
const LABEL: usize = 35;

fn field(out: &mut String, label: &str, value: &str) {
    let _ = writeln!(out, "{:>LABEL$} {value}", format!("{label}:"));
}

/// The multi-line report printed every log interval.
pub fn summary_block(
    log: &IterationLog,
    max_it: usize,
    steps_per_iter: usize,
    total_time: f64,
    eta: f64,
) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "{}", "#".repeat(WIDTH));
    let title = format!("Learning iteration {}/{max_it}", log.iteration);
    let _ = writeln!(out, "{}", format!("{title:^WIDTH$}").trim_end());
    out.push('\n');
    field(
        &mut out,
        "Computation",
        &format!(
            "{:.0} steps/s (collection: {:.3}s, learning: {:.3}s)",
            steps_per_sec(log, steps_per_iter),
            log.collection_time,
            log.learning_time
        ),
    );
    let b = &log.collection;
    if b.env_parts.threads > 0 {
        // The collection line's parts, as `metrics.csv`'s Perf/*_time.
        let parts: Vec<String> = b
            .scalars(log.collection_time)
            .into_iter()
            .filter(|(k, _)| *k != randpol_core::log_keys::PERF_ENV_TIME)
            .map(|(k, v)| {
                let name = k.trim_start_matches("Perf/").trim_end_matches("_time");
                format!("{name} {v:.3}s")
            })
            .collect();
        field(&mut out, "Collection parts", &parts.join(", "));
    }
    let u = &log.update;
    field(&mut out, "Mean action std", &format!("{:.4}", u.mean_std));
    field(&mut out, "Mean value loss", &format!("{:.4}", u.value_loss));
    field(
        &mut out,
        "Mean surrogate loss",
        &format!("{:.4}", u.surrogate_loss),
    );
    field(&mut out, "Mean entropy", &format!("{:.4}", u.entropy));
    field(&mut out, "Mean reward", &or_dash(log.mean_reward, 2));
    field(
        &mut out,
        "Mean episode length",
        &or_dash(log.mean_episode_length, 2),
    );
    // Episode_Reward/*, Episode_Termination/*, Metrics/*, Curriculum/*: the
    // task's extras, in key order so the groups stay together.
    for (k, v) in log.extras.means() {
        field(&mut out, k, &format!("{v:.4}"));
    }
    let _ = writeln!(out, "{}", "-".repeat(WIDTH));
    field(&mut out, "Total timesteps", &log.total_steps.to_string());
    field(
        &mut out,
        "Iteration time",
        &format!("{:.2}s", log.collection_time + log.learning_time),
    );
    field(&mut out, "Total time", &hms(total_time));
    field(&mut out, "ETA", &hms(eta));
    out
}

/// The bar, or nothing when stdout is not a terminal.
pub struct Console {
    bar: Option<ProgressBar>,
}

impl Console {
    pub fn new(start_iteration: usize, max_iterations: usize) -> Self {
        let bar = std::io::stdout().is_terminal().then(|| {
            let bar = ProgressBar::with_draw_target(
                Some(max_iterations as u64),
                ProgressDrawTarget::stdout(),
            );
            bar.set_style(
                ProgressStyle::with_template("it {pos}/{len} [{wide_bar:.cyan/blue}] {msg}")
                    .expect("the template is valid")
                    .progress_chars("=> "),
            );
            bar.set_position(start_iteration as u64);
            bar
        });
        Console { bar }
    }

    pub fn is_bar(&self) -> bool {
        self.bar.is_some()
    }

    /// Prints `text` (which ends in a newline or not) above the bar.
    /// Write errors are ignored, unlike `println!`'s panic: after a SIGHUP
    /// (the terminal closed) stdout is gone, and the loop must still reach
    /// its final checkpoint.
    pub fn print(&self, text: &str) {
        let text = text.strip_suffix('\n').unwrap_or(text);
        let out = || {
            let _ = writeln!(std::io::stdout().lock(), "{text}");
        };
        match &self.bar {
            Some(bar) => bar.suspend(out),
            None => out(),
        }
    }

    /// Moves the bar to `log`'s iteration; `eta` comes from the caller's
    /// mean over this invocation, which stays right after a resume where
    /// the bar's own rate estimate would count the resumed iterations.
    pub fn iteration(&self, log: &IterationLog, steps_per_iter: usize, eta: f64) {
        if let Some(bar) = &self.bar {
            bar.set_position(log.iteration as u64);
            bar.set_message(format!(
                "{:.0} steps/s | reward {} | ETA {}",
                steps_per_sec(log, steps_per_iter),
                or_dash(log.mean_reward, 2),
                hms(eta)
            ));
        }
    }

    /// Leaves the bar's last state on screen; later text goes below it.
    pub fn finish(&mut self) {
        if let Some(bar) = self.bar.take() {
            bar.abandon();
            // abandon() leaves the cursor at the end of the bar's line.
            let _ = writeln!(std::io::stdout().lock());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use randpol_core::env::EpisodeExtras;

    #[test]
    fn hms_rounds_and_carries() {
        assert_eq!(hms(0.0), "00:00:00");
        assert_eq!(hms(59.6), "00:01:00");
        assert_eq!(hms(3725.4), "01:02:05");
        assert_eq!(hms(90000.0), "25:00:00");
        assert_eq!(hms(-3.0), "00:00:00");
    }

    #[test]
    fn eta_extrapolates_this_invocations_mean() {
        assert_eq!(eta_secs(10.0, 4, 6), 15.0);
        assert_eq!(eta_secs(10.0, 0, 6), 0.0);
    }

    #[test]
    fn the_block_lists_every_extra_and_the_timing() {
        let mut extras = EpisodeExtras::default();
        extras.add("Episode_Reward/track_lin_vel_xy", 0.5);
        extras.add("Episode_Termination/time_out", 1.0);
        extras.set("Curriculum/lin_vel_x_max", 1.5);
        extras.add("Metrics/error_vel_xy", 0.25);
        let log = IterationLog {
            iteration: 20,
            total_steps: 81920,
            collection_time: 0.5,
            learning_time: 1.5,
            mean_reward: Some(-12.345),
            mean_episode_length: None,
            extras,
            ..Default::default()
        };
        let b = summary_block(&log, 100, 4096, 3725.0, 61.0);
        for want in [
            "Learning iteration 20/100",
            "Computation: 2048 steps/s (collection: 0.500s, learning: 1.500s)",
            "Mean reward: -12.35",
            "Mean episode length: -",
            "Episode_Reward/track_lin_vel_xy: 0.5000",
            "Episode_Termination/time_out: 1.0000",
            "Metrics/error_vel_xy: 0.2500",
            "Curriculum/lin_vel_x_max: 1.5000",
            "Total timesteps: 81920",
            "Iteration time: 2.00s",
            "Total time: 01:02:05",
            "ETA: 00:01:01",
        ] {
            assert!(b.contains(want), "missing {want:?} in\n{b}");
        }
        // Labels are right-aligned so the values start in one column.
        let col = |needle: &str| {
            let line = b.lines().find(|l| l.contains(needle)).unwrap();
            line.find(": ").unwrap()
        };
        assert_eq!(col("Mean reward"), col("Total timesteps"));
    }
}
