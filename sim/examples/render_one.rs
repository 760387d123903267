//! Renders one frame per lighting category to /tmp/goji-sim-*.png for looking at.
use goji_sim::*;
use std::time::Instant;

fn main() -> Result<(), SimError> {
    let args: Vec<String> = std::env::args().collect();
    let seed: u64 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(1);
    let season = if args.get(2).is_some_and(|s| s == "winter") {
        Season::Winter
    } else {
        Season::Summer
    };
    let t = Instant::now();
    let garden = Garden::generate(
        &GardenSpec {
            season,
            ..GardenSpec::default()
        },
        seed,
    )?;
    let world = World::new(garden);
    println!(
        "garden+world {:?} ({} blobs, {} twigs)",
        t.elapsed(),
        world.garden.blobs.len(),
        world.garden.twigs.len()
    );
    let c = world.garden.corridor_centre(6.0);
    let cam = Camera::new(
        Intrinsics::default(),
        CameraPose {
            position: Vec3::new(6.0, c.y + 0.05, c.z + 0.55),
            yaw: 0.02,
            pitch: 27f32.to_radians(),
            roll: 0.0,
        },
    )?;
    for cat in Category::ALL {
        let mut rng = noise::Rng::new(seed ^ cat.number() as u64);
        let r = Renderer::new(&world, Lighting::sample(cat, 0.0, &mut rng));
        let t = Instant::now();
        let f = r.render(&cam, &RenderOptions::default())?;
        println!(
            "cat {} render {:?} plant {:.3}",
            cat.number(),
            t.elapsed(),
            f.plant_fraction()
        );
        f.save_png(std::path::Path::new(&format!(
            "/tmp/goji-sim-{}.png",
            cat.number()
        )))?;
    }
    Ok(())
}
