//! End-to-end checks on rendered frames: determinism, truth line vs mask, plausible plant fraction,
//! bad specs. Few frames, so the suite stays fast.

use goji_sim::dataset::{
    CategoryChoice, DatasetSpec, FrameConfig, plan, render_frame, write_dataset,
};
use goji_sim::lighting::Category;
use goji_sim::render::RenderOptions;
use goji_sim::truth::{centre_line, vertex_rows};
use goji_sim::{Intrinsics, Lighting, Renderer, Season, SimError};

fn spec() -> DatasetSpec {
    DatasetSpec::default()
}

#[test]
fn same_seed_same_bytes_and_threads_do_not_matter() {
    let cfg = FrameConfig::draw(11, 3, Category::Dappled, Season::Summer);
    let (world, camera) = cfg.build(Intrinsics::default()).unwrap();
    let light = Lighting::sample(Category::Dappled, 0.0, &mut goji_sim::noise::Rng::new(5));
    let r = Renderer::new(&world, light);
    let one = r.render(&camera, &RenderOptions::default()).unwrap();
    let again = r.render(&camera, &RenderOptions::default()).unwrap();
    let multi = r
        .render(
            &camera,
            &RenderOptions {
                threads: 3,
                ..RenderOptions::default()
            },
        )
        .unwrap();
    assert_eq!(one.png_bytes().unwrap(), again.png_bytes().unwrap());
    assert_eq!(one.rgb, multi.rgb);
    assert_eq!(one.mask, multi.mask);
    // A different noise seed changes the pixels but not the mask.
    let other = r
        .render(
            &camera,
            &RenderOptions {
                noise_seed: 9,
                ..RenderOptions::default()
            },
        )
        .unwrap();
    assert_ne!(one.rgb, other.rgb);
    assert_eq!(one.mask, other.mask);
}

#[test]
fn dataset_twice_gives_identical_files() {
    let base = std::env::temp_dir().join(format!("goji-sim-test-{}", std::process::id()));
    let (a, b) = (base.join("a"), base.join("b"));
    let s = DatasetSpec {
        n: 2,
        seed: 4,
        ..spec()
    };
    write_dataset(&a, &s, &|| {}).unwrap();
    write_dataset(
        &b,
        &DatasetSpec {
            threads: 2,
            ..s.clone()
        },
        &|| {},
    )
    .unwrap();
    let mut names: Vec<_> = std::fs::read_dir(&a)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    names.sort();
    assert_eq!(names.len(), 2 * 4 + 1, "{names:?}");
    for n in names {
        let x = std::fs::read(a.join(&n)).unwrap();
        let y = std::fs::read(b.join(&n)).unwrap();
        assert_eq!(x, y, "{n:?} differs");
    }
    let line = std::fs::read_to_string(a.join("0001.line.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&line).unwrap();
    assert_eq!(v["rows"], serde_json::json!([0, 69, 138, 207]));
    assert_eq!(v["cols"].as_array().unwrap().len(), 4);
    // The second truth, the free corridor's centre: same rows, four columns.
    assert_eq!(v["free_cols"].as_array().unwrap().len(), 4);
    assert_eq!(v["free_visible"].as_array().unwrap().len(), 4);
    let _ = std::fs::remove_dir_all(&base);
}

#[test]
fn truth_line_lies_on_soil_and_plant_fraction_is_plausible() {
    let mut on_soil = 0;
    let mut total = 0;
    for cat in Category::ALL {
        for k in 0..2 {
            let cfg = FrameConfig::draw(21, 1 + k, cat, Season::Summer);
            let e = render_frame(&cfg, &spec()).unwrap();
            let f = &e.frame;
            let pf = f.plant_fraction();
            // Pitched 30-34 deg down, the frames are mostly soil with plant columns on
            // both sides (the paper's image 101 keeps about a third plant).
            assert!(
                (0.05..0.85).contains(&pf),
                "category {cat:?} frame {k}: plant fraction {pf}"
            );
            let (_, camera) = cfg.build(Intrinsics::default()).unwrap();
            let garden = goji_sim::Garden::generate(&cfg.garden, cfg.garden_seed).unwrap();
            for p in centre_line(&garden, &camera, &vertex_rows(f.height)) {
                if !p.visible || !(0.0..f.width as f32).contains(&p.col) {
                    continue;
                }
                total += 1;
                if f.mask[p.row * f.width + p.col as usize] == 0 {
                    on_soil += 1;
                }
            }
        }
    }
    assert!(total >= 16, "too few visible truth points: {total}");
    let frac = on_soil as f32 / total as f32;
    assert!(frac >= 0.8, "only {on_soil}/{total} truth points on soil");
}

#[test]
fn bad_specs_give_clear_errors() {
    let cases = [
        DatasetSpec { n: 0, ..spec() },
        DatasetSpec {
            threads: 0,
            ..spec()
        },
        DatasetSpec {
            intrinsics: Intrinsics {
                width: 100_000,
                ..Intrinsics::default()
            },
            ..spec()
        },
        DatasetSpec {
            intrinsics: Intrinsics {
                hfov_deg: f32::NAN,
                ..Intrinsics::default()
            },
            ..spec()
        },
    ];
    for c in cases {
        let e = plan(&c).unwrap_err();
        assert!(matches!(e, SimError::InvalidSpec { .. }));
        assert!(e.to_string().starts_with("invalid spec: "), "{e}");
    }
    assert!(Category::from_number(5).is_err());
    let ok = plan(&DatasetSpec {
        paper_split: true,
        category: CategoryChoice::Mixed,
        ..spec()
    })
    .unwrap();
    assert_eq!(ok.len(), 120);
    let count =
        |r: std::ops::Range<usize>, c: Category| ok[r].iter().filter(|f| f.category == c).count();
    for c in Category::ALL {
        assert_eq!(count(0..100, c), 25);
        assert_eq!(count(100..120, c), 5);
    }
    let bad = RenderOptions {
        threads: 0,
        ..RenderOptions::default()
    };
    assert!(bad.validate().is_err());
}
