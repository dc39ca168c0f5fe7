use randpol_terrain::{
    TerrainConfig, TerrainCurriculum, TerrainMap, TerrainProportions, TileKind, column_kind,
};

fn default_map() -> TerrainMap {
    TerrainMap::generate(&TerrainConfig::default()).unwrap()
}

/// Grid indices of a world point that lies on a sample.
fn sample_index(map: &TerrainMap, x: f64, y: f64) -> (usize, usize) {
    let o = map.grid_origin();
    let h = map.resolution();
    (
        ((x - o[0]) / h).round() as usize,
        ((y - o[1]) / h).round() as usize,
    )
}

/// Heights of every sample of tile (row, col), edges included.
fn tile_samples(map: &TerrainMap, row: usize, col: usize) -> Vec<(f64, f64, f32)> {
    let t = map.config().tile_size;
    let c = map.tile(row, col).origin;
    let (ix0, iy0) = sample_index(map, c[0] - t / 2.0, c[1] - t / 2.0);
    let n = (t / map.resolution()).round() as usize;
    let h = map.resolution();
    let mut out = Vec::new();
    for j in 0..=n {
        for i in 0..=n {
            out.push((
                i as f64 * h,
                j as f64 * h,
                map.height_index(ix0 + i, iy0 + j),
            ));
        }
    }
    out
}

fn cols_of(map: &TerrainMap, kind: TileKind) -> Vec<usize> {
    (0..map.num_cols())
        .filter(|&c| map.tile(0, c).kind == kind)
        .collect()
}

#[test]
fn grid_dimensions_and_memory() {
    let map = default_map();
    // (10 rows * 8 m + 2 * 20 m) / 0.1 + 1 and (20 * 8 + 40) / 0.1 + 1.
    assert_eq!((map.nx(), map.ny()), (1201, 2001));
    assert_eq!(map.heights().len(), 1201 * 2001);
    assert_eq!(map.memory_bytes(), 1201 * 2001 * 4);
    assert!(map.memory_bytes() < 10_000_000);
    assert_eq!(map.grid_origin(), [-60.0, -100.0]);
    let m = map.grid_max();
    assert!((m[0] - 60.0).abs() < 1e-9 && (m[1] - 100.0).abs() < 1e-9);
    assert_eq!(map.tiles().len(), 200);
    // 10 x 20 is what the task uses; the layout only assumes whole cells.
    let small = TerrainMap::generate(&TerrainConfig {
        num_rows: 3,
        num_cols: 2,
        border_width: 1.0,
        horizontal_scale: 0.25,
        rough_downsampled_scale: 0.25,
        ..Default::default()
    })
    .unwrap();
    assert_eq!((small.nx(), small.ny()), (3 * 32 + 9, 2 * 32 + 9));
}

#[test]
fn columns_split_equally_by_type_and_border_is_flat() {
    let cfg = TerrainConfig::default();
    let kinds: Vec<_> = (0..20).map(|c| column_kind(&cfg, c)).collect();
    for (k, kind) in TileKind::ALL.iter().enumerate() {
        assert!(
            kinds[5 * k..5 * k + 5].iter().all(|x| x == kind),
            "{kinds:?}"
        );
    }
    // Isaac Lab's rough-only proportions give its 4/4/4/4/2/2 split; here with
    // only slope weights 1:1, every column is a slope.
    let only_slopes = TerrainConfig {
        proportions: TerrainProportions {
            flat: 0.0,
            random_rough: 0.0,
            pyramid_slope: 0.1,
            pyramid_slope_inv: 0.1,
        },
        ..Default::default()
    };
    let k: Vec<_> = (0..20).map(|c| column_kind(&only_slopes, c)).collect();
    assert_eq!(
        k.iter().filter(|x| **x == TileKind::PyramidSlope).count(),
        10
    );
    assert_eq!(
        k.iter()
            .filter(|x| **x == TileKind::PyramidSlopeInv)
            .count(),
        10
    );

    let map = default_map();
    let b = (cfg.border_width / cfg.horizontal_scale).round() as usize;
    for iy in 0..map.ny() {
        for ix in 0..map.nx() {
            let inside = ix >= b && ix < map.nx() - b && iy >= b && iy < map.ny() - b;
            if !inside {
                assert_eq!(map.height_index(ix, iy), 0.0);
            }
        }
    }
}

#[test]
fn flat_tiles_are_flat() {
    let map = default_map();
    let flat = cols_of(&map, TileKind::Flat);
    assert_eq!(flat.len(), 5);
    for row in 0..map.num_rows() {
        for &col in &flat {
            assert!(tile_samples(&map, row, col).iter().all(|s| s.2 == 0.0));
            assert_eq!(map.tile(row, col).origin[2], 0.0);
        }
    }
}

#[test]
fn rough_amplitude_bounded_quantised_and_growing() {
    let map = default_map();
    let cfg = map.config();
    let rough = cols_of(&map, TileKind::RandomRough);
    assert_eq!(rough.len(), 5);
    let mut row_max = vec![0.0f32; map.num_rows()];
    for (row, row_top) in row_max.iter_mut().enumerate() {
        for &col in &rough {
            let tile = map.tile(row, col);
            let d = tile.difficulty;
            assert!(d >= row as f64 / 10.0 && d < (row + 1) as f64 / 10.0);
            let bound = 0.01 + 0.05 * d;
            assert!((tile.parameter - bound).abs() < 1e-12);
            for (u, v, z) in tile_samples(&map, row, col) {
                assert!(z >= 0.0 && z as f64 <= bound + 1e-6, "{z} > {bound}");
                let k = z as f64 / cfg.rough_noise_step;
                assert!((k - k.round()).abs() < 1e-4, "{z} is not a 0.01 m step");
                let edge = u.min(8.0 - u).min(v).min(8.0 - v);
                if edge < 0.25 - 1e-9 {
                    assert_eq!(z, 0.0);
                }
            }
            let top = tile_samples(&map, row, col)
                .iter()
                .map(|s| s.2)
                .fold(0.0, f32::max);
            *row_top = row_top.max(top);
        }
    }
    // Row 0 allows {0, 0.01} m, the last row up to 0.06 m.
    assert!((row_max[0] - 0.01).abs() < 1e-6, "{row_max:?}");
    assert!((row_max[9] - 0.05).abs() < 1e-6 || (row_max[9] - 0.06).abs() < 1e-6);
    for r in 1..row_max.len() {
        assert!(row_max[r] + 1e-6 >= row_max[r - 1], "{row_max:?}");
    }
    // The noise is real: the top row is not mostly zero.
    let samples = tile_samples(&map, 9, rough[0]);
    let nonzero = samples.iter().filter(|s| s.2 > 0.0).count();
    assert!(nonzero as f64 > 0.5 * samples.len() as f64);
}

/// The RANDPOL authors' terrain: weights 0.1 / 0.1 / 0.05 / 0.05 give 7
/// flat, 7 rough, 3 + 3 slope columns, and with the bound fixed every rough
/// tile, row 0 included, draws from {0.01, ..., 0.06} m inside its border.
#[test]
fn reference_mix_and_rough_heights_independent_of_difficulty() {
    let cfg = TerrainConfig {
        proportions: TerrainProportions {
            flat: 0.1,
            random_rough: 0.1,
            pyramid_slope: 0.05,
            pyramid_slope_inv: 0.05,
        },
        rough_noise_by_difficulty: false,
        ..Default::default()
    };
    let map = TerrainMap::generate(&cfg).unwrap();
    let counts: Vec<usize> = [
        TileKind::Flat,
        TileKind::RandomRough,
        TileKind::PyramidSlope,
        TileKind::PyramidSlopeInv,
    ]
    .iter()
    .map(|&k| cols_of(&map, k).len())
    .collect();
    assert_eq!(counts, vec![7, 7, 3, 3]);
    for row in [0, 9] {
        let col = cols_of(&map, TileKind::RandomRough)[0];
        let (mut lo, mut hi) = (f32::MAX, 0.0f32);
        for (u, v, z) in tile_samples(&map, row, col) {
            let edge = u.min(8.0 - u).min(v).min(8.0 - v);
            if edge < 0.25 - 1e-9 {
                assert_eq!(z, 0.0);
            } else {
                lo = lo.min(z);
                hi = hi.max(z);
            }
        }
        assert!(
            (lo - 0.01).abs() < 1e-6 && (hi - 0.06).abs() < 1e-6,
            "row {row}: {lo} {hi}"
        );
    }
}

#[test]
fn rough_on_a_coarser_noise_grid_is_interpolated() {
    let cfg = TerrainConfig {
        rough_downsampled_scale: 0.5,
        rough_border_width: 0.0,
        ..Default::default()
    };
    let map = TerrainMap::generate(&cfg).unwrap();
    let col = cols_of(&map, TileKind::RandomRough)[0];
    let s = tile_samples(&map, 9, col);
    let n = 81;
    // Between two coarse points (5 samples apart) the height is linear.
    for j in [10usize, 40] {
        let row = |i: usize| s[j * n + i].2 as f64;
        let (a, b) = (row(20), row(25));
        for k in 0..=5 {
            let want = a + (b - a) * k as f64 / 5.0;
            assert!((row(20 + k) - want).abs() < 1e-6);
        }
    }
}

#[test]
fn pyramid_slopes_match_their_row() {
    let map = default_map();
    let ups = cols_of(&map, TileKind::PyramidSlope);
    let downs = cols_of(&map, TileKind::PyramidSlopeInv);
    assert_eq!((ups.len(), downs.len()), (5, 5));
    for row in 0..map.num_rows() {
        for (&col, sign) in ups
            .iter()
            .map(|c| (c, 1.0))
            .chain(downs.iter().map(|c| (c, -1.0)))
        {
            let tile = map.tile(row, col);
            let want = sign * 0.4 * tile.difficulty;
            assert!((tile.parameter - want).abs() < 1e-12);
            let c = tile.origin;
            // Measured over 2 m of each face's centre line.
            for (dx, dy) in [(-1.0, 0.0), (1.0, 0.0), (0.0, -1.0), (0.0, 1.0)] {
                let p = |r: f64| map.height_at(c[0] + dx * r, c[1] + dy * r) as f64;
                let slope = (p(1.5) - p(3.5)) / 2.0;
                assert!(
                    (slope - want).abs() < 1e-5,
                    "row {row} col {col}: {slope} vs {want}"
                );
            }
            // Off the centre line too: a square pyramid, not Isaac Lab's x*y.
            let slope = map.height_at(c[0] - 2.0, c[1] + 1.0) as f64
                - map.height_at(c[0] - 3.0, c[1] + 1.0) as f64;
            assert!((slope - want).abs() < 1e-5);
            // The 2 m platform is flat at slope * (4 - 1) m.
            let top = want * 3.0;
            for (dx, dy) in [(0.0, 0.0), (0.9, 0.9), (-1.0, 0.5), (1.0, -1.0)] {
                assert!((map.height_at(c[0] + dx, c[1] + dy) as f64 - top).abs() < 1e-5);
            }
            assert!((c[2] - top).abs() < 1e-5);
            // The tile meets its neighbours at 0.
            assert!(map.height_at(c[0] - 4.0, c[1]).abs() < 1e-6);
            assert!(map.height_at(c[0] + 1.0, c[1] + 4.0).abs() < 1e-6);
        }
    }
    // Up rises, down falls, and harder rows are steeper.
    assert!(map.tile(9, ups[0]).origin[2] > 1.0);
    assert!(map.tile(9, downs[0]).origin[2] < -1.0);
    assert!(map.tile(9, ups[0]).parameter > map.tile(1, ups[0]).parameter);
}

#[test]
fn difficulty_without_jitter_reaches_both_ends() {
    let map = TerrainMap::generate(&TerrainConfig {
        difficulty_jitter: false,
        ..Default::default()
    })
    .unwrap();
    let col = cols_of(&map, TileKind::PyramidSlope)[0];
    assert_eq!(map.tile(0, col).parameter, 0.0);
    assert!((map.tile(9, col).parameter - 0.4).abs() < 1e-12);
    assert!((map.tile(9, col).origin[2] - 1.2).abs() < 1e-5);
    let rough = cols_of(&map, TileKind::RandomRough)[0];
    assert!((map.tile(0, rough).parameter - 0.01).abs() < 1e-12);
    assert!((map.tile(9, rough).parameter - 0.06).abs() < 1e-12);
}

#[test]
fn origins_sit_on_tile_centres_at_terrain_height() {
    let map = default_map();
    for tile in map.tiles() {
        let x = -40.0 + (tile.row as f64 + 0.5) * 8.0;
        let y = -80.0 + (tile.col as f64 + 0.5) * 8.0;
        assert!((tile.origin[0] - x).abs() < 1e-9 && (tile.origin[1] - y).abs() < 1e-9);
        let ground = map.height_at(x, y) as f64;
        assert!(tile.origin[2] >= ground - 1e-6);
        match tile.kind {
            TileKind::RandomRough => {
                // Above every bump within 1 m, and no higher than the bound.
                for k in -10..=10 {
                    for l in -10..=10 {
                        let z = map.height_at(x + k as f64 * 0.1, y + l as f64 * 0.1) as f64;
                        assert!(z <= tile.origin[2] + 1e-6);
                    }
                }
                assert!(tile.origin[2] <= tile.parameter + 1e-6);
            }
            _ => assert!((tile.origin[2] - ground).abs() < 1e-6),
        }
    }
}

#[test]
fn height_at_is_bilinear_and_clamped() {
    let map = default_map();
    let col = cols_of(&map, TileKind::RandomRough)[0];
    let c = map.tile(9, col).origin;
    let (ix, iy) = sample_index(&map, c[0] + 0.5, c[1] - 0.7);
    let o = map.grid_origin();
    let x = o[0] + ix as f64 * 0.1;
    let y = o[1] + iy as f64 * 0.1;
    let z00 = map.height_index(ix, iy) as f64;
    let z10 = map.height_index(ix + 1, iy) as f64;
    let z01 = map.height_index(ix, iy + 1) as f64;
    let z11 = map.height_index(ix + 1, iy + 1) as f64;
    assert_eq!(map.height_at(x, y) as f64, z00);
    let want = 0.75 * 0.5 * z00 + 0.25 * 0.5 * z10 + 0.75 * 0.5 * z01 + 0.25 * 0.5 * z11;
    assert!((map.height_at(x + 0.025, y + 0.05) as f64 - want).abs() < 1e-6);
    assert_eq!(map.height_at(-1e3, 1e3), 0.0);
}

#[test]
fn hfield_export_round_trips() {
    let map = default_map();
    let hf = map.mujoco_hfield();
    assert_eq!((hf.nrow, hf.ncol), (map.ny(), map.nx()));
    assert_eq!(hf.data.len(), hf.nrow * hf.ncol);
    assert!((hf.size[0] - 60.0).abs() < 1e-9 && (hf.size[1] - 100.0).abs() < 1e-9);
    let (lo, hi) = map.height_range();
    assert!(lo < -1.0 && hi > 1.0);
    assert!((hf.size[2] - (hi - lo) as f64).abs() < 1e-6);
    assert_eq!(hf.size[3], 1.0);
    assert!(hf.pos[0].abs() < 1e-9 && hf.pos[1].abs() < 1e-9);
    assert_eq!(hf.pos[2], lo as f64);
    assert!(hf.data.iter().all(|v| (0.0..=1.0).contains(v)));
    // MuJoCo rescales user data to span [0, 1]: keep both ends exact.
    assert_eq!(hf.data.iter().cloned().fold(1.0, f32::min), 0.0);
    assert_eq!(hf.data.iter().cloned().fold(0.0, f32::max), 1.0);
    for r in (0..hf.nrow).step_by(7) {
        for c in (0..hf.ncol).step_by(3) {
            let xy = hf.sample_xy(r, c);
            // Rows run along y: data (r, c) is grid (ix = c, iy = r).
            let z = map.height_index(c, r) as f64;
            assert!((hf.height(r, c) - z).abs() < 1e-5, "({r}, {c})");
            assert!((map.height_at(xy[0], xy[1]) as f64 - z).abs() < 1e-5);
        }
    }
    // A slope-up centre in MuJoCo's frame is the highest point.
    let up = map.tile(9, cols_of(&map, TileKind::PyramidSlope)[0]).origin;
    let (ix, iy) = sample_index(&map, up[0], up[1]);
    assert!((hf.height(iy, ix) - up[2]).abs() < 1e-5);

    let asset = hf.mjcf_asset("terrain");
    assert!(asset.starts_with(r#"<hfield name="terrain" nrow="2001" ncol="1201" size="60 100 "#));
    assert!(asset.ends_with(r#" 1"/>"#));
    let geom = hf.mjcf_geom("floor", "terrain", r#"contype="1""#);
    assert_eq!(
        geom,
        format!(
            r#"<geom name="floor" type="hfield" hfield="terrain" pos="0 0 {}" contype="1"/>"#,
            lo as f64
        )
    );
}

#[test]
fn hfield_inline_and_flat_maps() {
    let cfg = TerrainConfig {
        num_rows: 1,
        num_cols: 1,
        tile_size: 1.0,
        border_width: 0.0,
        horizontal_scale: 0.5,
        rough_downsampled_scale: 0.5,
        max_init_level: 0,
        proportions: TerrainProportions {
            flat: 1.0,
            random_rough: 0.0,
            pyramid_slope: 0.0,
            pyramid_slope_inv: 0.0,
        },
        platform_width: 0.0,
        origin_half_extent: 0.5,
        ..Default::default()
    };
    let map = TerrainMap::generate(&cfg).unwrap();
    let hf = map.mujoco_hfield();
    // MuJoCo refuses a non-positive size; the flat map keeps z_top > 0.
    assert!(hf.size[2] > 0.0);
    assert!(hf.data.iter().all(|v| *v == 0.0));
    assert_eq!(hf.height(1, 1), 0.0);
    assert_eq!(
        hf.mjcf_asset_inline("t"),
        r#"<hfield name="t" nrow="3" ncol="3" size="0.5 0.5 0.001 1" elevation="0 0 0 0 0 0 0 0 0"/>"#
    );

    let slope = TerrainMap::generate(&TerrainConfig {
        proportions: TerrainProportions {
            flat: 0.0,
            random_rough: 0.0,
            pyramid_slope: 1.0,
            pyramid_slope_inv: 0.0,
        },
        difficulty_jitter: false,
        slope_range: [0.5, 0.5],
        ..cfg
    })
    .unwrap();
    let hf = slope.mujoco_hfield();
    assert_eq!(
        hf.mjcf_asset_inline("t"),
        r#"<hfield name="t" nrow="3" ncol="3" size="0.5 0.5 0.25 1" elevation="0 0 0 0 1 0 0 0 0"/>"#
    );
}

#[test]
fn same_seed_same_terrain() {
    let a = default_map();
    let b = default_map();
    assert!(a.heights() == b.heights());
    assert_eq!(a.tiles(), b.tiles());
    let c = TerrainMap::generate(&TerrainConfig {
        seed: 1,
        ..Default::default()
    })
    .unwrap();
    assert!(a.heights() != c.heights());
    let curr = |s| TerrainCurriculum::new(&a, 512, s);
    assert_eq!(curr(7), curr(7));
    assert_ne!(curr(7).levels(), curr(8).levels());
}

#[test]
fn config_validation_names_the_key() {
    let bad = |f: fn(&mut TerrainConfig)| {
        let mut c = TerrainConfig::default();
        f(&mut c);
        c.validate().unwrap_err().key
    };
    assert_eq!(TerrainConfig::default().validate(), Ok(()));
    assert_eq!(bad(|c| c.tile_size = 0.0), "tile_size");
    assert_eq!(bad(|c| c.num_rows = 0), "num_rows");
    assert_eq!(bad(|c| c.num_cols = 0), "num_cols");
    assert_eq!(bad(|c| c.horizontal_scale = 0.3), "horizontal_scale");
    assert_eq!(bad(|c| c.horizontal_scale = f64::NAN), "horizontal_scale");
    assert_eq!(bad(|c| c.border_width = 0.05), "border_width");
    assert_eq!(bad(|c| c.proportions.flat = -1.0), "proportions");
    assert_eq!(
        bad(|c| c.proportions = TerrainProportions {
            flat: 0.0,
            random_rough: 0.0,
            pyramid_slope: 0.0,
            pyramid_slope_inv: 0.0
        }),
        "proportions"
    );
    assert_eq!(
        bad(|c| c.rough_noise_range = [0.06, 0.01]),
        "rough_noise_range"
    );
    assert_eq!(bad(|c| c.rough_noise_step = 0.1), "rough_noise_step");
    assert_eq!(
        bad(|c| c.rough_downsampled_scale = 0.05),
        "rough_downsampled_scale"
    );
    assert_eq!(bad(|c| c.rough_border_width = 4.0), "rough_border_width");
    assert_eq!(bad(|c| c.slope_range = [0.0, f64::INFINITY]), "slope_range");
    assert_eq!(bad(|c| c.platform_width = 8.0), "platform_width");
    assert_eq!(bad(|c| c.origin_half_extent = 5.0), "origin_half_extent");
    assert_eq!(bad(|c| c.max_init_level = 10), "max_init_level");
    assert_eq!(bad(|c| c.hfield_base = 0.0), "hfield_base");
    let e = TerrainMap::generate(&TerrainConfig {
        max_init_level: 10,
        ..Default::default()
    })
    .unwrap_err();
    assert!(e.to_string().starts_with("terrain.max_init_level:"), "{e}");
}

#[test]
fn config_serde_defaults_and_unknown_keys() {
    let c: TerrainConfig = toml::from_str("seed = 3\n[proportions]\nflat = 0.5\n").unwrap();
    assert_eq!(c.seed, 3);
    assert_eq!(c.tile_size, 8.0);
    assert_eq!(c.proportions.flat, 0.5);
    assert_eq!(c.proportions.random_rough, 0.25);
    assert!(toml::from_str::<TerrainConfig>("tile_sise = 8.0").is_err());
    assert!(toml::from_str::<TerrainConfig>("[proportions]\nstairs = 1.0").is_err());
    let back: TerrainConfig =
        toml::from_str(&toml::to_string(&TerrainConfig::default()).unwrap()).unwrap();
    assert_eq!(back, TerrainConfig::default());
}

fn curriculum(num_envs: usize) -> (TerrainMap, TerrainCurriculum) {
    let map = default_map();
    let c = TerrainCurriculum::new(&map, num_envs, 42);
    (map, c)
}

#[test]
fn curriculum_initial_levels_columns_and_origins() {
    let (map, c) = curriculum(4096);
    assert!(c.levels().iter().all(|&l| l <= 1));
    assert!(c.levels().contains(&0) && c.levels().contains(&1));
    // 4096 / 20 = 204.8 envs per column, in contiguous blocks.
    for col in 0..20 {
        let n = c.columns().iter().filter(|&&x| x == col).count();
        assert!(n == 204 || n == 205, "{col}: {n}");
    }
    assert!(c.columns().windows(2).all(|w| w[0] <= w[1]));
    for env in [0, 1000, 4095] {
        let t = map.tile(c.level(env), c.column(env));
        assert_eq!(c.env_origin(env), t.origin);
    }
    // Fewer envs than columns still reach every tile type.
    let few = TerrainCurriculum::new(&map, 4, 0);
    let kinds: Vec<_> = few
        .columns()
        .iter()
        .map(|&col| map.tile(0, col).kind)
        .collect();
    assert_eq!(kinds, TileKind::ALL.to_vec());
    // Isaac Lab's Go2 start: uniform over [0, 5].
    let five = TerrainMap::generate(&TerrainConfig {
        max_init_level: 5,
        ..Default::default()
    })
    .unwrap();
    let c5 = TerrainCurriculum::new(&five, 4096, 1);
    assert_eq!(*c5.levels().iter().max().unwrap(), 5);
    assert!((c5.mean_level() - 2.5).abs() < 0.15, "{}", c5.mean_level());
}

#[test]
fn curriculum_promotes_demotes_and_clamps() {
    let (map, mut c) = curriculum(8);
    let start: Vec<usize> = c.levels().to_vec();
    assert_eq!(c.promote_distance(), 4.0);
    // cmd 0.5 m/s over 20 s: demote below 5 m walked, promote above 4 m.
    let cmd = 0.5 * 20.0;
    let out = c.update(&[0, 1, 2, 3], &[4.01, 3.0, 4.0, 0.0], &[cmd, cmd, cmd, 0.0]);
    assert_eq!(out.promoted, 1);
    assert_eq!(out.demoted, 2);
    assert_eq!(c.level(0), start[0] + 1);
    assert_eq!(c.level(1), start[1].saturating_sub(1));
    assert_eq!(c.level(2), start[2].saturating_sub(1));
    // Standing command and not moving: neither.
    assert_eq!(c.level(3), start[3]);
    // Untouched envs keep their level.
    assert_eq!(&c.levels()[4..], &start[4..]);
    // Promotion wins over demotion when both hold (walked 4.5 m of 20 m).
    c.update(&[5], &[4.5], &[40.0]);
    assert_eq!(c.level(5), start[5] + 1);
    // Repeated failure clamps at 0.
    for _ in 0..5 {
        c.update(&[6], &[0.0], &[20.0]);
    }
    assert_eq!(c.level(6), 0);
    // A negative command (backwards) counts by its magnitude.
    c.update(&[7], &[0.0], &[-20.0]);
    assert_eq!(c.level(7), start[7].saturating_sub(1));
    // The origin follows the level; the column never changes.
    let cols = c.columns().to_vec();
    for _ in 0..3 {
        c.update(&[0], &[10.0], &[0.0]);
    }
    assert_eq!(c.columns(), &cols[..]);
    assert_eq!(c.env_origin(0), map.tile(c.level(0), cols[0]).origin);
}

#[test]
fn curriculum_respreads_past_the_top_row() {
    let (_, mut c) = curriculum(2000);
    let ids: Vec<usize> = (0..2000).collect();
    let walked = vec![100.0; 2000];
    let cmd = vec![0.0; 2000];
    for _ in 0..8 {
        let out = c.update(&ids, &walked, &cmd);
        assert_eq!(out.respread, 0);
    }
    // Everyone that started at level 1 is now at the top; level 0 at 8.
    assert!(c.levels().iter().all(|&l| l == 8 || l == 9));
    let at_top = c.levels().iter().filter(|&&l| l == 9).count();
    let out = c.update(&ids, &walked, &cmd);
    assert_eq!(out.respread, at_top);
    assert_eq!(out.promoted, 2000);
    let mut hist = [0usize; 10];
    for &l in c.levels() {
        hist[l] += 1;
    }
    // at_top (~1000) spread over 10 rows; the rest moved from 8 to 9.
    for (l, &n) in hist.iter().enumerate() {
        let expect = at_top as f64 / 10.0 + if l == 9 { (2000 - at_top) as f64 } else { 0.0 };
        assert!(
            (n as f64 - expect).abs() < 45.0,
            "level {l}: {n} vs {expect}"
        );
    }
    assert!(c.mean_level() < 9.0);
}

#[test]
fn curriculum_state_resumes() {
    let (map, mut c) = curriculum(300);
    let ids: Vec<usize> = (0..300).collect();
    let walked: Vec<f64> = (0..300).map(|i| (i % 9) as f64).collect();
    let cmd: Vec<f64> = (0..300).map(|i| (i % 4) as f64 * 5.0).collect();
    for _ in 0..12 {
        c.update(&ids, &walked, &cmd);
    }
    let json = serde_json::to_string(&c).unwrap();
    let mut resumed: TerrainCurriculum = serde_json::from_str(&json).unwrap();
    assert_eq!(resumed, c);
    assert!(resumed.matches(&map));
    let other = TerrainMap::generate(&TerrainConfig {
        num_cols: 10,
        ..Default::default()
    })
    .unwrap();
    assert!(!resumed.matches(&other));
    // Both continue identically, re-spreads included.
    for _ in 0..12 {
        let a = c.update(&ids, &walked, &cmd);
        let b = resumed.update(&ids, &walked, &cmd);
        assert_eq!(a, b);
    }
    assert_eq!(resumed.levels(), c.levels());
    assert!((c.mean_level() - c.levels().iter().sum::<usize>() as f64 / 300.0).abs() < 1e-12);
}

#[test]
fn a_crop_keeps_every_sample_where_it_was() {
    let map = default_map();
    let hf = map.mujoco_hfield();
    let c = hf.crop([3.3, -7.1], 2.0);
    // 0.1 m spacing: 4 m and a sample or two, either way.
    assert!(
        (41..=42).contains(&c.ncol) && (41..=42).contains(&c.nrow),
        "{} x {}",
        c.nrow,
        c.ncol
    );
    assert_eq!(c.data.len(), c.nrow * c.ncol);
    assert_eq!(
        (c.size[2], c.size[3], c.pos[2]),
        (hf.size[2], hf.size[3], hf.pos[2])
    );
    // Every cropped sample has the full map's position and height.
    let (r0, c0) = {
        let [x, y] = c.sample_xy(0, 0);
        let [fx0, fy0] = hf.sample_xy(0, 0);
        (
            ((y - fy0) / 0.1).round() as usize,
            ((x - fx0) / 0.1).round() as usize,
        )
    };
    for r in [0, c.nrow / 2, c.nrow - 1] {
        for k in [0, c.ncol / 3, c.ncol - 1] {
            let (a, b) = (c.sample_xy(r, k), hf.sample_xy(r0 + r, c0 + k));
            assert!(
                (a[0] - b[0]).abs() < 1e-9 && (a[1] - b[1]).abs() < 1e-9,
                "{a:?} vs {b:?}"
            );
            assert_eq!(c.height(r, k), hf.height(r0 + r, c0 + k));
        }
    }
    // The window covers the centre.
    let [x0, y0] = c.sample_xy(0, 0);
    let [x1, y1] = c.sample_xy(c.nrow - 1, c.ncol - 1);
    let e = 1e-9;
    assert!(
        x0 <= 1.3 + e && x1 >= 5.3 - e && y0 <= -9.1 + e && y1 >= -5.1 - e,
        "{x0} {x1} {y0} {y1}"
    );
    // At the map's edge it is clamped, never out of range.
    let edge = hf.crop([1e4, -1e4], 2.0);
    assert!(edge.ncol >= 2 && edge.nrow >= 2);
    let (a, b) = (
        edge.sample_xy(0, edge.ncol - 1)[0],
        hf.sample_xy(0, hf.ncol - 1)[0],
    );
    assert!((a - b).abs() < 1e-9, "{a} vs {b}");
}

/// `TileKind::name` (the log keys' spelling) is serde's spelling in configs.
#[test]
fn tile_kind_names_are_their_serde_names() {
    for kind in TileKind::ALL {
        assert_eq!(
            serde_json::to_string(&kind).unwrap(),
            format!("\"{}\"", kind.name())
        );
    }
}
