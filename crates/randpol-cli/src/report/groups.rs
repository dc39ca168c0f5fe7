//! The runs of one method together: Table I / Table II numbers across
//! seeds and the learning curves.

use super::*;

/// What a report compares: the algorithm, and for RANDPOL its critic (the
/// paper's random features or a trained MLP), in table order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// RANDPOL with its critic readout solved in closed form (the authors' recipe).
    RandpolClosedForm,
    Randpol,
    RandpolMlpCritic,
    Ppo,
}

impl Method {
    pub const ALL: [Method; 4] = [
        Method::RandpolClosedForm,
        Method::Randpol,
        Method::RandpolMlpCritic,
        Method::Ppo,
    ];

    pub fn of(kind: AlgorithmKind, critic: RandpolCritic, critic_fit: CriticFit) -> Self {
        match (kind, critic, critic_fit) {
            (AlgorithmKind::Ppo, _, _) => Method::Ppo,
            (AlgorithmKind::Randpol, RandpolCritic::RandomFeatures, CriticFit::Ridge) => {
                Method::RandpolClosedForm
            }
            (AlgorithmKind::Randpol, RandpolCritic::RandomFeatures, CriticFit::Sgd) => {
                Method::Randpol
            }
            (AlgorithmKind::Randpol, RandpolCritic::Mlp, _) => Method::RandpolMlpCritic,
        }
    }

    pub fn label(self) -> &'static str {
        match self {
            Method::RandpolClosedForm => "RANDPOL (closed-form critic)",
            Method::Randpol => "RANDPOL",
            Method::RandpolMlpCritic => "RANDPOL (MLP critic)",
            Method::Ppo => "PPO",
        }
    }

    pub(super) fn colour(self) -> RGBColor {
        match self {
            Method::RandpolClosedForm => RGBColor(148, 103, 189),
            Method::Randpol => RGBColor(31, 119, 180),
            Method::RandpolMlpCritic => RGBColor(44, 160, 44),
            Method::Ppo => RGBColor(214, 96, 20),
        }
    }
}

/// The runs of one method, in command-line order.
#[derive(Debug, Clone)]
pub struct Group {
    pub method: Method,
    pub runs: Vec<Run>,
}

/// Table II's numbers for one group.
#[derive(Debug, Clone, PartialEq)]
pub struct CostRow {
    pub seeds: usize,
    /// Seconds per iteration: each run's mean over its iterations, then across runs.
    pub learning_time: Option<Stat>,
    /// The same without the bootstrap value pass and GAE (the RANDPOL
    /// authors' definition), for runs that logged `Perf/returns_time`.
    pub learning_time_no_gae: Option<Stat>,
    pub trainable: Vec<u64>,
    pub total: Vec<u64>,
    pub iterations: Vec<u64>,
    pub env_steps: Vec<u64>,
    /// Seconds, the last row's `time_elapsed`.
    pub wall_clock: Option<Stat>,
}

impl Group {
    pub fn label(&self) -> &'static str {
        self.method.label()
    }

    /// Table I: mean and std across runs of each run's last-100-episode values.
    pub fn table1(&self) -> [Option<Stat>; 5] {
        let per_run: Vec<[Option<f64>; 5]> = self.runs.iter().map(Run::table1).collect();
        std::array::from_fn(|i| Stat::of(per_run.iter().filter_map(|r| r[i])))
    }

    /// The evaluation table's values, over the runs that have an `eval.json`.
    pub fn eval(&self) -> (usize, [Option<Stat>; 5]) {
        let per_run: Vec<[Option<f64>; 5]> = self.runs.iter().filter_map(|r| r.eval).collect();
        (
            per_run.len(),
            std::array::from_fn(|i| Stat::of(per_run.iter().filter_map(|r| r[i]))),
        )
    }

    pub fn cost(&self) -> CostRow {
        let last = |col: &str| -> Vec<u64> {
            self.runs
                .iter()
                .filter_map(|r| r.metrics.last(col))
                .map(|x| x.round() as u64)
                .collect()
        };
        CostRow {
            seeds: self.runs.len(),
            learning_time: Stat::of(
                self.runs
                    .iter()
                    .filter_map(|r| r.metrics.mean(PERF_LEARNING_TIME)),
            ),
            learning_time_no_gae: Stat::of(self.runs.iter().filter_map(|r| {
                Some(r.metrics.mean(PERF_LEARNING_TIME)? - r.metrics.mean(PERF_RETURNS_TIME)?)
            })),
            trainable: self.runs.iter().map(|r| r.size.trainable as u64).collect(),
            total: self.runs.iter().map(|r| r.size.total as u64).collect(),
            iterations: last(ITERATION),
            env_steps: last(TOTAL_STEPS),
            wall_clock: Stat::of(
                self.runs
                    .iter()
                    .filter_map(|r| r.metrics.last(TIME_ELAPSED)),
            ),
        }
    }

    /// Per env-step count, the mean of `column` across the runs that logged
    /// it there, with a 95% band where at least two did. Seeds of one group
    /// share envs and steps per iteration, so their rows line up.
    pub fn curve(&self, column: &str) -> Vec<CurvePoint> {
        let mut at: BTreeMap<u64, Vec<f64>> = BTreeMap::new();
        for run in &self.runs {
            for (steps, v) in run.metrics.series(column) {
                at.entry(steps).or_default().push(v);
            }
        }
        at.into_iter()
            .map(|(steps, v)| {
                let s = Stat::of(v).expect("every entry holds a value");
                CurvePoint {
                    env_steps: steps,
                    n: s.n,
                    mean: s.mean,
                    half_width: s.ci95(),
                }
            })
            .collect()
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CurvePoint {
    pub env_steps: u64,
    pub n: usize,
    pub mean: f64,
    /// `t_{0.975, n-1} * std / sqrt(n)`; `None` for a single run.
    pub half_width: Option<f64>,
}

impl Group {
    /// The settings on which this group's runs disagree (empty when they
    /// are seeds of one recipe).
    pub fn differing_settings(&self) -> Vec<String> {
        let first = &self.runs[0].recipe;
        let mut keys = BTreeSet::new();
        for r in &self.runs[1..] {
            for k in first.keys().chain(r.recipe.keys()) {
                if first.get(k) != r.recipe.get(k) {
                    keys.insert(k.clone());
                }
            }
        }
        keys.into_iter().collect()
    }
}
