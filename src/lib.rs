//! gemfire: a batch renderer for light dispersion in crystals and gems.
//!
//! It follows Sun, Fracchia, Drew and Calvert, "Rendering light dispersion with a composite
//! spectral model": a Whitted-style tracer whose white rays split once, on first entering a
//! dispersive object, into monochromatic rays, over spectra made of a smooth sampled part
//! plus spikes. The crate is grouped by concept, each folder's `mod.rs` saying what lives
//! there and what it may use:
//!
//! - [`spectral`]: composite spectra, CIE colour, light spectra, index laws, Fresnel, the
//!   embedded reference tables;
//! - [`scene`]: the sequence file, its bounds and checks, the ECS components and the
//!   animation systems;
//! - [`shapes`]: built-in solids, the brilliant, the cut library, crystal forms, OBJ and
//!   GemCAD meshes;
//! - [`trace`]: the flat frame scene, the sampler, the environment, the tracer and the
//!   caustic photon passes;
//! - [`output`]: film and EXR, statistics, previews, sheets, heat maps, progress lines;
//! - at the top, the run itself: [`render`] (the frame loop), [`frames`] (frame lists and
//!   farm shards) and [`input`] (safe reading of user files).
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod frames;
pub mod input;
pub mod once;
pub mod output;
pub mod render;
pub mod scene;
pub mod shapes;
pub mod signals;
pub mod spectral;
pub mod trace;
