//! Render cost of one 416×208 frame (categories 3 and 4, single- and multi-threaded; a winter
//! frame), and the cost of building a frame's garden and world.
use criterion::{Criterion, criterion_group, criterion_main};
use goji_sim::dataset::FrameConfig;
use goji_sim::lighting::Category;
use goji_sim::render::RenderOptions;
use goji_sim::{Intrinsics, Lighting, Renderer, Season};

fn bench(c: &mut Criterion) {
    let cfg = FrameConfig::draw(1, 1, Category::Dappled, Season::Summer);
    let (world, camera) = cfg.build(Intrinsics::default()).expect("frame builds");
    for cat in [Category::Dappled, Category::Cloudy] {
        let light = Lighting::sample(cat, camera.pose.yaw, &mut goji_sim::noise::Rng::new(3));
        let r = Renderer::new(&world, light);
        c.bench_function(
            &format!("render_416x208_cat{}_1thread", cat.number()),
            |b| {
                b.iter(|| {
                    r.render(&camera, &RenderOptions::default())
                        .expect("renders")
                })
            },
        );
        let mt = RenderOptions {
            threads: 2,
            ..RenderOptions::default()
        };
        c.bench_function(
            &format!("render_416x208_cat{}_2threads", cat.number()),
            |b| b.iter(|| r.render(&camera, &mt).expect("renders")),
        );
    }
    let wcfg = FrameConfig::draw(1, 1, Category::Dappled, Season::Winter);
    let (wworld, wcamera) = wcfg.build(Intrinsics::default()).expect("frame builds");
    let light = Lighting::sample(
        Category::Dappled,
        wcamera.pose.yaw,
        &mut goji_sim::noise::Rng::new(3),
    );
    let wr = Renderer::new(&wworld, light);
    c.bench_function("render_416x208_cat3_winter_1thread", |b| {
        b.iter(|| {
            wr.render(&wcamera, &RenderOptions::default())
                .expect("renders")
        })
    });
    c.bench_function("garden_and_world_build", |b| {
        b.iter(|| cfg.build(Intrinsics::default()).expect("builds"))
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10);
    targets = bench
}
criterion_main!(benches);
