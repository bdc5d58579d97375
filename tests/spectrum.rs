//! The composite spectral algebra (paper §3, Eqs. 6–7).

use gemfire::spectral::spectrum::{Smooth, Spectrum, SpectrumError, Spike};

fn spike(lambda: f32, weight: f32) -> Spike {
    Spike { lambda, weight }
}

#[test]
fn smooth_times_spike_is_eq7_on_a_linear_function() {
    // S(λ) = 0.002 λ − 0.5 is reproduced exactly by linear interpolation, so Eq. 7 gives
    // w · S(l) at any l, including between grid samples.
    let s = Spectrum::from_smooth(Smooth::from_fn(|l| 0.002 * l - 0.5));
    for (l, w) in [(487.3f32, 2.0f32), (589.3, 0.5), (652.9, 3.0)] {
        let p = s.mul(&Spectrum::monochromatic(l, w).unwrap());
        assert_eq!(p.spikes().len(), 1);
        assert!(p.smooth.is_zero(), "smooth × spike has no smooth part");
        let expect = w * (0.002 * l - 0.5);
        assert!((p.spikes()[0].weight - expect).abs() < 1e-5 * expect);
        assert_eq!(p.spikes()[0].lambda, l);
    }
}

#[test]
fn smooth_times_spike_interpolates_a_curved_function_between_samples() {
    // S(λ) = (λ/500)²: Eq. 7 uses the chord between the samples bracketing l, not S(l).
    let f = |l: f32| (l / 500.0).powi(2);
    let s = Spectrum::from_smooth(Smooth::from_fn(f));
    let l = 512.5f32; // midway between 510 and 515
    let p = s.mul(&Spectrum::monochromatic(l, 1.0).unwrap());
    let chord = 0.5 * (f(510.0) + f(515.0));
    assert!((p.spikes()[0].weight - chord).abs() < 1e-6);
    assert!(
        (p.spikes()[0].weight - f(l)).abs() > 1e-6,
        "chord differs from the curve"
    );
    // On a grid sample the value is exact.
    let p = s.mul(&Spectrum::monochromatic(600.0, 1.0).unwrap());
    assert!((p.spikes()[0].weight - f(600.0)).abs() < 1e-6);
}

#[test]
fn smooth_times_smooth_is_pointwise() {
    let a = Smooth::from_fn(|l| l / 100.0);
    let b = Smooth::from_fn(|l| 1000.0 / l);
    let p = Spectrum::from_smooth(a).mul(&Spectrum::from_smooth(b));
    for v in p.smooth.0 {
        assert!((v - 10.0).abs() < 1e-4);
    }
}

#[test]
fn spike_times_spike_survives_only_at_the_same_wavelength() {
    let a = Spectrum::from_parts(Smooth::ZERO, &[spike(500.0, 2.0), spike(600.0, 3.0)]).unwrap();
    let b = Spectrum::from_parts(Smooth::ZERO, &[spike(600.0, 5.0), spike(650.0, 7.0)]).unwrap();
    let p = a.mul(&b);
    assert_eq!(p.spikes(), &[spike(600.0, 15.0)]);
}

#[test]
fn sums_keep_spikes_apart() {
    let a = Spectrum::from_parts(Smooth::constant(1.0), &[spike(500.0, 2.0)]).unwrap();
    let b = Spectrum::from_parts(
        Smooth::constant(2.0),
        &[spike(500.5, 1.0), spike(500.0, 1.0)],
    )
    .unwrap();
    let s = a.add(&b);
    assert_eq!(s.spikes(), &[spike(500.0, 3.0), spike(500.5, 1.0)]);
    assert!(s.smooth.0.iter().all(|&v| v == 3.0));
    // Scaling scales both parts.
    let k = s.scale(0.5);
    assert_eq!(k.spikes()[1].weight, 0.5);
    assert_eq!(k.smooth.0[10], 1.5);
}

#[test]
fn evaluation_interpolates_and_is_zero_outside() {
    let s = Smooth::from_fn(|l| l);
    assert!((s.eval(401.25) - 401.25).abs() < 1e-3);
    assert_eq!(s.eval(359.0), 0.0);
    assert_eq!(s.eval(831.0), 0.0);
    assert!((s.eval(830.0) - 830.0).abs() < 1e-3);
}

#[test]
fn bad_spectral_input_is_a_typed_error() {
    assert_eq!(
        Spectrum::monochromatic(300.0, 1.0),
        Err(SpectrumError::SpikeOutOfRange(300.0))
    );
    assert_eq!(
        Spectrum::monochromatic(900.0, 1.0),
        Err(SpectrumError::SpikeOutOfRange(900.0))
    );
    assert!(matches!(
        Spectrum::monochromatic(500.0, -1.0),
        Err(SpectrumError::BadValue { what: "weight", .. })
    ));
    assert!(matches!(
        Spectrum::monochromatic(500.0, f32::NAN),
        Err(SpectrumError::BadValue { what: "weight", .. })
    ));
    assert!(matches!(
        Spectrum::from_table(&[(400.0, 1.0), (500.0, 1.0), (500.0, 2.0)]),
        Err(SpectrumError::NonIncreasing { index: 2, .. })
    ));
    assert!(matches!(
        Spectrum::from_table(&[(400.0, 1.0), (390.0, 1.0)]),
        Err(SpectrumError::NonIncreasing { index: 1, .. })
    ));
    assert!(matches!(
        Spectrum::from_table(&[(400.0, 1.0), (500.0, -0.1)]),
        Err(SpectrumError::BadValue { what: "value", .. })
    ));
    let msg = Spectrum::monochromatic(300.0, 1.0).unwrap_err().to_string();
    assert!(msg.contains("300") && msg.contains("360"), "{msg}");
}
