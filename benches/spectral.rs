//! Spectral core: composite products, conversion to XYZ, Sellmeier evaluation.

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};

use gemfire::spectral::colour::{xyz, xyz_smooth};
use gemfire::spectral::dispersion::preset;
use gemfire::spectral::illuminant;
use gemfire::spectral::spectrum::{Smooth, Spectrum};

fn spectral(c: &mut Criterion) {
    let d65 = illuminant::d65();
    let absorb = Spectrum::from_smooth(Smooth::from_fn(|l| (-(l - 550.0).powi(2) / 5e3).exp()));
    let spike = Spectrum::monochromatic(589.3, 1.0).unwrap();
    let f11 = illuminant::f11();
    c.bench_function("spectrum smooth x smooth", |b| {
        b.iter(|| black_box(&d65).mul(black_box(&absorb)))
    });
    c.bench_function("spectrum smooth x spike", |b| {
        b.iter(|| black_box(&d65).mul(black_box(&spike)))
    });
    c.bench_function("Smooth::mul (in-tracer throughput)", |b| {
        b.iter(|| black_box(&d65.smooth).mul(black_box(&absorb.smooth)))
    });
    c.bench_function("xyz of smooth", |b| {
        b.iter(|| xyz_smooth(black_box(&d65.smooth)))
    });
    c.bench_function("xyz of F11 (smooth + 4 spikes)", |b| {
        b.iter(|| xyz(black_box(&f11)))
    });
    let diamond = &preset("diamond").unwrap().model;
    c.bench_function("sellmeier n(lambda) diamond", |b| {
        b.iter(|| diamond.n(black_box(587.6)))
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2));
    targets = spectral
}
criterion_main!(benches);
