//! goji-viz: Rerun recordings of goji-nav runs, every detector stage and the simulated world.
//!
//! One [`Recorder`] wraps a Rerun recording stream (an `.rrd` file or a running viewer) and
//! logs, on timelines `frame` and `sim_time`, the entity paths of DESIGN.md: `camera/image`,
//! `camera/net`, `camera/otsu`, `camera/soil`, `camera/edges`, `camera/octagon`, `camera/line`,
//! `camera/truth`; `world/garden/…`, `world/robot`, `world/robot/camera`, `world/path/truth`,
//! `world/path/driven`; `metrics/…`; `events`; and `ga/best_fitness` on `ga_generation`.
//! The Rerun SDK stays inside this crate; callers pass goji-core types or the plain
//! [`scene`] types. [`inspect::read_rrd`] decodes a recording back with Rerun's own decoder.

pub mod inspect;
pub mod recorder;
mod rerun;
pub mod scene;

pub use recorder::{
    DEFAULT_FLUSH_EVERY, EVENTS, FRAME, GA_GENERATION, Level, Recorder, SIM_TIME, Sink, VizError,
};
pub use scene::{CameraImage, GardenScene, Ground, Pinhole, Pose3, Shrub};
