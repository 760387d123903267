//! Rerun's SDK under the names the `rerun` crate gives it, from the SDK's own crates.
//!
//! goji-viz only writes `.rrd` files and streams to a viewer, which is all `re_sdk` and
//! `re_sdk_types`. The `rerun` umbrella crate re-exports exactly these, but also depends, whatever
//! its features, on the viewer side (entity database, chunk store, the data-platform client and
//! its TLS stack with the aws-lc and ring C builds): 53 crates of the Rerun build that a
//! recording never runs. Below: the names of `rerun`'s prelude that goji-viz uses.

pub use re_sdk::*;
pub use re_sdk_types::components::{Color, FillMode, ImageFormat, MediaType, TextLogLevel};
pub use re_sdk_types::datatypes::{ChannelDatatype, Rgba32};
pub use re_sdk_types::{archetypes::*, components};
