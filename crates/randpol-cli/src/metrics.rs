//! `metrics.csv`: a header of column names, then one row per iteration; an
//! empty cell is a value that iteration did not log.
//!
//! Rows are appended with one unbuffered `write` each, so the cost per
//! iteration does not grow with the run, and a process killed between
//! iterations leaves only whole rows. Two things still rewrite the file, each
//! through `write_atomic` so readers see the old file or the new one:
//! opening it (to drop a row torn by a power cut and the rows past the
//! checkpoint a resume starts from) and a new column (the task's extras
//! appear when the first episode ends, so the header grows a few times at
//! the start of a run).
//!
//! [`Metrics`] reads the file back for `randpol report`.

use anyhow::{Context, Result, anyhow, bail};
use randpol_core::checkpoint::write_atomic;
use randpol_core::log_keys::*;
use randpol_go2::log_keys as go2_keys;
use std::collections::HashMap;
use std::fmt::Write as _;
use std::fs::File;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use crate::report::{LAST_EPISODES, WalkingCriterion, WalkingPoint};

pub struct MetricsCsv {
    path: PathBuf,
    /// Append handle; `None` while the file has no header yet.
    file: Option<File>,
    columns: Vec<String>,
    index: HashMap<String, usize>,
    /// Per column: sum and count of the values in the file, for run summaries.
    sums: Vec<(f64, usize)>,
    /// The newest row's cells.
    last: Vec<Option<f64>>,
    rows: usize,
    line: String,
}

fn format_line(out: &mut String, cells: &[Option<f64>]) {
    out.clear();
    for (i, c) in cells.iter().enumerate() {
        if i > 0 {
            out.push(',');
        }
        if let Some(v) = c {
            // Display of f64 is the shortest text that parses back exactly.
            let _ = write!(out, "{v}");
        }
    }
    out.push('\n');
}

impl MetricsCsv {
    /// Opens `path`, keeping the rows of iterations up to
    /// `keep_through_iteration` (the checkpoint a run starts from; 0 for a
    /// fresh run) and dropping rows that do not parse.
    pub fn open(path: PathBuf, keep_through_iteration: usize) -> Result<Self> {
        let text = match std::fs::read_to_string(&path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => String::new(),
            Err(e) => return Err(e).with_context(|| format!("cannot read {}", path.display())),
        };
        let mut m = MetricsCsv {
            path,
            file: None,
            columns: Vec::new(),
            index: HashMap::new(),
            sums: Vec::new(),
            last: Vec::new(),
            rows: 0,
            line: String::new(),
        };
        // A line without its newline was cut off mid-write.
        let mut lines = text
            .split_inclusive('\n')
            .filter_map(|l| l.strip_suffix('\n'));
        let mut kept: Vec<Vec<Option<f64>>> = Vec::new();
        let mut used = 0;
        if let Some(header) = lines.next() {
            let columns: Vec<&str> = header.split(',').collect();
            let Some(it_col) = columns.iter().position(|c| *c == ITERATION) else {
                bail!(
                    "{} has no `iteration` column; it was not written by randpol train",
                    m.path.display()
                );
            };
            'rows: for line in lines {
                let mut cells = Vec::with_capacity(columns.len());
                for c in line.split(',') {
                    if c.is_empty() {
                        cells.push(None);
                    } else if let Ok(v) = c.parse::<f64>() {
                        cells.push(Some(v));
                    } else {
                        continue 'rows;
                    }
                }
                if cells.len() != columns.len() {
                    continue;
                }
                match cells[it_col] {
                    Some(it) if it <= keep_through_iteration as f64 => {}
                    _ => continue,
                }
                let filled = cells.iter().rposition(Option::is_some).map_or(0, |i| i + 1);
                used = used.max(filled);
                kept.push(cells);
            }
            // Columns are in order of first appearance, so those that only
            // dropped rows filled are a suffix; cutting it makes a resumed
            // file read as if the run had never stopped.
            m.set_columns(columns[..used].iter().map(|c| c.to_string()));
        }
        let mut out = String::new();
        if !m.columns.is_empty() {
            out.push_str(&m.columns.join(","));
            out.push('\n');
        }
        for mut cells in kept {
            cells.truncate(used);
            format_line(&mut m.line, &cells);
            out.push_str(&m.line);
            m.account(&cells);
        }
        if out != text {
            write_atomic(&m.path, out.as_bytes())
                .with_context(|| format!("cannot write {}", m.path.display()))?;
        }
        if !m.columns.is_empty() {
            m.reopen()?;
        }
        Ok(m)
    }

    fn set_columns(&mut self, columns: impl Iterator<Item = String>) {
        for c in columns {
            self.index.insert(c.clone(), self.columns.len());
            self.columns.push(c);
        }
        self.sums.resize(self.columns.len(), (0.0, 0));
    }

    fn account(&mut self, cells: &[Option<f64>]) {
        for (s, c) in self.sums.iter_mut().zip(cells) {
            if let Some(v) = c {
                s.0 += v;
                s.1 += 1;
            }
        }
        self.last.clear();
        self.last.extend_from_slice(cells);
        self.rows += 1;
    }

    fn reopen(&mut self) -> Result<()> {
        self.file = Some(
            File::options()
                .append(true)
                .open(&self.path)
                .with_context(|| format!("cannot open {}", self.path.display()))?,
        );
        Ok(())
    }

    /// Appends one row of `(column, value)`; unknown columns are added.
    pub fn push(&mut self, row: &[(String, f64)]) -> Result<()> {
        let old_width = self.columns.len();
        let new: Vec<String> = row
            .iter()
            .filter(|(k, _)| !self.index.contains_key(k))
            .map(|(k, _)| k.clone())
            .collect();
        self.set_columns(new.into_iter());
        let mut cells = vec![None; self.columns.len()];
        for (k, v) in row {
            cells[self.index[k]] = Some(*v);
        }
        let mut line = std::mem::take(&mut self.line);
        format_line(&mut line, &cells);
        let written = match &mut self.file {
            Some(file) if self.columns.len() == old_width => file
                .write_all(line.as_bytes())
                .with_context(|| format!("cannot append to {}", self.path.display())),
            _ => self.rewrite_wider(old_width, &line),
        };
        self.line = line;
        written?;
        self.account(&cells);
        Ok(())
    }

    /// The header changed: pad the rows on disk with empty cells for the
    /// new columns and replace the file whole.
    fn rewrite_wider(&mut self, old_width: usize, new_line: &str) -> Result<()> {
        let old = match std::fs::read_to_string(&self.path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => String::new(),
            Err(e) => {
                return Err(e).with_context(|| format!("cannot read {}", self.path.display()));
            }
        };
        let pad = ",".repeat(self.columns.len() - old_width);
        let mut out = self.columns.join(",");
        out.push('\n');
        for l in old.split_inclusive('\n').skip(1) {
            out.push_str(l.strip_suffix('\n').unwrap_or(l));
            out.push_str(&pad);
            out.push('\n');
        }
        out.push_str(new_line);
        write_atomic(&self.path, out.as_bytes())
            .with_context(|| format!("cannot write {}", self.path.display()))?;
        self.reopen()
    }

    /// Forces the appended rows to disk (at checkpoints and when stopping).
    pub fn sync(&mut self) -> Result<()> {
        if let Some(f) = &self.file {
            f.sync_data()
                .with_context(|| format!("cannot sync {}", self.path.display()))?;
        }
        Ok(())
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Rows in the file, kept ones from before this process included.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// The mean of `column` over the rows that have it.
    pub fn mean(&self, column: &str) -> Option<f64> {
        let (s, n) = self.sums[*self.index.get(column)?];
        (n > 0).then(|| s / n as f64)
    }

    /// `column` in the newest row.
    pub fn last(&self, column: &str) -> Option<f64> {
        *self.last.get(*self.index.get(column)?)?
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("randpol-metrics-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d.join("metrics.csv")
    }

    fn row(pairs: &[(&str, f64)]) -> Vec<(String, f64)> {
        pairs.iter().map(|(k, v)| (k.to_string(), *v)).collect()
    }

    #[cfg(unix)]
    fn inode(p: &Path) -> u64 {
        std::os::unix::fs::MetadataExt::ino(&std::fs::metadata(p).unwrap())
    }

    #[test]
    fn rows_append_and_a_new_column_pads_the_old_rows() {
        let p = temp("append");
        let mut m = MetricsCsv::open(p.clone(), 0).unwrap();
        m.push(&row(&[("iteration", 1.0), ("a", 0.5)])).unwrap();
        m.push(&row(&[("iteration", 2.0), ("a", -1.25)])).unwrap();
        assert_eq!(
            std::fs::read_to_string(&p).unwrap(),
            "iteration,a\n1,0.5\n2,-1.25\n"
        );
        m.push(&row(&[("iteration", 3.0), ("b", 7.0), ("a", 0.1)]))
            .unwrap();
        assert_eq!(
            std::fs::read_to_string(&p).unwrap(),
            "iteration,a,b\n1,0.5,\n2,-1.25,\n3,0.1,7\n"
        );
        assert_eq!(m.rows(), 3);
        assert_eq!(m.mean("a"), Some((0.5 - 1.25 + 0.1) / 3.0));
        assert_eq!(m.last("b"), Some(7.0));
        assert_eq!(m.last("nope"), None);
    }

    #[cfg(unix)]
    #[test]
    fn a_row_with_known_columns_is_appended_not_rewritten() {
        let p = temp("inode");
        let mut m = MetricsCsv::open(p.clone(), 0).unwrap();
        m.push(&row(&[("iteration", 1.0), ("a", 1.0)])).unwrap();
        let before = inode(&p);
        m.push(&row(&[("iteration", 2.0), ("a", 2.0)])).unwrap();
        m.push(&row(&[("iteration", 3.0)])).unwrap();
        assert_eq!(
            inode(&p),
            before,
            "write_atomic would have made a new inode"
        );
        assert_eq!(
            std::fs::read_to_string(&p).unwrap(),
            "iteration,a\n1,1\n2,2\n3,\n"
        );
    }

    #[test]
    fn open_drops_torn_and_later_rows_and_columns_only_they_filled() {
        let p = temp("resume");
        std::fs::write(
            &p,
            "iteration,a,late\n1,0.5,\n2,x,\n2,1.5,\n3,2,\n4,2.5,9\n5,3,1",
        )
        .unwrap();
        let mut m = MetricsCsv::open(p.clone(), 3).unwrap();
        assert_eq!(
            std::fs::read_to_string(&p).unwrap(),
            "iteration,a\n1,0.5\n2,1.5\n3,2\n"
        );
        assert_eq!(m.rows(), 3);
        assert_eq!(m.last("iteration"), Some(3.0));
        m.push(&row(&[("iteration", 4.0), ("a", 2.5), ("late", 9.0)]))
            .unwrap();
        assert_eq!(
            std::fs::read_to_string(&p).unwrap(),
            "iteration,a,late\n1,0.5,\n2,1.5,\n3,2,\n4,2.5,9\n"
        );
    }

    #[test]
    fn a_fresh_run_over_old_rows_starts_from_an_empty_file() {
        let p = temp("fresh");
        std::fs::write(&p, "iteration,old\n1,1\n2,2\n").unwrap();
        let mut m = MetricsCsv::open(p.clone(), 0).unwrap();
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "");
        assert_eq!(m.rows(), 0);
        m.push(&row(&[("iteration", 1.0), ("new", 3.0)])).unwrap();
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "iteration,new\n1,3\n");
    }

    #[test]
    fn a_file_without_an_iteration_column_is_refused() {
        let p = temp("foreign");
        std::fs::write(&p, "a,b\n1,2\n").unwrap();
        let e = MetricsCsv::open(p.clone(), 5).err().unwrap();
        assert!(e.to_string().contains("iteration"), "{e}");
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "a,b\n1,2\n");
    }
}

// ---------------------------------------------------------------------------
// Reading

/// A run's last 100 episodes up to some iteration, as the walking
/// criterion reads them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LastEpisodes {
    pub track_lin_vel_xy: f64,
    /// The fraction that ended in anything but a time-out.
    pub falls: f64,
}

/// A run's `metrics.csv`: one row per iteration, `None` for an empty cell.
#[derive(Debug, Clone)]
pub struct Metrics {
    columns: Vec<String>,
    rows: Vec<Vec<Option<f64>>>,
}

impl Metrics {
    pub fn read(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read {}", path.display()))?;
        Self::parse(&text, &path.display().to_string())
    }

    /// Parses the CSV that `randpol train` writes (`origin` names it in errors).
    pub fn parse(text: &str, origin: &str) -> Result<Self> {
        let mut lines = text.lines().filter(|l| !l.trim().is_empty());
        let header = lines
            .next()
            .ok_or_else(|| anyhow!("{origin} is empty (no header row, no iterations)"))?;
        let columns: Vec<String> = header.split(',').map(|c| c.trim().to_string()).collect();
        if !columns.iter().any(|c| c == ITERATION) {
            bail!("{origin}: the header has no `iteration` column");
        }
        let mut rows = Vec::new();
        for (i, line) in lines.enumerate() {
            let cells: Vec<&str> = line.split(',').collect();
            if cells.len() != columns.len() {
                bail!(
                    "{origin}, line {}: {} cells, the header has {}",
                    i + 2,
                    cells.len(),
                    columns.len()
                );
            }
            let row = cells
                .iter()
                .zip(&columns)
                .map(|(cell, col)| {
                    let cell = cell.trim();
                    if cell.is_empty() {
                        return Ok(None);
                    }
                    cell.parse::<f64>().map(Some).map_err(|_| {
                        anyhow!(
                            "{origin}, line {}: `{cell}` in {col} is not a number",
                            i + 2
                        )
                    })
                })
                .collect::<Result<Vec<_>>>()?;
            rows.push(row);
        }
        if rows.is_empty() {
            bail!("{origin} has a header but no iterations");
        }
        let m = Metrics { columns, rows };
        if m.rows.iter().any(|r| m.cell(r, ITERATION).is_none()) {
            bail!("{origin}: a row has no iteration number");
        }
        Ok(m)
    }

    /// No columns, no rows: what a run that has logged nothing reads as,
    /// for [`Metrics::push_row`] to fill as it trains.
    pub fn empty() -> Self {
        Metrics {
            columns: Vec::new(),
            rows: Vec::new(),
        }
    }

    /// Appends one row as `randpol train` logs it (`(column, value)`); a
    /// new column is added, with empty cells in the earlier rows.
    pub fn push_row(&mut self, row: &[(String, f64)]) {
        for (k, _) in row {
            if self.column(k).is_none() {
                self.columns.push(k.clone());
                for r in &mut self.rows {
                    r.push(None);
                }
            }
        }
        let mut cells = vec![None; self.columns.len()];
        for (k, v) in row {
            if let Some(c) = self.column(k) {
                cells[c] = Some(*v);
            }
        }
        self.rows.push(cells);
    }

    fn column(&self, name: &str) -> Option<usize> {
        self.columns.iter().position(|c| c == name)
    }

    fn cell(&self, row: &[Option<f64>], name: &str) -> Option<f64> {
        row[self.column(name)?]
    }

    pub fn num_rows(&self) -> usize {
        self.rows.len()
    }

    /// The value of `name` in the last row that has one.
    pub fn last(&self, name: &str) -> Option<f64> {
        let c = self.column(name)?;
        self.rows.iter().rev().find_map(|r| r[c])
    }

    /// Mean of `name` over the rows `rows` (indices) that have it.
    pub fn mean_of_rows(&self, name: &str, rows: std::ops::RangeInclusive<usize>) -> Option<f64> {
        let c = self.column(name)?;
        let v: Vec<f64> = self.rows.get(rows)?.iter().filter_map(|r| r[c]).collect();
        (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
    }

    /// Mean of `name` over every row that has it.
    pub fn mean(&self, name: &str) -> Option<f64> {
        self.mean_of_rows(name, 0..=self.rows.len().checked_sub(1)?)
    }

    /// `name` over the last 100 finished episodes: each row holds the mean
    /// over the episodes that ended in its iteration, so trailing rows are
    /// pooled with their episode counts as weights. Without an episode count
    /// column the last logged value stands in.
    pub fn last_episodes_mean(&self, name: &str) -> Option<f64> {
        let c = self.column(name)?;
        if self.column(TRAIN_EPISODES).is_none() {
            return self.last(name);
        }
        self.pool_last_episodes(self.rows.len().checked_sub(1)?, [c])
            .map(|[v]| v)
    }

    /// Columns `cols` over the last 100 episodes up to row `upto`: the rows
    /// that hold all of them and a positive episode count, newest first,
    /// weighted by that count until it reaches 100.
    fn pool_last_episodes<const N: usize>(
        &self,
        upto: usize,
        cols: [usize; N],
    ) -> Option<[f64; N]> {
        let e = self.column(TRAIN_EPISODES)?;
        let (mut sums, mut weight) = ([0.0; N], 0.0);
        for row in self.rows.get(..=upto)?.iter().rev() {
            let Some(n) = row[e] else {
                continue;
            };
            if n <= 0.0 {
                continue;
            }
            let vals = cols.map(|c| row[c]);
            if vals.iter().any(Option::is_none) {
                continue;
            }
            let vals = vals.map(|v| v.unwrap_or_default());
            for (s, v) in sums.iter_mut().zip(vals) {
                *s += v * n;
            }
            weight += n;
            if weight >= LAST_EPISODES {
                break;
            }
        }
        (weight > 0.0).then(|| sums.map(|s| s / weight))
    }

    /// The first iteration at which a run meets the walking criterion:
    /// the command curriculum at its limits and, over the last 100 episodes
    /// up to that row, `track_lin_vel_xy` at least `min_tracking` and at
    /// most `max_falls` of the episodes ending in anything but a time-out.
    pub fn first_walking(&self, c: &WalkingCriterion) -> Option<WalkingPoint> {
        let col = |n: &str| self.column(n);
        let (vx, wz) = (col(go2_keys::LIN_VEL_X_MAX)?, col(go2_keys::ANG_VEL_Z_MAX)?);
        for i in 0..self.rows.len() {
            let row = &self.rows[i];
            let at_limits = row[vx].is_some_and(|v| v >= c.lin_vel_x_max - 1e-9)
                && row[wz].is_some_and(|v| v >= c.ang_vel_z_max - 1e-9);
            if !at_limits {
                continue;
            }
            if let Some(p) = self.last_episodes(i)
                && p.track_lin_vel_xy >= c.min_tracking
                && p.falls <= c.max_falls
            {
                return Some(WalkingPoint {
                    iteration: self.cell(row, ITERATION)?.round() as u64,
                    env_steps: self.cell(row, TOTAL_STEPS)?,
                    seconds: self.cell(row, TIME_ELAPSED)?,
                });
            }
        }
        None
    }

    /// Linear tracking and falls (episodes ending in anything but a
    /// time-out) over the last 100 episodes up to row `i`, pooled from the
    /// rows' means weighted by their episode counts; `None` before the
    /// first episode ends or without the Go2 columns.
    pub fn last_episodes(&self, i: usize) -> Option<LastEpisodes> {
        let cols = [
            self.column(go2_keys::TRACK_LIN_VEL_XY)?,
            self.column(go2_keys::TIME_OUT)?,
        ];
        self.pool_last_episodes(i, cols)
            .map(|[lin, out]| LastEpisodes {
                track_lin_vel_xy: lin,
                falls: 1.0 - out,
            })
    }

    /// The row index of `iteration`.
    pub fn row_of_iteration(&self, iteration: u64) -> Option<usize> {
        let c = self.column(ITERATION)?;
        self.rows
            .iter()
            .position(|r| r[c].is_some_and(|v| v.round() as u64 == iteration))
    }

    /// `(env steps, value)` of every row that has `name`. Curves are drawn
    /// against env steps, not iterations, because RANDPOL's and PPO's
    /// iterations collect different numbers of steps (50 vs 24 per env).
    pub fn series(&self, name: &str) -> Vec<(u64, f64)> {
        let Some(c) = self.column(name) else {
            return Vec::new();
        };
        self.rows
            .iter()
            .filter_map(|r| Some((self.cell(r, TOTAL_STEPS)?.round() as u64, r[c]?)))
            .collect()
    }
}
