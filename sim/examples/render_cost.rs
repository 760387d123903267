//! Render cost of the benchmark's frame (dataset frame 1 of seed 1), for instruction counting:
//! `valgrind --tool=callgrind --toggle-collect='*Renderer*render*' target/release/examples/render_cost 3`
//! counts only the render of one category-3 frame (argument: category 1–4, optional thread count).
//! Also prints wall-clock and on-CPU time per frame (the latter from /proc/thread-self/schedstat,
//! so time spent waiting for a core on a loaded machine does not count; repeat with `REPS=n`)
//! and writes /tmp/goji-cost-CAT.png.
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
    let reps: u32 = std::env::var("REPS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1);
    let mut f = r.render(&camera, &opts)?;
    let mut best_cpu = f64::MAX;
    let t = Instant::now();
    for _ in 0..reps {
        let c0 = cpu_ns();
        f = r.render(&camera, &opts)?;
        best_cpu = best_cpu.min((cpu_ns() - c0) as f64 * 1e-6);
    }
    if reps > 0 {
        println!(
            "render cat {} threads {threads}: wall {:.1} ms/frame, on-CPU (this thread, best of {reps}) {:.1} ms",
            cat.number(),
            t.elapsed().as_secs_f64() * 1e3 / reps as f64,
            best_cpu,
        );
    }
    println!("plant fraction {:.3}", f.plant_fraction());
    f.save_png(std::path::Path::new(&format!(
        "/tmp/goji-cost-{}{}.png",
        cat.number(),
        if season == Season::Winter { "w" } else { "" }
    )))?;
    Ok(())
}

/// Nanoseconds this thread has run on a CPU (0 where /proc is missing).
fn cpu_ns() -> u64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| s.split_whitespace().next()?.parse().ok())
        .unwrap_or(0)
}
