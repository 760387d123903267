//! How much room a robot has: for each preset and seed, the plant parts (leaf balls, branch
//! capsules; weeds excluded, as in the contact count) that reach into the corridor inside the
//! chassis' height band, by lateral distance from the true corridor centre.
//!
//! `cargo run --release -p goji-sim --example corridor_clearance [SEEDS] [Z_LO Z_HI]`
//! Prints, per preset, the smallest free half-width over the row and the number of parts within
//! 0.30 / 0.35 / 0.40 m of the centre, by kind and by how the part got there.

use goji_sim::garden::Garden;
use goji_sim::scenario::{PRESETS, Scenario};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let seeds: u64 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(3);
    let z_lo: f32 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(0.08);
    let z_hi: f32 = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(0.42);
    let verbose = std::env::var_os("VERBOSE").is_some();
    println!("chassis band z {z_lo}..{z_hi} m");
    println!(
        "preset    seed  min-free-half-width  leaf<0.30 leaf<0.35 leaf<0.40  bark<0.30 bark<0.35 bark<0.40"
    );
    for name in PRESETS {
        for seed in 1..=seeds {
            let sc = Scenario::preset(name, seed).expect("preset");
            let mut spec = sc.garden_spec();
            // What-if overrides of the garden defaults.
            if let Some(v) = std::env::var("ROW_SPACING")
                .ok()
                .and_then(|s| s.parse().ok())
            {
                spec.row_spacing = v;
            }
            if let Some(v) = std::env::var("RADIUS_MAX")
                .ok()
                .and_then(|s| s.parse().ok())
            {
                spec.canopy_radius.1 = v;
            }
            let g = Garden::generate(&spec, sc.garden_seed()).expect("garden");
            let lateral = |x: f32, y: f32| {
                let c = g.corridor_centre(x);
                ((y - c.y) * g.heading(x).cos()).abs()
            };
            let in_row = |x: f32| x > 0.5 && x < sc.row_length - 0.5;
            let mut min_free = f32::MAX;
            let mut leaf = [0u32; 3];
            let mut bark = [0u32; 3];
            let lims = [0.30f32, 0.35, 0.40];
            for b in g.blobs.iter().filter(|b| b.plant != usize::MAX) {
                let (p, r) = (b.centre, b.radius);
                if !in_row(p.x) {
                    continue;
                }
                let ground = g.terrain.height(p.x, p.y);
                if p.z - r - ground > z_hi || p.z + r - ground < z_lo {
                    continue;
                }
                let d = lateral(p.x, p.y) - r;
                if verbose && d < 0.33 {
                    println!(
                        "  leaf x {:.2} z {:.3} r {:.3} free {d:.3} plant {}",
                        p.x,
                        p.z - ground,
                        r,
                        b.plant
                    );
                }
                min_free = min_free.min(d);
                for (k, l) in lims.iter().enumerate() {
                    leaf[k] += u32::from(d < *l);
                }
            }
            for t in &g.twigs {
                let mut best = f32::MAX;
                for i in 0..=16 {
                    let p = t.a + (t.b - t.a) * (i as f32 / 16.0);
                    let ground = g.terrain.height(p.x, p.y);
                    let z = p.z - ground;
                    if !in_row(p.x) || z - t.radius > z_hi || z + t.radius < z_lo {
                        continue;
                    }
                    best = best.min(lateral(p.x, p.y) - t.radius);
                }
                if verbose && best < 0.33 {
                    println!(
                        "  twig x {:.2} z {:.3}..{:.3} r {:.4} free {best:.3}",
                        t.a.x, t.a.z, t.b.z, t.radius
                    );
                }
                if best < f32::MAX {
                    min_free = min_free.min(best);
                    for (k, l) in lims.iter().enumerate() {
                        bark[k] += u32::from(best < *l);
                    }
                }
            }
            println!(
                "{name:9} {seed:4}  {min_free:19.3}  {:9} {:9} {:9}  {:9} {:9} {:9}",
                leaf[0], leaf[1], leaf[2], bark[0], bark[1], bark[2]
            );
        }
    }
}
