//! Caustics by photon mapping: energy through a slab, the lateral shift of an oblique
//! slab, a sodium beam's two lines through a prism, the prism's spectrum on a wall at the
//! analytic deviations, and bit-identical photon maps whatever the thread count.

use gemfire::scene::animation::run_systems;
use gemfire::trace::caustics::{build, PhotonMap, PhotonStats};
use gemfire::trace::frame_scene::{extract, FrameScene};
use gemfire::trace::tracer::NEVER;

use crate::util::scene;

/// The frame scene of frame 0 of `ron`.
fn frame_scene(ron: &str) -> (FrameScene, gemfire::scene::sequence::TracerSettings) {
    let mut s = scene(ron);
    run_systems(&mut s.world, 0.0);
    let fs = extract(&s.world, &s.background, 1.0).with_environment(s.environment.clone());
    (fs, s.spec.tracer.clone())
}

/// The photon map of frame 0 of `ron`.
fn photons(ron: &str) -> (PhotonMap, PhotonStats) {
    let (fs, t) = frame_scene(ron);
    let c = t.caustics.expect("caustics on");
    build(&fs, &t, &c, &NEVER, &|_, _| {}).unwrap()
}

/// A collimated beam of power 1 straight down through a slab onto a white floor at y = −1.
fn slab_scene(index: &str, slab_rotation_z: f32, photons: u32) -> String {
    format!(
        "(name: \"slab\", output: (resolution: (8, 8)),
          tracer: (spp: 1, max_depth: 30, caustics: Some(photons: {photons}, radius: 0.02, passes: 1)),
          camera: (position: (0, 3, 3), target: (0, -1, 0)),
          lights: [(shape: Rect(width: 0.04, height: 0.04), cone_deg: 0,
                    emission: (spectrum: E, strength: Power(1.0)),
                    transform: (translation: (0, 2, 0)), target: (0, 0, 0))],
          gems: [
            (shape: Slab(width: 2, height: 0.4, depth: 2), material: Dielectric(index: {index}),
             transform: (rotation_deg: (0, 0, {slab_rotation_z}))),
            (shape: Slab(width: 20, height: 0.1, depth: 20), material: Diffuse(albedo: Constant(1.0)),
             transform: (translation: (0, -1.05, 0))),
          ])"
    )
}

#[test]
fn caustic_energy_through_a_slab_is_the_two_interface_transmittance() {
    let (map, st) = photons(&slab_scene("Constant(1.5)", 0.0, 200_000));
    let y: f64 = map.photons().iter().map(|p| p.xyz.y as f64).sum();
    let r = (0.5f64 / 2.5).powi(2);
    // (1 − R)² Σ R^{2k} = (1 − R)/(1 + R).
    let t = (1.0 - r) / (1.0 + r);
    assert!(st.stored > 150_000, "{st:?}");
    assert!((y - t).abs() < 0.01 * t, "deposited {y}, expected {t}");
}
