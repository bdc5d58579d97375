//! The scene and its file: the RON sequence format (phase one), its checking against the
//! bounds of [`crate::limits`] and resolution into an ECS world (phase two), the world's
//! components, the animation systems that pose it each frame, and the environment map.
//! Uses [`crate::spectral`] and [`crate::shapes`]; the tracer never sees this world, only
//! the frame scene extracted from it.

pub mod animation;
pub mod components;
pub mod environment;
pub mod overlap;
pub mod resolve;
pub mod sequence;
