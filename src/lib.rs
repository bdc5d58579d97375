//! gemfire: a batch renderer for light dispersion in crystals and gems.
//!
//! It follows Sun, Fracchia, Drew and Calvert, "Rendering light dispersion with a composite
//! spectral model": a Whitted-style tracer whose white rays split once, on first entering a
//! dispersive object, into monochromatic rays, over spectra made of a smooth sampled part
//! plus spikes. One module per concept:
//!
//! - [`spectrum`]: composite spectra and their algebra;
//! - [`colour`]: spectra to CIE XYZ and linear sRGB;
//! - [`illuminant`]: built-in and user light spectra;
//! - [`environment`]: HDR environment maps (studio light) and RGB → spectrum bases;
//! - [`dispersion`]: refractive index laws and material presets;
//! - [`optics`]: reflection, refraction, Fresnel;
//! - [`data`]: the embedded reference tables.
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod animation;
pub mod asc;
pub mod colour;
pub mod components;
pub mod crystals;
pub mod cuts;
pub mod data;
pub mod dispersion;
pub mod environment;
pub mod film;
pub mod frame_scene;
pub mod frames;
pub mod illuminant;
pub mod input;
pub mod limits;
pub mod materials_cmd;
pub mod obj;
pub mod optics;
pub mod preview;
pub mod progress;
pub mod provenance;
pub mod render;
pub mod report;
pub mod resolve;
pub mod sampler;
pub mod sequence;
pub mod shapes;
pub mod spectrum;
pub mod stats;
pub mod tracer;
