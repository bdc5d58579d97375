//! The wavelengths of a split, decided once for a frame: whether a dielectric splits at all,
//! the N stratum wavelengths with their jitter and band, the line wavelengths with their
//! index, and the band a monochromatic ray's light belongs to in the photon map.
//!
//! Eye rays ([`crate::trace::white`]), caustic photons ([`crate::trace::caustics`]) and the
//! photon map's band lookup all ask this one value, so they cannot disagree: with
//! `tracer.dispersion: false` (`--no-dispersion`) nothing splits anywhere, photons included,
//! and every dielectric keeps its constant index n_D — the baseline splitting is priced
//! against.

use crate::scene::sequence::TracerSettings;
use crate::spectral::spectrum::STRATA_NM;

/// What a monochromatic ray (or photon) stands for.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Mono {
    /// A stratum ray: the smooth part over a band of this width (nm).
    Band(f32),
    /// A line ray: the emitters' line with this index in `FrameScene::lines`.
    Line(u32),
}

/// How a frame splits white light.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Wavelengths {
    /// Stratum rays per split, N.
    pub strata: u32,
    /// The width of a stratum, Δλ = 400 nm / N.
    pub band: f32,
    /// Whether dispersive dielectrics split (`tracer.dispersion`).
    pub dispersion: bool,
}

impl Wavelengths {
    /// The wavelengths of a render with `settings`.
    pub fn of(settings: &TracerSettings) -> Wavelengths {
        Wavelengths {
            strata: settings.wavelengths,
            band: (STRATA_NM.1 - STRATA_NM.0) / settings.wavelengths as f32,
            dispersion: settings.dispersion,
        }
    }

    /// Whether white light splits at a dielectric whose index law `disperses`: the one rule
    /// for eye rays and photons.
    #[inline]
    pub fn splits(&self, disperses: bool) -> bool {
        disperses && self.dispersion
    }

    /// The wavelength of stratum `k` under a split's `jitter` (in [0, 1); 0.5 gives the
    /// paper's fixed centres).
    #[inline]
    pub fn stratum(&self, k: u32, jitter: f32) -> f32 {
        STRATA_NM.0 + (k as f32 + jitter) * self.band
    }

    /// The stratum rays of one split, in wavelength order: (λ_k, its band).
    #[inline]
    pub fn strata(&self, jitter: f32) -> impl Iterator<Item = (f32, Mono)> + '_ {
        (0..self.strata).map(move |k| (self.stratum(k, jitter), Mono::Band(self.band)))
    }

    /// The band of the photon map that light of `lambda` carried as `kind` belongs to: its
    /// stratum (0 to N − 1), or N + the index of its line. The same arithmetic for a photon
    /// and a camera ray, so both place a wavelength alike.
    #[inline]
    pub fn band_of(&self, lambda: f32, kind: Mono) -> u32 {
        match kind {
            Mono::Band(width) => (((lambda - STRATA_NM.0) / width) as u32).min(self.strata - 1),
            Mono::Line(i) => self.strata + i,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Strata tile 380–780 nm, each wavelength falls in its own stratum for jitters inside (0, 1),
    /// lines come after the strata, and splitting needs both a dispersive law and the switch.
    #[test]
    fn strata_lines_and_the_switch() {
        let w = Wavelengths {
            strata: 9,
            band: 400.0 / 9.0,
            dispersion: true,
        };
        // (At a jitter of exactly 0 a wavelength sits on its stratum's lower edge, where
        // rounding may place it in the stratum below: the same for photons and eye rays.)
        for jitter in [1e-3, 0.25, 0.5, 0.999] {
            for (k, (l, kind)) in w.strata(jitter).enumerate() {
                assert!((380.0..780.0).contains(&l), "{l}");
                assert_eq!(w.band_of(l, kind), k as u32, "λ {l} jitter {jitter}");
            }
        }
        assert_eq!(w.band_of(589.0, Mono::Line(2)), 11);
        assert!(w.splits(true) && !w.splits(false));
        let off = Wavelengths {
            dispersion: false,
            ..w
        };
        assert!(!off.splits(true) && !off.splits(false));
    }
}
