//! Measures ray-cast throughput of the world's query pipeline on the camera's pixel rays.
use goji_sim::camera::Vec3;
use goji_sim::{Camera, CameraPose, Garden, GardenSpec, Intrinsics, SimError, World};
use rapier3d::prelude::*;
use std::time::Instant;

fn main() -> Result<(), SimError> {
    let garden = Garden::generate(&GardenSpec::default(), 1)?;
    let world = World::new(garden);
    let c = world.garden.corridor_centre(6.0);
    let cam = Camera::new(
        Intrinsics::default(),
        CameraPose {
            position: Vec3::new(6.0, c.y + 0.05, c.z + 0.6),
            yaw: 0.02,
            pitch: 20f32.to_radians(),
            roll: 0.0,
        },
    )?;
    let o = cam.pose.position;
    let dirs: Vec<Vec3> = (0..208)
        .flat_map(|y| (0..416).map(move |x| (x, y)))
        .map(|(x, y)| cam.pixel_ray(x, y))
        .collect();
    let tg: Vec<f32> = dirs
        .iter()
        .map(|d| world.garden.terrain.intersect(o, *d, 60.0).unwrap_or(60.0))
        .collect();
    let filter = QueryFilter::default().exclude_collider(world.ground);
    let qp = world.physics.query_pipeline_with_filter(filter);
    let t = Instant::now();
    let mut hits = 0;
    for (d, &m) in dirs.iter().zip(&tg) {
        if qp.cast_ray(&Ray::new(o, *d), m, true).is_some() {
            hits += 1;
        }
    }
    println!("plain casts: {:?} hits {hits}", t.elapsed());
    let t = Instant::now();
    for (d, &m) in dirs.iter().zip(&tg) {
        let _ = world.trace_plants(o, *d, m);
    }
    println!("trace_plants: {:?}", t.elapsed());
    for band in 0..4 {
        let t = Instant::now();
        for (d, &m) in dirs.iter().zip(&tg).skip(band * 52 * 416).take(52 * 416) {
            let _ = qp.cast_ray(&Ray::new(o, *d), m, true);
        }
        println!("band {band}: {:?}", t.elapsed());
    }
    let qp = world.physics.query_pipeline();
    let t = Instant::now();
    for d in dirs.iter() {
        let _ = qp.cast_ray(&Ray::new(o, *d), 60.0, true);
    }
    println!("with ground, unfiltered: {:?}", t.elapsed());
    Ok(())
}
