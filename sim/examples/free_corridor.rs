//! Experiment: how far is the detected line from the centre of the *free* corridor (midway between
//! the crowns' footprints on the ground) rather than from the planting lines' midline (the
//! dataset's truth)? `free_corridor DATASET_DIR SEED` on a `--paper-split` dataset of that seed.
use goji_core::{DetectorConfig, Workspace, rng::SplitMix64, weights};
use goji_sim::camera::Vec3;
use goji_sim::dataset::{DatasetSpec, plan};
use goji_sim::garden::Garden;
use goji_sim::tools::eval::{frame_seed, line_points, median, point_line_errors};
use goji_sim::tools::images::{TrueLine, list_dataset, load_frame};
use goji_sim::tools::train::frame_view;

fn free_centre(g: &Garden, x: f32) -> Vec3 {
    let c = g.corridor_centre(x);
    let l = g.corridor_left_row();
    let (mut lo, mut hi) = (f32::NEG_INFINITY, f32::INFINITY);
    for p in g.plants.iter().filter(|p| p.row == l || p.row + 1 == l) {
        let dx = x - p.base.x;
        if dx.abs() >= p.radius {
            continue;
        }
        let half = (p.radius * p.radius - dx * dx).sqrt();
        if p.base.y > c.y {
            hi = hi.min(p.base.y - half);
        } else {
            lo = lo.max(p.base.y + half);
        }
    }
    if !lo.is_finite() || !hi.is_finite() {
        return c;
    }
    let y = 0.5 * (lo + hi);
    Vec3::new(x, y, g.terrain.height(x, y))
}

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let dir = std::path::Path::new(&a[1]);
    let seed: u64 = a[2].parse().unwrap();
    let spec = DatasetSpec {
        paper_split: true,
        seed,
        ..DatasetSpec::default()
    };
    let configs = plan(&spec).unwrap();
    let files = list_dataset(dir).unwrap();
    let mut ws = Box::new(Workspace::new());
    let w = weights::builtin();
    let (mut vs_truth, mut vs_free, mut truth_vs_free) = (Vec::new(), Vec::new(), Vec::new());
    for (cfg, f) in configs.iter().zip(&files) {
        let (world, camera) = cfg.build(spec.intrinsics).unwrap();
        let g = &world.garden;
        let x_cam = camera.pose.position.x;
        // The free centre projected at every 4th image row (ground points 0.2..25 m ahead).
        let mut pts = Vec::new();
        let mut s = 0.2f32;
        while s < 25.0 {
            if let Some((u, v)) = camera.project(free_centre(g, x_cam + s))
                && (0.0..208.0).contains(&v)
            {
                pts.push((f64::from(v) - 0.5, f64::from(u)));
            }
            s *= 1.03;
        }
        let free = TrueLine { points: pts };
        let l = load_frame(f).unwrap();
        let view = frame_view(&l).unwrap();
        let mut rng = SplitMix64::new(frame_seed(1, &l.files.name));
        let d = ws
            .detect(&w, &view, &DetectorConfig::DEFAULT, &mut rng, None)
            .unwrap();
        let det = line_points(&d);
        let t = l.line.as_ref().unwrap();
        let (Some(et), Some(ef), Some(etf)) = (
            point_line_errors(&det, t, 208),
            point_line_errors(&det, &free, 208),
            point_line_errors(&t.points, &free, 208),
        ) else {
            continue;
        };
        vs_truth.push(et);
        vs_free.push(ef);
        truth_vs_free.push(etf);
    }
    let med = |v: &Vec<(f64, f64)>| {
        (
            median(v.iter().map(|e| e.0).collect()).unwrap(),
            median(v.iter().map(|e| e.1).collect()).unwrap(),
        )
    };
    let bad = |v: &Vec<(f64, f64)>| v.iter().filter(|e| e.0 > 5.0 || e.1 > 20.0).count();
    println!("frames {}", vs_truth.len());
    println!(
        "detected vs planting midline: median {:.2} deg {:.1} px, bad {}",
        med(&vs_truth).0,
        med(&vs_truth).1,
        bad(&vs_truth)
    );
    println!(
        "detected vs free corridor:    median {:.2} deg {:.1} px, bad {}",
        med(&vs_free).0,
        med(&vs_free).1,
        bad(&vs_free)
    );
    println!(
        "planting midline vs free:     median {:.2} deg {:.1} px, bad {}",
        med(&truth_vs_free).0,
        med(&truth_vs_free).1,
        bad(&truth_vs_free)
    );
}
