//! The tables, each in a rounded Markdown and a full-precision CSV rendering.

use super::*;

/// A table in two renderings: rounded for Markdown, full precision for CSV.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    pub title: String,
    pub md_header: Vec<String>,
    pub md_rows: Vec<Vec<String>>,
    pub csv_header: Vec<String>,
    pub csv_rows: Vec<Vec<String>>,
}

impl Table {
    pub fn markdown(&self) -> String {
        let mut s = format!("## {}\n\n", self.title);
        let line = |cells: &[String]| format!("| {} |\n", cells.join(" | "));
        s.push_str(&line(&self.md_header));
        s.push_str(&line(&vec!["---".to_string(); self.md_header.len()]));
        for r in &self.md_rows {
            s.push_str(&line(r));
        }
        s
    }

    pub fn csv(&self) -> String {
        let line = |cells: &[String]| {
            let quoted: Vec<String> = cells.iter().map(|c| csv_field(c)).collect();
            format!("{}\n", quoted.join(","))
        };
        let mut s = line(&self.csv_header);
        for r in &self.csv_rows {
            s.push_str(&line(r));
        }
        s
    }
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

fn md_stat(s: Option<Stat>, decimals: usize) -> String {
    match s {
        None => "-".into(),
        Some(Stat { mean, std, .. }) => {
            let std = std.map_or_else(|| "-".into(), |d| format!("{d:.decimals$}"));
            format!("{mean:.decimals$} ± {std}")
        }
    }
}

/// `[mean, std]` CSV cells, empty where there is no value.
fn csv_stat(s: Option<Stat>) -> [String; 2] {
    match s {
        None => [String::new(), String::new()],
        Some(Stat { mean, std, .. }) => [
            format!("{mean}"),
            std.map(|d| format!("{d}")).unwrap_or_default(),
        ],
    }
}

/// A count per run, or `min to max` when the runs disagree.
fn counts(values: &[u64], md: bool) -> String {
    let fmt = |x: u64| {
        if md {
            group_thousands(x as usize)
        } else {
            x.to_string()
        }
    };
    match (values.iter().min(), values.iter().max()) {
        (Some(&lo), Some(&hi)) if lo == hi => fmt(lo),
        (Some(&lo), Some(&hi)) => format!("{} to {}", fmt(lo), fmt(hi)),
        _ => if md { "-" } else { "" }.into(),
    }
}

impl Report {
    pub fn table1(&self) -> Table {
        self.metric_table(
            "Table I: last 100 episodes, mean ± std across seeds",
            self.groups.iter().map(|g| (g, g.runs.len(), g.table1())),
        )
    }

    /// The evaluation table, when at least one run has an `eval.json`.
    pub fn eval_table(&self) -> Option<Table> {
        let rows: Vec<_> = self
            .groups
            .iter()
            .map(|g| {
                let (n, s) = g.eval();
                (g, n, s)
            })
            .filter(|(_, n, _)| *n > 0)
            .collect();
        (!rows.is_empty())
            .then(|| self.metric_table("Evaluation (eval.json), mean ± std across seeds", rows))
    }

    fn metric_table<'a>(
        &self,
        title: &str,
        rows: impl IntoIterator<Item = (&'a Group, usize, [Option<Stat>; 5])>,
    ) -> Table {
        let mut t = Table {
            title: title.into(),
            md_header: vec!["algorithm".into(), "seeds".into()],
            md_rows: Vec::new(),
            csv_header: vec!["algorithm".into(), "seeds".into()],
            csv_rows: Vec::new(),
        };
        for (heading, _, key) in TABLE1_METRICS {
            t.md_header.push(heading.into());
            t.csv_header.push(format!("{key}_mean"));
            t.csv_header.push(format!("{key}_std"));
        }
        for (g, n, stats) in rows {
            let mut md = vec![g.label().to_string(), n.to_string()];
            let mut csv = md.clone();
            for s in stats {
                md.push(md_stat(s, 3));
                csv.extend(csv_stat(s));
            }
            t.md_rows.push(md);
            t.csv_rows.push(csv);
        }
        t
    }

    /// Per run: where it met the walking criterion, or where it stood.
    pub fn walking_table(&self) -> Option<Table> {
        let runs: Vec<(&Group, &Run)> = self
            .groups
            .iter()
            .flat_map(|g| g.runs.iter().map(move |r| (g, r)))
            .filter(|(_, r)| r.walking.is_some())
            .collect();
        let first = runs.first()?.1.walking?.0;
        let mut t = Table {
            title: format!(
                "Walking: curriculum at its limits (vx {}, wz {}), linear tracking >= {} and falls < {:.0}% over the last 100 episodes",
                first.lin_vel_x_max,
                first.ang_vel_z_max,
                first.min_tracking,
                first.max_falls * 100.0
            ),
            md_header: [
                "algorithm",
                "run",
                "walked at iteration",
                "env steps",
                "wall-clock (s)",
                "trained env steps",
            ]
            .map(String::from)
            .to_vec(),
            md_rows: Vec::new(),
            csv_header: [
                "algorithm",
                "run",
                "iteration",
                "env_steps",
                "seconds",
                "trained_env_steps",
            ]
            .map(String::from)
            .to_vec(),
            csv_rows: Vec::new(),
        };
        for (g, r) in runs {
            let point = r.walking.and_then(|(_, p)| p);
            let trained = r
                .metrics
                .last(TOTAL_STEPS)
                .map_or(String::new(), |x| format!("{x:.0}"));
            let run = r.dir.display().to_string();
            let (it, steps, secs) = match point {
                Some(p) => (
                    p.iteration.to_string(),
                    format!("{:.0}", p.env_steps),
                    format!("{:.0}", p.seconds),
                ),
                None => (String::new(), String::new(), String::new()),
            };
            let md_it = if point.is_some() {
                it.clone()
            } else {
                "not reached".into()
            };
            t.md_rows.push(vec![
                g.label().into(),
                run.clone(),
                md_it,
                steps.clone(),
                secs.clone(),
                trained.clone(),
            ]);
            t.csv_rows
                .push(vec![g.label().into(), run, it, steps, secs, trained]);
        }
        Some(t)
    }

    pub fn table2(&self) -> Table {
        let mut t = Table {
            title: "Table II: cost and size, mean ± std across seeds".into(),
            md_header: [
                "algorithm",
                "seeds",
                "learning time / iteration (s)",
                "without GAE (s)",
                "trainable parameters",
                "total parameters",
                "iterations",
                "env steps",
                "wall-clock (s)",
            ]
            .map(String::from)
            .to_vec(),
            md_rows: Vec::new(),
            csv_header: [
                "algorithm",
                "seeds",
                "learning_time_mean",
                "learning_time_std",
                "learning_time_no_gae_mean",
                "learning_time_no_gae_std",
                "trainable",
                "total",
                "iterations",
                "env_steps",
                "wall_clock_mean",
                "wall_clock_std",
            ]
            .map(String::from)
            .to_vec(),
            csv_rows: Vec::new(),
        };
        for g in &self.groups {
            let c = g.cost();
            t.md_rows.push(vec![
                g.label().into(),
                c.seeds.to_string(),
                md_stat(c.learning_time, 4),
                md_stat(c.learning_time_no_gae, 4),
                counts(&c.trainable, true),
                counts(&c.total, true),
                counts(&c.iterations, true),
                counts(&c.env_steps, true),
                md_stat(c.wall_clock, 1),
            ]);
            let [lt_mean, lt_std] = csv_stat(c.learning_time);
            let [ln_mean, ln_std] = csv_stat(c.learning_time_no_gae);
            let [wc_mean, wc_std] = csv_stat(c.wall_clock);
            t.csv_rows.push(vec![
                g.label().into(),
                c.seeds.to_string(),
                lt_mean,
                lt_std,
                ln_mean,
                ln_std,
                counts(&c.trainable, false),
                counts(&c.total, false),
                counts(&c.iterations, false),
                counts(&c.env_steps, false),
                wc_mean,
                wc_std,
            ]);
        }
        t
    }
}
