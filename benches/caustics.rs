//! Caustic photon passes: photons per second through the SF11 prism of
//! `sequences/prism-wall.ron` and the brilliant of `sequences/diamond-on-table.ron`, and
//! the photon count (and time) a uniformly lit caustic needs to reach a given noise.

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use glam::Vec3;

use gemfire::cancel::NEVER;
use gemfire::scene::resolve::resolve;
use gemfire::scene::sequence::{load, CausticSettings, TracerSettings};
use gemfire::trace::frame_scene::FrameScene;
use gemfire::trace::photon::build;

/// Frame 0 of a sequence file with `photons` photons in one pass.
fn frame(path: &str, photons: u32) -> (FrameScene, TracerSettings, CausticSettings) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(path);
    let spec = load(&path).unwrap();
    let mut s = resolve(spec, "bench", path.parent().unwrap()).unwrap();
    let fs = s.frame_scene(0, &NEVER).unwrap();
    let mut c = s.spec.tracer.caustics.unwrap();
    c.photons = photons;
    c.passes = 1;
    (fs, s.spec.tracer.clone(), c)
}

fn passes(c: &mut Criterion) {
    let mut g = c.benchmark_group("caustic pass");
    g.sample_size(10);
    for (name, path) in [
        ("prism-wall", "sequences/prism-wall.ron"),
        ("diamond-on-table", "sequences/diamond-on-table.ron"),
    ] {
        let n = 20_000;
        let (fs, t, k) = frame(path, n);
        g.throughput(Throughput::Elements(n as u64));
        g.bench_function(format!("{name}, {n} photons"), |b| {
            b.iter(|| black_box(build(&fs, &t, &k, &NEVER, &|_, _| {}).unwrap().1))
        });
    }
    g.finish();
}

/// The relative RMS noise of the caustic under a uniform beam through a slab (no
/// dispersion: every point of the footprint has the same true radiance), over 256 points,
/// at increasing photon counts; prints the first count below 5 % and its time.
fn noise(_: &mut Criterion) {
    let ron = "(name: \"slab\", tracer: (max_depth: 30, caustics: Some(photons: 1000, radius: 0.02, passes: 1)),
          camera: (position: (0, 3, 3), target: (0, -1, 0)),
          lights: [(shape: Rect(width: 0.5, height: 0.5), cone_deg: 0,
                    emission: (spectrum: E, strength: Power(1.0)),
                    transform: (translation: (0, 2, 0)), target: (0, 0, 0))],
          gems: [(shape: Slab(width: 2, height: 0.4, depth: 2), material: Dielectric(index: Preset(\"sf11\"))),
                 (shape: Slab(width: 20, height: 0.1, depth: 20), material: Diffuse(albedo: Constant(1.0)),
                  transform: (translation: (0, -1.05, 0)))])";
    let spec = gemfire::scene::sequence::parse(ron, "bench").unwrap();
    let mut s = resolve(spec, "bench", std::path::Path::new(".")).unwrap();
    let fs = s.frame_scene(0, &NEVER).unwrap();
    let t = s.spec.tracer.clone();
    let mut k = t.caustics.unwrap();
    for photons in [25_000u32, 50_000, 100_000, 200_000, 400_000, 800_000] {
        k.photons = photons;
        let start = Instant::now();
        let (map, _) = build(&fs, &t, &k, &NEVER, &|_, _| {}).unwrap();
        let secs = start.elapsed().as_secs_f64();
        let ys: Vec<f64> = (0..256)
            .map(|i| {
                let (x, z) = ((i % 16) as f32 / 16.0 - 0.47, (i / 16) as f32 / 16.0 - 0.47);
                map.radiance(Vec3::new(0.4 * x, -1.0, 0.4 * z), Vec3::Y).y as f64
            })
            .collect();
        let mean = ys.iter().sum::<f64>() / ys.len() as f64;
        let rms = (ys.iter().map(|y| (y - mean).powi(2)).sum::<f64>() / ys.len() as f64).sqrt();
        let rel = rms / mean;
        println!(
            "caustic noise: {photons} photons, radius 0.02: {:.2} % RMS in {secs:.3} s ({:.2} Mphotons/s)",
            100.0 * rel,
            photons as f64 / secs / 1e6
        );
        if rel < 0.05 {
            println!("caustic noise: below 5 % at {photons} photons, {secs:.3} s");
            break;
        }
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(5));
    targets = passes, noise
}
criterion_main!(benches);
