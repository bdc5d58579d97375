//! Composite spectra (Sun et al. §3, Eqs. 6–7): a smooth part sampled on a fixed grid plus a
//! list of spikes.
//!
//! `S(λ) = S_smooth(λ) + Σ_m w_m · δ(λ − l_m)`.
//!
//! The smooth grid runs from 360 to 830 nm every 5 nm (95 samples). 360–830 nm is the
//! support of the CIE 1931 colour matching functions, so nothing visible is cut off; 5 nm is
//! the spacing of the CIE illuminant and lamp tables, so the built-in spectra sit exactly on
//! the grid with no resampling error, and it is finer than any feature of a smooth emitter,
//! absorber or reflector. Lines narrower than that are what the spikes are for. 95 `f32`
//! are 380 bytes: a product is one pass over them, cheap enough to carry a spectral
//! throughput on every white ray.
//!
//! All operations cost linear time in samples plus spikes; spikes are kept sorted by
//! wavelength with equal wavelengths merged, so a product can pair them in one sweep.

use thiserror::Error;

/// First smooth sample, nm.
pub const LAMBDA_MIN: f32 = 360.0;
/// Last smooth sample, nm.
pub const LAMBDA_MAX: f32 = 830.0;
/// Smooth grid spacing, nm.
pub const LAMBDA_STEP: f32 = 5.0;
/// Number of smooth samples.
pub const N_SAMPLES: usize = 95;
/// Spikes are allowed in the range of the colour matching tables, 360–830 nm.
pub const SPIKE_RANGE: (f32, f32) = (360.0, 830.0);
/// The wavelength range the stratum rays of a split cover, nm.
pub const STRATA_NM: (f32, f32) = (380.0, 780.0);

/// Wavelength of smooth sample `i`, nm.
#[inline]
pub fn sample_wavelength(i: usize) -> f32 {
    LAMBDA_MIN + LAMBDA_STEP * i as f32
}

/// What can be wrong with spectral input data.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum SpectrumError {
    /// A spike outside 360–830 nm.
    #[error("spike at {0} nm is outside 360–830 nm")]
    SpikeOutOfRange(f32),
    /// A negative or non-finite weight or value.
    #[error("{what} {value} at {lambda} nm is negative or not a number")]
    BadValue {
        /// "weight" or "value".
        what: &'static str,
        /// The offending number.
        value: f32,
        /// Where.
        lambda: f32,
    },
    /// A table whose wavelengths do not increase strictly.
    #[error("table wavelengths must increase strictly: entry {index} ({lambda} nm) does not")]
    NonIncreasing {
        /// Index of the first offending entry.
        index: usize,
        /// Its wavelength.
        lambda: f32,
    },
    /// A table with fewer than two points.
    #[error("a spectral table needs at least two points")]
    TooShort,
    /// A non-finite wavelength.
    #[error("wavelength {0} is not a finite number")]
    BadWavelength(f32),
}

/// The smooth part: samples at `sample_wavelength(i)`, linearly interpolated in between,
/// zero outside the grid.
#[derive(Clone, Copy, PartialEq, Debug)]
pub struct Smooth(pub [f32; N_SAMPLES]);

impl Default for Smooth {
    fn default() -> Self {
        Smooth::ZERO
    }
}

impl Smooth {
    /// Zero everywhere.
    pub const ZERO: Smooth = Smooth([0.0; N_SAMPLES]);

    /// The same value at every sample.
    pub const fn constant(v: f32) -> Smooth {
        Smooth([v; N_SAMPLES])
    }

    /// Samples a function of wavelength (nm) at the grid.
    pub fn from_fn(mut f: impl FnMut(f32) -> f32) -> Smooth {
        let mut s = [0.0; N_SAMPLES];
        for (i, v) in s.iter_mut().enumerate() {
            *v = f(sample_wavelength(i));
        }
        Smooth(s)
    }

    /// Linear interpolation at `lambda` (Eq. 7's `S(l_m)`); zero outside 360–830 nm.
    #[inline]
    pub fn eval(&self, lambda: f32) -> f32 {
        let x = (lambda - LAMBDA_MIN) / LAMBDA_STEP;
        if !(0.0..=(N_SAMPLES - 1) as f32).contains(&x) {
            return 0.0;
        }
        let i = (x as usize).min(N_SAMPLES - 2);
        let t = x - i as f32;
        self.0[i] + t * (self.0[i + 1] - self.0[i])
    }

    /// Pointwise product.
    #[inline]
    pub fn mul(&self, o: &Smooth) -> Smooth {
        let mut s = self.0;
        for (a, b) in s.iter_mut().zip(o.0.iter()) {
            *a *= b;
        }
        Smooth(s)
    }

    /// In-place pointwise product.
    #[inline]
    pub fn mul_assign(&mut self, o: &Smooth) {
        for (a, b) in self.0.iter_mut().zip(o.0.iter()) {
            *a *= b;
        }
    }

    /// Pointwise sum.
    pub fn add(&self, o: &Smooth) -> Smooth {
        let mut s = self.0;
        for (a, b) in s.iter_mut().zip(o.0.iter()) {
            *a += b;
        }
        Smooth(s)
    }

    /// Every sample times `k`.
    #[inline]
    pub fn scale(&self, k: f32) -> Smooth {
        let mut s = self.0;
        for a in s.iter_mut() {
            *a *= k;
        }
        Smooth(s)
    }

    /// Largest sample.
    #[inline]
    pub fn max(&self) -> f32 {
        self.0.iter().copied().fold(0.0, f32::max)
    }

    /// True when every sample is zero.
    pub fn is_zero(&self) -> bool {
        self.0.iter().all(|&v| v == 0.0)
    }
}

/// A spike: power `weight` concentrated at `lambda` nm.
#[derive(Clone, Copy, PartialEq, Debug)]
pub struct Spike {
    /// Wavelength, nm.
    pub lambda: f32,
    /// Weight (the integral of the delta).
    pub weight: f32,
}

/// A composite spectrum: smooth part plus spikes sorted by wavelength.
#[derive(Clone, PartialEq, Debug, Default)]
pub struct Spectrum {
    /// The sampled part.
    pub smooth: Smooth,
    spikes: Vec<Spike>,
}

impl Spectrum {
    /// Zero everywhere, no spikes.
    pub fn zero() -> Spectrum {
        Spectrum::default()
    }

    /// A spectrum with only a smooth part.
    pub fn from_smooth(smooth: Smooth) -> Spectrum {
        Spectrum {
            smooth,
            spikes: Vec::new(),
        }
    }

    /// The same value at every wavelength (no spikes).
    pub fn constant(v: f32) -> Spectrum {
        Spectrum::from_smooth(Smooth::constant(v))
    }

    /// A monochromatic spectrum: one spike and no smooth part.
    pub fn monochromatic(lambda: f32, weight: f32) -> Result<Spectrum, SpectrumError> {
        Spectrum::from_parts(Smooth::ZERO, &[Spike { lambda, weight }])
    }

    /// Checks and assembles a smooth part and spikes. Spikes at the same wavelength merge.
    pub fn from_parts(smooth: Smooth, spikes: &[Spike]) -> Result<Spectrum, SpectrumError> {
        for (i, &v) in smooth.0.iter().enumerate() {
            if !v.is_finite() || v < 0.0 {
                return Err(SpectrumError::BadValue {
                    what: "value",
                    value: v,
                    lambda: sample_wavelength(i),
                });
            }
        }
        for s in spikes {
            if !s.lambda.is_finite() {
                return Err(SpectrumError::BadWavelength(s.lambda));
            }
            if s.lambda < SPIKE_RANGE.0 || s.lambda > SPIKE_RANGE.1 {
                return Err(SpectrumError::SpikeOutOfRange(s.lambda));
            }
            if !s.weight.is_finite() || s.weight < 0.0 {
                return Err(SpectrumError::BadValue {
                    what: "weight",
                    value: s.weight,
                    lambda: s.lambda,
                });
            }
        }
        let mut sorted = spikes.to_vec();
        sorted.sort_by(|a, b| a.lambda.total_cmp(&b.lambda));
        Ok(Spectrum {
            smooth,
            spikes: merge_equal(sorted),
        })
    }

    /// A smooth spectrum from a table of (wavelength nm, value), strictly increasing in
    /// wavelength, linearly interpolated onto the grid and zero outside the table.
    pub fn from_table(points: &[(f32, f32)]) -> Result<Spectrum, SpectrumError> {
        Ok(Spectrum::from_smooth(smooth_from_table(points)?))
    }

    /// The spikes, sorted by wavelength.
    pub fn spikes(&self) -> &[Spike] {
        &self.spikes
    }

    /// True when there is neither smooth power nor a spike.
    pub fn is_zero(&self) -> bool {
        self.smooth.is_zero() && self.spikes.iter().all(|s| s.weight == 0.0)
    }

    /// Weight of the spike at exactly `lambda`, or zero.
    pub fn spike_at(&self, lambda: f32) -> f32 {
        self.spikes
            .iter()
            .find(|s| s.lambda == lambda)
            .map_or(0.0, |s| s.weight)
    }

    /// Sum: smooth parts add pointwise; spikes stay separate lines (equal wavelengths merge).
    pub fn add(&self, o: &Spectrum) -> Spectrum {
        let mut spikes = Vec::with_capacity(self.spikes.len() + o.spikes.len());
        let (mut i, mut j) = (0, 0);
        while i < self.spikes.len() || j < o.spikes.len() {
            let take_a = j >= o.spikes.len()
                || (i < self.spikes.len() && self.spikes[i].lambda <= o.spikes[j].lambda);
            if take_a {
                spikes.push(self.spikes[i]);
                i += 1;
            } else {
                spikes.push(o.spikes[j]);
                j += 1;
            }
        }
        Spectrum {
            smooth: self.smooth.add(&o.smooth),
            spikes: merge_equal(spikes),
        }
    }

    /// Everything times `k`.
    pub fn scale(&self, k: f32) -> Spectrum {
        Spectrum {
            smooth: self.smooth.scale(k),
            spikes: self
                .spikes
                .iter()
                .map(|s| Spike {
                    lambda: s.lambda,
                    weight: s.weight * k,
                })
                .collect(),
        }
    }

    /// Product, `(S₁ + P₁)(S₂ + P₂) = S₁S₂ + S₁P₂ + P₁S₂ + P₁P₂`: smooth × smooth pointwise;
    /// smooth × spike is the spike scaled by the smooth part interpolated at its wavelength
    /// (Eq. 7); spike × spike survives only where both have a line at the same wavelength.
    pub fn mul(&self, o: &Spectrum) -> Spectrum {
        let mut spikes = Vec::with_capacity(self.spikes.len() + o.spikes.len());
        for s in &self.spikes {
            spikes.push(Spike {
                lambda: s.lambda,
                weight: s.weight * o.smooth.eval(s.lambda),
            });
        }
        for s in &o.spikes {
            spikes.push(Spike {
                lambda: s.lambda,
                weight: s.weight * self.smooth.eval(s.lambda),
            });
        }
        let (mut i, mut j) = (0, 0);
        while i < self.spikes.len() && j < o.spikes.len() {
            let (a, b) = (self.spikes[i], o.spikes[j]);
            if a.lambda == b.lambda {
                spikes.push(Spike {
                    lambda: a.lambda,
                    weight: a.weight * b.weight,
                });
                i += 1;
                j += 1;
            } else if a.lambda < b.lambda {
                i += 1;
            } else {
                j += 1;
            }
        }
        spikes.retain(|s| s.weight != 0.0);
        spikes.sort_by(|a, b| a.lambda.total_cmp(&b.lambda));
        Spectrum {
            smooth: self.smooth.mul(&o.smooth),
            spikes: merge_equal(spikes),
        }
    }

    /// Moves narrow lines that a 5 nm table has binned into single samples back into
    /// spikes. For each line wavelength, the nearest sample's excess over a baseline drawn
    /// between the nearest samples that hold no line becomes a spike of weight
    /// `excess · 5 nm` at the exact wavelength, so the total power is unchanged.
    pub fn with_lines_extracted(&self, lines: &[f32]) -> Spectrum {
        let index = |l: f32| ((l - LAMBDA_MIN) / LAMBDA_STEP).round() as usize;
        let line_bins: Vec<usize> = lines.iter().map(|&l| index(l)).collect();
        let mut smooth = self.smooth;
        let mut spikes = self.spikes.clone();
        for (&l, &i) in lines.iter().zip(&line_bins) {
            if i == 0 || i + 1 >= N_SAMPLES {
                continue;
            }
            let left = (0..i).rev().find(|k| !line_bins.contains(k)).unwrap_or(0);
            let right = (i + 1..N_SAMPLES)
                .find(|k| !line_bins.contains(k))
                .unwrap_or(N_SAMPLES - 1);
            let t = (i - left) as f32 / (right - left) as f32;
            let base = self.smooth.0[left] + t * (self.smooth.0[right] - self.smooth.0[left]);
            let excess = self.smooth.0[i] - base;
            if excess > 0.0 {
                smooth.0[i] = base;
                spikes.push(Spike {
                    lambda: l,
                    weight: excess * LAMBDA_STEP,
                });
            }
        }
        spikes.sort_by(|a, b| a.lambda.total_cmp(&b.lambda));
        Spectrum {
            smooth,
            spikes: merge_equal(spikes),
        }
    }
}

/// Resamples a strictly increasing (wavelength, value) table onto the grid.
pub fn smooth_from_table(points: &[(f32, f32)]) -> Result<Smooth, SpectrumError> {
    if points.len() < 2 {
        return Err(SpectrumError::TooShort);
    }
    for (i, &(l, v)) in points.iter().enumerate() {
        if !l.is_finite() {
            return Err(SpectrumError::BadWavelength(l));
        }
        if i > 0 && l <= points[i - 1].0 {
            return Err(SpectrumError::NonIncreasing {
                index: i,
                lambda: l,
            });
        }
        if !v.is_finite() || v < 0.0 {
            return Err(SpectrumError::BadValue {
                what: "value",
                value: v,
                lambda: l,
            });
        }
    }
    let (first, last) = (points[0].0, points[points.len() - 1].0);
    let mut j = 0;
    Ok(Smooth::from_fn(|l| {
        if l < first || l > last {
            return 0.0;
        }
        while j + 2 < points.len() && points[j + 1].0 < l {
            j += 1;
        }
        let ((l0, v0), (l1, v1)) = (points[j], points[j + 1]);
        v0 + (l - l0) / (l1 - l0) * (v1 - v0)
    }))
}

fn merge_equal(sorted: Vec<Spike>) -> Vec<Spike> {
    let mut out: Vec<Spike> = Vec::with_capacity(sorted.len());
    for s in sorted {
        match out.last_mut() {
            Some(last) if last.lambda == s.lambda => last.weight += s.weight,
            _ => out.push(s),
        }
    }
    out
}
