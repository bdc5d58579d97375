//! Light spectra: the built-in emitters and user data.
//!
//! Presets are returned as their sources tabulate them (relative power); a light scales
//! its spectrum to unit luminance before applying its radiance or power, so presets and
//! user tables are interchangeable in a scene.

use crate::spectral::data::{Table, ILLUMINANT_A, ILLUMINANT_D65, ILLUMINANT_F11, LAMP_MERCURY};
use crate::spectral::spectrum::{smooth_from_table, Smooth, Spectrum, SpectrumError, Spike};

/// Sodium D2 line, nm (standard air; HyperPhysics).
pub const NA_D2: f32 = 588.995;
/// Sodium D1 line, nm.
pub const NA_D1: f32 = 589.5924;
/// The strong mercury lines, nm (NIST Handbook of Basic Atomic Spectroscopic Data).
pub const HG_LINES: [f32; 5] = [404.6563, 435.8328, 546.0735, 576.9598, 579.0663];

fn table_smooth(text: &'static str) -> Smooth {
    let pts: Vec<(f32, f32)> = Table::parse(text)
        .numeric(&[0, 1])
        .into_iter()
        .map(|r| (r[0] as f32, r[1] as f32))
        .collect();
    smooth_from_table(&pts).expect("embedded illuminant tables are valid")
}

/// CIE standard illuminant D65 (daylight, 6504 K).
pub fn d65() -> Spectrum {
    Spectrum::from_smooth(table_smooth(ILLUMINANT_D65))
}

/// CIE standard illuminant A (incandescent, 2856 K).
pub fn illuminant_a() -> Spectrum {
    Spectrum::from_smooth(table_smooth(ILLUMINANT_A))
}

/// Equal-energy white (CIE illuminant E): 1 at every wavelength.
pub fn equal_energy() -> Spectrum {
    Spectrum::constant(1.0)
}

/// Planck's law for a blackbody at `kelvin`, normalised to 1 at 560 nm.
/// `B(λ, T) = 2hc² / λ⁵ / (exp(hc / λkT) − 1)`.
pub fn blackbody(kelvin: f32) -> Result<Spectrum, SpectrumError> {
    if !kelvin.is_finite() || kelvin <= 0.0 {
        return Err(SpectrumError::BadValue {
            what: "temperature",
            value: kelvin,
            lambda: 0.0,
        });
    }
    const C2: f64 = 1.438_776_877e-2; // hc/k, m·K
    let planck = |nm: f32| {
        let l = nm as f64 * 1e-9;
        1.0 / (l.powi(5) * ((C2 / (l * kelvin as f64)).exp_m1()))
    };
    let norm = planck(560.0);
    Ok(Spectrum::from_smooth(Smooth::from_fn(|l| {
        (planck(l) / norm) as f32
    })))
}

/// Low-pressure sodium: the D2 and D1 lines as spikes, D2 twice as strong, no smooth part.
pub fn sodium() -> Spectrum {
    Spectrum::from_parts(
        Smooth::ZERO,
        &[
            Spike {
                lambda: NA_D2,
                weight: 2.0,
            },
            Spike {
                lambda: NA_D1,
                weight: 1.0,
            },
        ],
    )
    .expect("sodium lines are valid")
}

/// A mercury lamp: its five strong lines as spikes, weighted by the power a measured lamp
/// (NIST CQS) puts in their 5 nm bins, and the small continuum left over as the smooth part.
pub fn mercury() -> Spectrum {
    Spectrum::from_smooth(table_smooth(LAMP_MERCURY)).with_lines_extracted(&HG_LINES)
}

/// CIE F11, a narrow-band tri-phosphor fluorescent lamp: the phosphor bands as the smooth
/// part and the mercury lines that the 5 nm table bins back out as spikes.
pub fn f11() -> Spectrum {
    Spectrum::from_smooth(table_smooth(ILLUMINANT_F11)).with_lines_extracted(&HG_LINES)
}

/// A user spectrum: a table of (nm, value) for the smooth part and a list of (nm, weight)
/// spikes; either may be empty.
pub fn user(table: &[(f32, f32)], spikes: &[(f32, f32)]) -> Result<Spectrum, SpectrumError> {
    let smooth = if table.is_empty() {
        Smooth::ZERO
    } else {
        smooth_from_table(table)?
    };
    let spikes: Vec<Spike> = spikes
        .iter()
        .map(|&(lambda, weight)| Spike { lambda, weight })
        .collect();
    Spectrum::from_parts(smooth, &spikes)
}
