//! See what a policy does: rollouts recorded with the code of `vms eval` ([`recording`],
//! [`rollout`]), the G1 and its reference ghost as drawable frames ([`scene`]), a software
//! renderer to GIF/PNG for reports and CI ([`render`]), and the browser viewer's HTTP server
//! ([`server`], the page in `page/`, three.js vendored in `page/vendor/three`), fed also live
//! by a training job's actors ([`live`]).

pub mod error;
pub mod font;
pub mod live;
pub mod recording;
pub mod render;
pub mod rollout;
pub mod scene;
pub mod server;

pub use error::ViewError;
