//! goji-sim: the simulated goji garden, its synthetic camera, and the host tools built on it.
//!
//! Two halves, kept apart:
//! - simulation: [`garden`] (spec → plants, weeds, terrain), [`world`] (Rapier colliders and ray
//!   queries), [`camera`] (pinhole, project/unproject), [`lighting`] (the paper's four light
//!   categories), [`render`] (one ray per pixel, shading, shadows, sensor effects), [`truth`]
//!   (true plant mask is in the render; true centre line here), [`noise`] (seeded RNG, textures);
//! - host tools: [`dataset`] (labelled frame export in the DESIGN.md layout).
//!
//! The `goji` CLI (src/main.rs, src/cli/) is a thin layer over both.

pub mod error;
pub mod noise;

// Simulation.
pub mod camera;
pub mod garden;
pub mod lighting;
pub mod render;
pub mod truth;
pub mod world;

// Closed loop.
pub mod chord;
pub mod closed_loop;
pub mod control;
pub mod faults;
pub mod metrics;
pub mod odometry;
pub mod robot;
pub mod scenario;

// Rerun recordings (the recorder itself only with the `rerun` feature).
pub mod recording;

// Host tools.
pub mod dataset;
pub mod tools;

pub use camera::{Camera, CameraPose, Intrinsics, Vec3};
pub use error::SimError;
pub use garden::{Garden, GardenSpec, Growth, Material, RowCurve, Season};
pub use lighting::{Category, Lighting};
pub use render::{Frame, RenderOptions, Renderer};
pub use world::World;
