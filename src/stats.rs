//! Per-frame statistics of the splitting: the user's profiling instrument.
//!
//! Counters are plain integers accumulated per tile and summed (pbrt-v4's habit), so they
//! cost nothing in the hot loop and do not depend on the thread count.

use std::ops::AddAssign;

use serde::{Deserialize, Serialize};

/// Ray counts of one tile, one frame or a whole run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Counters {
    /// Primary rays.
    pub camera_rays: u64,
    /// Every ray cast: camera, secondary, monochromatic and shadow rays.
    pub rays: u64,
    /// Shadow rays toward lights (included in `rays`).
    pub shadow_rays: u64,
    /// Split events: white rays that met a dispersive object.
    pub splits: u64,
    /// Monochromatic rays created by splits, stratum and line rays together.
    pub mono_rays: u64,
    /// Line rays created by splits (one per distinct spike wavelength of the lights).
    pub line_rays: u64,
    /// Casts made by monochromatic rays and their descendants (included in `rays`).
    pub mono_casts: u64,
    /// Total internal reflections.
    pub tir: u64,
    /// Rays not traced because the depth limit was reached.
    pub cut_depth: u64,
    /// Rays not traced because their throughput fell below the cut-off.
    pub cut_weight: u64,
    /// Camera samples that came out NaN or infinite (counted and zeroed).
    pub nan_samples: u64,
}

impl AddAssign for Counters {
    fn add_assign(&mut self, o: Counters) {
        self.camera_rays += o.camera_rays;
        self.rays += o.rays;
        self.shadow_rays += o.shadow_rays;
        self.splits += o.splits;
        self.mono_rays += o.mono_rays;
        self.line_rays += o.line_rays;
        self.mono_casts += o.mono_casts;
        self.tir += o.tir;
        self.cut_depth += o.cut_depth;
        self.cut_weight += o.cut_weight;
        self.nan_samples += o.nan_samples;
    }
}

/// One line of `<name>.stats.jsonl`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FrameRecord {
    /// Frame number.
    pub frame: u32,
    /// Image width.
    pub width: u32,
    /// Image height.
    pub height: u32,
    /// Samples per pixel.
    pub spp: u32,
    /// Stratum rays per split.
    pub wavelengths: u32,
    /// Wall-clock seconds to trace the frame (not counting the file write).
    pub seconds: f64,
    /// Seconds to pose the world and build the frame scene and its BVH.
    pub build_seconds: f64,
    /// Million rays per second.
    pub mrays_per_s: f64,
    /// The counters.
    #[serde(flatten)]
    pub counters: Counters,
}
