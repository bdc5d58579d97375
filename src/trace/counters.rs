//! What a render counts: rays, splits, casts, cut-offs and time, per tile, frame or run.
//!
//! Counters are plain integers accumulated per tile and summed (pbrt-v4's habit), so they
//! cost nothing in the hot loop and do not depend on the thread count. The tracer owns them;
//! the statistics file ([`crate::output::stats`]) writes and reads them.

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
    /// Non-finite (NaN or infinite) samples, zeroed: camera samples that came out NaN or
    /// ±inf, plus pixels whose sum over their samples, or whose RGB, overflowed to ±inf
    /// (each such pixel counts once). The key keeps its historical name.
    pub nan_samples: u64,
    /// CPU nanoseconds spent tracing camera samples (the tiles' pixel loops), summed over
    /// threads.
    pub trace_ns: u64,
    /// Of those, nanoseconds spent on the monochromatic rays that splits created: the
    /// time attributable to splitting.
    pub split_ns: u64,
    /// Caustic photons emitted, over all passes (0 with caustics off).
    #[serde(default)]
    pub photons: u64,
    /// White photons that split at a dispersive object.
    #[serde(default)]
    pub photon_splits: u64,
    /// Photons stored on diffuse surfaces after a specular chain.
    #[serde(default)]
    pub photons_stored: u64,
    /// Wavelength bundles created: the monochromatic rays of one split entering a convex
    /// stone, traced together (and the sub-bundles made where their lanes diverge). Zero
    /// in statistics written before bundles existed.
    #[serde(default)]
    pub bundles: u64,
    /// Lane-steps traced in bundles: each is one cast of a monochromatic ray, also counted
    /// in `rays` and `mono_casts`.
    #[serde(default)]
    pub bundle_lanes: u64,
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
        self.trace_ns += o.trace_ns;
        self.split_ns += o.split_ns;
        self.photons += o.photons;
        self.photon_splits += o.photon_splits;
        self.photons_stored += o.photons_stored;
        self.bundles += o.bundles;
        self.bundle_lanes += o.bundle_lanes;
    }
}
