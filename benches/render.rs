//! Tracer cost: ray–BVH closest hit on the brilliant, one 160×90 frame of the default
//! turntable as a regular tracer (constant index, no splitting) and with N = 9 and 27
//! wavelengths per split, and the equal-noise efficiency of splitting on a backlit brilliant
//! (`benches/backlit.ron`): efficiency = 1 / (seconds × noise variance), the variance being
//! the mean over pixels and channels of (a − b)² / 2 for two renders with different seeds,
//! computed in the setup and printed; criterion times the render.

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};
use glam::Vec3;

use gemfire::render::render_one;
use gemfire::scene::resolve::{resolve, Scene};
use gemfire::scene::sequence::{parse, DEFAULT_SEQUENCE};

/// The default turntable at 160×90 with `wavelengths` per split; `None` replaces the
/// diamond's Sellmeier law by its constant n_D (a regular, non-dispersive tracer).
pub fn turntable(wavelengths: Option<u32>) -> Scene {
    let mut spec = parse(DEFAULT_SEQUENCE, "turntable").unwrap();
    spec.output.resolution = (160, 90);
    match wavelengths {
        Some(n) => spec.tracer.wavelengths = n,
        None => {
            spec.tracer.wavelengths = 1;
            spec.tracer.dispersion = false;
        }
    }
    resolve(spec, "turntable", std::path::Path::new(".")).unwrap()
}

fn bvh(c: &mut Criterion) {
    let mut s = turntable(Some(9));
    let fs = s.frame_scene(0, &gemfire::cancel::NEVER).unwrap();
    // Rays from the camera toward points spread over the stone.
    let o = fs.camera.origin;
    let dirs: Vec<Vec3> = (0..1024)
        .map(|i| {
            let a = i as f32 * 2.399_963;
            let r = 0.45 * ((i as f32 + 0.5) / 1024.0).sqrt();
            (Vec3::new(r * a.cos(), 0.0, r * a.sin()) - o).normalize()
        })
        .collect();
    let mut i = 0;
    c.bench_function("ray-BVH closest hit, brilliant (1 ray)", |b| {
        b.iter(|| {
            i = (i + 1) & 1023;
            black_box(fs.intersect(o, dirs[i]))
        })
    });
    // A ray inside the stone finds its exit facet from the convex hull's planes.
    let gem = (0..fs.surfaces.len() as u32)
        .find(|&s| fs.hull(s).is_some())
        .unwrap();
    let hull = fs.hull(gem).unwrap();
    let inner = Vec3::new(0.0, 0.05, 0.0);
    c.bench_function("hull exit from inside the brilliant (1 ray)", |b| {
        b.iter(|| {
            i = (i + 1) & 1023;
            black_box(hull.exit(inner, dirs[i]))
        })
    });
    c.bench_function(
        "ray-BVH closest hit from inside the brilliant (1 ray)",
        |b| {
            b.iter(|| {
                i = (i + 1) & 1023;
                black_box(fs.intersect(inner, dirs[i]))
            })
        },
    );
}

/// Benchmarks rendering frame 0 of `s` under `label`.
fn bench_frame(
    g: &mut criterion::BenchmarkGroup<criterion::measurement::WallTime>,
    label: &str,
    s: &mut Scene,
) {
    g.bench_function(label, |b| {
        b.iter(|| {
            black_box(
                render_one(s, 0, gemfire::render::Hooks::none())
                    .unwrap()
                    .1
                    .counters
                    .rays,
            )
        })
    });
}

fn frames(c: &mut Criterion) {
    let mut g = c.benchmark_group("turntable frame 160x90");
    g.sample_size(10);
    for (label, n) in [
        ("N=1 constant index", None),
        ("N=9", Some(9)),
        ("N=27", Some(27)),
    ] {
        let mut s = turntable(n);
        bench_frame(&mut g, label, &mut s);
    }
    g.finish();
}

/// The backlit brilliant with or without dispersion, with `seed`.
fn backlit(dispersion: bool, seed: u64) -> Scene {
    let mut spec = parse(include_str!("backlit.ron"), "backlit").unwrap();
    spec.tracer.dispersion = dispersion;
    spec.tracer.seed = seed;
    resolve(spec, "backlit", std::path::Path::new(".")).unwrap()
}

/// Noise variance per pixel: mean of (a − b)² / 2 over the RGB of two independent renders.
fn noise_variance(dispersion: bool) -> f64 {
    let render = |seed| {
        render_one(
            &mut backlit(dispersion, seed),
            0,
            gemfire::render::Hooks::none(),
        )
        .unwrap()
        .0
    };
    let (a, b) = (render(0), render(1));
    let mut sum = 0.0f64;
    for (p, q) in a.rgba.iter().zip(&b.rgba) {
        for c in 0..3 {
            let d = (p[c] - q[c]) as f64;
            sum += d * d / 2.0;
        }
    }
    sum / (3 * a.rgba.len()) as f64
}

fn efficiency(c: &mut Criterion) {
    let mut g = c.benchmark_group("backlit brilliant 160x120 16spp");
    g.sample_size(10);
    for (label, dispersion) in [("constant index", false), ("N=9", true)] {
        let var = noise_variance(dispersion);
        let mut s = backlit(dispersion, 0);
        let t = std::time::Instant::now();
        render_one(&mut s, 0, gemfire::render::Hooks::none()).unwrap();
        let secs = t.elapsed().as_secs_f64();
        eprintln!(
            "backlit {label}: noise variance {var:.4e}, one render {secs:.3} s, \
             efficiency 1/(s·var) {:.4e}",
            1.0 / (secs * var)
        );
        bench_frame(&mut g, label, &mut s);
    }
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(5));
    targets = bvh, frames, efficiency
}
criterion_main!(benches);
