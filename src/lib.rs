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
//! - [`scene`]: the sequence file and its checks, the ECS components, the animation
//!   systems and the environment map;
//! - [`shapes`]: built-in solids, the brilliant, the cut library, crystal forms, OBJ and
//!   GemCAD meshes;
//! - [`trace`]: the flat frame scene and its ray queries, the interface event and a split's
//!   wavelengths, the tracer and the caustic photon passes;
//! - [`output`]: film and EXR, statistics, previews, sheets, heat maps, progress lines;
//! - on the ground floor, below all of these: [`input`] (safe reading of user files),
//!   [`frames`] (frame lists and farm shards), [`limits`] (the bounds on every number that
//!   sizes work), [`cancel`] (the stop flag), [`errors`] (how messages quote values),
//!   [`wide`] (lane vectors of any width and the instruction set they run on) and [`once`];
//! - at the top, the run itself: [`render`] (the frame loop).
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod cancel;
pub mod errors;
pub mod frames;
pub mod input;
pub mod limits;
pub mod once;
pub mod output;
pub mod render;
pub mod scene;
pub mod shapes;
pub mod signals;
pub mod spectral;
pub mod trace;
pub mod wide;
