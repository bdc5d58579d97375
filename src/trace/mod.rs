//! The tracer: the flat, read-only frame scene extracted from the posed world (triangles in
//! a BVH, surfaces, emitters, the environment, the camera), the counter-based sampler, and
//! the dispersive Whitted tracer of Sun et al. that runs on it, and the caustic photon passes
//! that feed its diffuse hits. Uses [`crate::spectral`];
//! knows nothing of files or of the ECS world beyond the extraction.

pub mod caustics;
pub mod counters;
pub mod fan;
pub mod frame_scene;
pub mod sampler;
pub mod tracer;
