use super::*;

/// By hand: row 2 is at the limits but its last 100 episodes (rows 1-2:
/// 60 at 1.0 and 50 at 1.4) track 1.18 < 1.2; row 3 (80 at 1.3 and
/// row 2's 50 at 1.4 = 130 episodes) tracks 1.338 with falls
/// 1 - (80 x 0.95 + 50 x 1) / 130 = 3.1%: walking at iteration 3. Row 4
/// alone has 10% falls, so a run ending there with 100 episodes would not.
#[test]
fn first_walking_pools_the_last_100_episodes_at_the_limits() {
    let csv = "iteration,total_steps,time_elapsed,Train/episodes,Episode_Reward/track_lin_vel_xy,Episode_Termination/time_out,Curriculum/lin_vel_x_max,Curriculum/ang_vel_z_max
1,100,10,60,1.0,1.0,0.8,0.8
2,200,20,50,1.4,1.0,1.0,1.0
3,300,30,80,1.3,0.95,1.0,1.0
4,400,40,100,1.5,0.9,1.0,1.0
";
    let m = Metrics::parse(csv, "test").unwrap();
    let c = WalkingCriterion {
        lin_vel_x_max: 1.0,
        ang_vel_z_max: 1.0,
        min_tracking: 1.2,
        max_falls: 0.05,
    };
    let p = m.first_walking(&c).unwrap();
    assert_eq!((p.iteration, p.env_steps, p.seconds), (3, 300.0, 30.0));
    // What it read there: rows 3 and 2, 80 + 50 episodes.
    let at3 = m.last_episodes(2).unwrap();
    assert!((at3.track_lin_vel_xy - (1.3 * 80.0 + 1.4 * 50.0) / 130.0).abs() < 1e-12);
    assert!((at3.falls - (1.0 - (0.95 * 80.0 + 50.0) / 130.0)).abs() < 1e-12);
    // At the end, row 4's own 100 episodes.
    let end = m.last_episodes(3).unwrap();
    assert!((end.track_lin_vel_xy - 1.5).abs() < 1e-12 && (end.falls - 0.1).abs() < 1e-12);
    // Without row 3, row 4's own 100 episodes fall 10% of the time.
    let csv4: String = csv
        .lines()
        .filter(|l| !l.starts_with("3,"))
        .map(|l| format!("{l}\n"))
        .collect();
    assert_eq!(
        Metrics::parse(&csv4, "test").unwrap().first_walking(&c),
        None
    );
}

#[test]
fn t_quantiles_match_the_tables_and_join_smoothly() {
    assert!((t_975(1) - 12.7062).abs() < 1e-4);
    assert!((t_975(4) - 2.7764).abs() < 1e-4);
    // Beyond the table: the expansion against tabulated values.
    assert!((t_975(40) - 2.021075).abs() < 1e-5);
    assert!((t_975(120) - 1.979930).abs() < 1e-5);
    assert!(t_975(30) > t_975(31) && t_975(31) > t_975(32));
    assert!((t_975(1_000_000) - 1.959964).abs() < 1e-5);
}

#[test]
fn sample_std_and_band_by_hand() {
    // 1, 2, 3, 6: mean 3, squared deviations 4 + 1 + 0 + 9 = 14, /3.
    let s = Stat::of([1.0, 2.0, 3.0, 6.0]).unwrap();
    assert_eq!(s.n, 4);
    assert!((s.mean - 3.0).abs() < 1e-12);
    let sd = (14.0f64 / 3.0).sqrt();
    assert!((s.std.unwrap() - sd).abs() < 1e-12);
    assert!((s.ci95().unwrap() - 3.182446305 * sd / 2.0).abs() < 1e-9);
    let one = Stat::of([5.0]).unwrap();
    assert_eq!((one.std, one.ci95()), (None, None));
    assert_eq!(Stat::of([]), None);
}

#[test]
fn trailing_rows_are_pooled_until_100_episodes() {
    let m = Metrics::parse(
        "iteration,Train/episodes,x\n1,200,9\n2,30,1\n3,0,\n4,50,2\n5,60,4\n",
        "test",
    )
    .unwrap();
    // 60 + 50 = 110 >= 100: rows 5 and 4 only, (4*60 + 2*50) / 110.
    assert!((m.last_episodes_mean("x").unwrap() - 340.0 / 110.0).abs() < 1e-12);
    let m = Metrics::parse("iteration,Train/episodes,x\n1,20,1\n2,30,3\n", "t").unwrap();
    // Fewer than 100 in all: everything, (20 + 90) / 50.
    assert!((m.last_episodes_mean("x").unwrap() - 2.2).abs() < 1e-12);
    let m = Metrics::parse("iteration,x\n1,1\n2,3\n3,\n", "t").unwrap();
    assert_eq!(m.last_episodes_mean("x"), Some(3.0));
    assert_eq!(m.last_episodes_mean("y"), None);
}

#[test]
fn malformed_metrics_are_refused_with_the_line() {
    let e = Metrics::parse("", "m.csv").unwrap_err().to_string();
    assert!(e.contains("m.csv is empty"), "{e}");
    let e = Metrics::parse("iteration,x\n", "m.csv")
        .unwrap_err()
        .to_string();
    assert!(e.contains("no iterations"), "{e}");
    let e = Metrics::parse("iteration,x\n1,2\n2\n", "m.csv")
        .unwrap_err()
        .to_string();
    assert!(e.contains("line 3"), "{e}");
    let e = Metrics::parse("iteration,x\n1,abc\n", "m.csv")
        .unwrap_err()
        .to_string();
    assert!(e.contains("`abc` in x"), "{e}");
}

#[test]
fn default_out_dir_is_the_common_parent() {
    let p = |s: &str| PathBuf::from(s);
    assert_eq!(
        default_out_dir(&[p("/r/runs/a-s1"), p("/r/runs/a-s2")]),
        p("/r/runs/report")
    );
    assert_eq!(
        default_out_dir(&[p("/r/runs/x/a"), p("/r/runs/y/b/")]),
        p("/r/runs/report")
    );
    assert_eq!(default_out_dir(&[p("/a"), p("/b")]), p("report"));
    let cwd = std::env::current_dir().unwrap();
    assert_eq!(
        default_out_dir(&[p("runs/a"), p("runs/b")]),
        cwd.join("runs/report")
    );
}

/// `--until-walking` builds its rows with `push_row` as training logs
/// them, the first row with fewer columns (no episode ended yet): the
/// criterion must land on the same iteration as on the parsed file.
#[test]
fn rows_pushed_one_by_one_meet_the_criterion_where_the_file_does() {
    let c = WalkingCriterion {
        lin_vel_x_max: 1.0,
        ang_vel_z_max: 1.0,
        min_tracking: 1.2,
        max_falls: 0.05,
    };
    let keys = [
        "iteration",
        "total_steps",
        "time_elapsed",
        "Train/episodes",
        "Episode_Reward/track_lin_vel_xy",
        "Episode_Termination/time_out",
        "Curriculum/lin_vel_x_max",
        "Curriculum/ang_vel_z_max",
    ];
    let rows = [
        vec![1.0, 100.0, 10.0],
        vec![2.0, 200.0, 20.0, 50.0, 1.4, 1.0, 1.0, 1.0],
        vec![3.0, 300.0, 30.0, 80.0, 1.1, 0.95, 1.0, 1.0],
        vec![4.0, 400.0, 40.0, 60.0, 1.5, 1.0, 1.0, 1.0],
    ];
    let mut m = Metrics::empty();
    let mut met = Vec::new();
    for r in &rows {
        let row: Vec<(String, f64)> = keys.iter().map(|k| k.to_string()).zip(r.clone()).collect();
        m.push_row(&row);
        met.push(m.first_walking(&c).map(|p| p.iteration));
    }
    // Row 1 has no episodes yet; row 2's 50 are all there is (tracking
    // 1.4, no falls), so iteration 2 walks and stays the first.
    assert_eq!(met, [None, Some(2), Some(2), Some(2)]);
    assert_eq!(m.num_rows(), 4);
    assert_eq!(m.last("Train/episodes"), Some(60.0));
}
