//! The learning-curve figures (plotters, bitmap backend) and the font they need.

use super::*;

impl Report {
    fn curves(&self, column: &str) -> Vec<Curve> {
        self.groups
            .iter()
            .map(|g| Curve {
                label: format!(
                    "{} ({} seed{})",
                    g.label(),
                    g.runs.len(),
                    if g.runs.len() == 1 { "" } else { "s" }
                ),
                colour: g.method.colour(),
                points: g.curve(column),
            })
            .collect()
    }

    pub(super) fn figures(&self, out: &Path) -> Result<()> {
        let band = "mean across seeds, 95% confidence band";
        let single = |file: &str, title: &str, y: &str, column: &str| {
            draw_figure(
                &out.join(file),
                FIGURE_SIZE,
                &[Panel {
                    title: format!("{title} ({band})"),
                    y_desc: y.into(),
                    curves: self.curves(column),
                }],
            )
        };
        single(
            "reward.png",
            "Mean episodic reward",
            "mean reward (last 100 episodes)",
            TRAIN_MEAN_REWARD,
        )?;
        single(
            "track_lin_vel.png",
            "Linear velocity tracking",
            "track_lin_vel_xy (episode reward)",
            TABLE1_METRICS[1].1,
        )?;
        single(
            "track_ang_vel.png",
            "Yaw rate tracking",
            "track_ang_vel_z (episode reward)",
            TABLE1_METRICS[2].1,
        )?;
        draw_figure(
            &out.join("curriculum.png"),
            CURRICULUM_FIGURE_SIZE,
            &[
                Panel {
                    title: "Command curriculum: forward velocity".into(),
                    y_desc: "lin_vel_x_max (m/s)".into(),
                    curves: self.curves(go2_keys::LIN_VEL_X_MAX),
                },
                Panel {
                    title: "Command curriculum: yaw rate".into(),
                    y_desc: "ang_vel_z_max (rad/s)".into(),
                    curves: self.curves(go2_keys::ANG_VEL_Z_MAX),
                },
            ],
        )
    }
}

/// Where the font is looked for: `RANDPOL_FONT` alone when set; otherwise
/// `third_party/fonts/` of the checkout the executable was built in, found
/// as the MuJoCo rpath is (target/<profile>/ for the binary, one level deeper
/// for test binaries).
fn font_candidates() -> Vec<PathBuf> {
    if let Some(p) = std::env::var_os(FONT_ENV).filter(|p| !p.is_empty()) {
        return vec![PathBuf::from(p)];
    }
    let Some(exe_dir) = std::env::current_exe()
        .ok()
        .and_then(|e| e.parent().map(Path::to_path_buf))
    else {
        return Vec::new();
    };
    ["../..", "../../.."]
        .iter()
        .map(|up| exe_dir.join(up).join("third_party/fonts/DejaVuSans.ttf"))
        .collect()
}

/// The font file: the first of [`font_candidates`] that exists, or an
/// error that names where it looked and how to get one. `randpol play`'s
/// overlay uses it too.
pub fn font_file() -> Result<PathBuf, String> {
    let candidates = font_candidates();
    candidates.iter().find(|p| p.is_file()).cloned().ok_or_else(|| {
        let looked: Vec<String> = candidates.iter().map(|p| p.display().to_string()).collect();
        format!(
            "no font (looked for {}); run `make setup` (scripts/setup-fonts.sh) or set {FONT_ENV}=/path/to/font.ttf",
            if looked.is_empty() {
                "nothing: the executable's folder is unknown".into()
            } else {
                looked.join(", ")
            }
        )
    })
}

/// Registers the figures' font with plotters, once per process.
pub(super) fn ensure_font() -> Result<()> {
    static REGISTERED: OnceLock<Result<(), String>> = OnceLock::new();
    REGISTERED
        .get_or_init(|| {
            let path = font_file().map_err(|e| format!("figures: {e}"))?;
            let path = &path;
            let bytes =
                std::fs::read(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
            // plotters keeps the font for the life of the process and wants
            // 'static bytes; this runs once, so the leak is bounded.
            let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
            plotters::style::register_font("sans-serif", FontStyle::Normal, bytes).map_err(
                |_| {
                    format!(
                        "{} is not a TrueType/OpenType font; run `make setup` or point {FONT_ENV} at a .ttf",
                        path.display()
                    )
                },
            )
        })
        .clone()
        .map_err(anyhow::Error::msg)
}

struct Curve {
    label: String,
    colour: RGBColor,
    points: Vec<CurvePoint>,
}

struct Panel {
    title: String,
    y_desc: String,
    curves: Vec<Curve>,
}

fn draw_figure(path: &Path, size: (u32, u32), panels: &[Panel]) -> Result<()> {
    let err = |e: &dyn std::fmt::Display| anyhow!("cannot draw {}: {e}", path.display());
    let root = BitMapBackend::new(path, size).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    for (area, panel) in root.split_evenly((1, panels.len())).iter().zip(panels) {
        draw_panel(area, panel).map_err(|e| err(&e))?;
    }
    root.present().map_err(|e| err(&e))
}

/// The plotted range of `lo..hi`, padded so that lines do not touch the
/// frame and widened when every value is the same.
fn padded(lo: f64, hi: f64) -> (f64, f64) {
    if !lo.is_finite() || !hi.is_finite() {
        return (0.0, 1.0);
    }
    let span = hi - lo;
    if span <= 1e-12 * lo.abs().max(1.0) {
        let d = 0.5 * lo.abs().max(1.0);
        return (lo - d, hi + d);
    }
    (lo - 0.05 * span, hi + 0.05 * span)
}

fn millions(steps: u64) -> f64 {
    steps as f64 / 1e6
}

fn draw_panel(
    area: &DrawingArea<BitMapBackend<'_>, Shift>,
    panel: &Panel,
) -> Result<(), DrawingAreaErrorKind<<BitMapBackend<'static> as DrawingBackend>::ErrorType>> {
    let points = || panel.curves.iter().flat_map(|c| c.points.iter());
    let has_data = points().next().is_some();
    let (x0, x1) = points().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
        let x = millions(p.env_steps);
        (a.min(x), b.max(x))
    });
    let (y0, y1) = points().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
        let h = p.half_width.unwrap_or(0.0);
        (a.min(p.mean - h), b.max(p.mean + h))
    });
    let (x0, x1) = if x1 > x0 { (x0, x1) } else { padded(x0, x1) };
    let (y0, y1) = padded(y0, y1);
    let title = if has_data {
        panel.title.clone()
    } else {
        format!("{} (no data in these runs)", panel.title)
    };
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 24))
        .margin(16)
        .x_label_area_size(50)
        .y_label_area_size(80)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    chart
        .configure_mesh()
        .x_desc("env steps (millions)")
        .x_label_formatter(&|x| format!("{x:.1}"))
        .y_desc(panel.y_desc.as_str())
        .label_style(("sans-serif", 16))
        .axis_desc_style(("sans-serif", 18))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()?;
    for c in panel.curves.iter().filter(|c| !c.points.is_empty()) {
        // A band per stretch of env steps logged by two or more runs.
        let mut stretch: Vec<&CurvePoint> = Vec::new();
        let mut bands: Vec<Vec<&CurvePoint>> = Vec::new();
        for p in &c.points {
            if p.half_width.is_some() {
                stretch.push(p);
            } else if !stretch.is_empty() {
                bands.push(std::mem::take(&mut stretch));
            }
        }
        bands.push(stretch);
        let fill = c.colour.mix(0.2).filled();
        chart.draw_series(bands.into_iter().filter(|b| !b.is_empty()).map(|b| {
            let upper = b
                .iter()
                .map(|p| (millions(p.env_steps), p.mean + p.half_width.unwrap_or(0.0)));
            let lower = b
                .iter()
                .rev()
                .map(|p| (millions(p.env_steps), p.mean - p.half_width.unwrap_or(0.0)));
            Polygon::new(upper.chain(lower).collect::<Vec<_>>(), fill)
        }))?;
        let colour = c.colour;
        chart
            .draw_series(LineSeries::new(
                c.points.iter().map(|p| (millions(p.env_steps), p.mean)),
                colour.stroke_width(2),
            ))?
            .label(c.label.as_str())
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 24, y)], colour.stroke_width(3))
            });
    }
    if has_data {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerRight)
            .label_font(("sans-serif", 18))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()?;
    }
    Ok(())
}
