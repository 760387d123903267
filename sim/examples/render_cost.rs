//! Render cost of the benchmark's frame (dataset frame 1 of seed 1), for instruction counting:
//! `valgrind --tool=callgrind --toggle-collect='*Renderer*render*' target/release/examples/render_cost 3`
//! counts only the render of one category-3 frame (argument: category 1–4, optional thread count).
//! Also prints wall-clock times (inflated on a loaded machine) and writes /tmp/goji-cost-CAT.png.
use goji_sim::dataset::FrameConfig;
use goji_sim::lighting::Category;
use goji_sim::render::RenderOptions;
use goji_sim::{Intrinsics, Lighting, Renderer, Season, SimError};
use std::time::Instant;

fn main() -> Result<(), SimError> {
    let args: Vec<String> = std::env::args().collect();
    let cat = Category::from_number(args.get(1).and_then(|s| s.parse().ok()).unwrap_or(3))?;
    let threads: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(1);
    let season = if args.get(3).is_some_and(|s| s == "winter") {
        Season::Winter
    } else {
        Season::Summer
    };
    let t = Instant::now();
    let cfg = FrameConfig::draw(1, 1, Category::Dappled, season);
    let (world, camera) = cfg.build(Intrinsics::default())?;
    println!(
        "build {:?} ({} blobs, {} twigs)",
        t.elapsed(),
        world.garden.blobs.len(),
        world.garden.twigs.len()
    );
    let light = Lighting::sample(cat, camera.pose.yaw, &mut goji_sim::noise::Rng::new(3));
    let r = Renderer::new(&world, light);
    let opts = RenderOptions {
        threads,
        ..RenderOptions::default()
    };
    let t = Instant::now();
    let f = r.render(&camera, &opts)?;
    println!(
        "render cat {} threads {threads}: {:?}, plant fraction {:.3}",
        cat.number(),
        t.elapsed(),
        f.plant_fraction()
    );
    f.save_png(std::path::Path::new(&format!(
        "/tmp/goji-cost-{}{}.png",
        cat.number(),
        if season == Season::Winter { "w" } else { "" }
    )))?;
    Ok(())
}
