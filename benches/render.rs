//! Tracer cost: ray–BVH closest hit on the brilliant, and one 160×90 frame of the default
//! turntable as a regular tracer (constant index, no splitting) and with N = 9 and 27
//! wavelengths per split.

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};
use glam::Vec3;

use gemfire::render::render_one;
use gemfire::scene::animation::run_systems;
use gemfire::scene::resolve::{resolve, Scene};
use gemfire::scene::sequence::{parse, IndexSpec, MaterialSpec, DEFAULT_SEQUENCE};
use gemfire::trace::frame_scene::extract;

/// The default turntable at 160×90 with `wavelengths` per split; `None` replaces the
/// diamond's Sellmeier law by its constant n_D (a regular, non-dispersive tracer).
pub fn turntable(wavelengths: Option<u32>) -> Scene {
    let mut spec = parse(DEFAULT_SEQUENCE, "turntable").unwrap();
    spec.output.resolution = (160, 90);
    match wavelengths {
        Some(n) => spec.tracer.wavelengths = n,
        None => {
            spec.tracer.wavelengths = 1;
            spec.gems[0].material = MaterialSpec::Dielectric {
                index: IndexSpec::Constant(2.417),
                absorption: None,
            };
        }
    }
    resolve(spec, "turntable", std::path::Path::new(".")).unwrap()
}

fn bvh(c: &mut Criterion) {
    let mut s = turntable(Some(9));
    run_systems(&mut s.world, 0.0);
    let fs = extract(&s.world, &s.background, 16.0 / 9.0);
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

fn frames(c: &mut Criterion) {
    let mut g = c.benchmark_group("turntable frame 160x90");
    g.sample_size(10);
    for (label, n) in [
        ("N=1 constant index", None),
        ("N=9", Some(9)),
        ("N=27", Some(27)),
    ] {
        let mut s = turntable(n);
        g.bench_function(label, |b| {
            b.iter(|| {
                black_box(
                    render_one(&mut s, 0, gemfire::render::Hooks::none())
                        .unwrap()
                        .1
                        .counters
                        .rays,
                )
            })
        });
    }
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(5));
    targets = bvh, frames
}
criterion_main!(benches);
