//! The animation systems put entities where the sequence says at every frame.

use glam::{Quat, Vec3};

use gemfire::scene::animation::run_systems;
use gemfire::scene::components::{Camera, Name, Transform};

use crate::util::scene;

fn seq(gem_anim: &str, camera_anim: &str) -> String {
    format!(
        r#"(
    name: "anim",
    frames: 10,
    camera: (position: (0, 0, 5), animation: [{camera_anim}]),
    gems: [(name: "g", shape: Cube(), material: Diffuse(albedo: Constant(0.5)),
            transform: (translation: (1, 0, 0), rotation_deg: (0, 0, 0)),
            animation: [{gem_anim}])],
)"#
    )
}

fn gem_at(s: &mut gemfire::scene::resolve::Scene, frame: f32) -> Transform {
    run_systems(&mut s.world, frame);
    let mut q = s.world.query::<(&Name, &Transform)>();
    *q.iter().find(|(n, _)| n.0 == "g").unwrap().1
}

fn camera_at(s: &mut gemfire::scene::resolve::Scene, frame: f32) -> Camera {
    run_systems(&mut s.world, frame);
    *s.world.query::<&Camera>().iter().next().unwrap()
}

fn angle_about_y(q: Quat) -> f32 {
    let v = q * Vec3::Z;
    v.x.atan2(v.z).to_degrees()
}

#[test]
fn the_turntable_puts_the_gem_at_start_plus_k_steps() {
    let mut s = scene(&seq("Turntable(start_deg: 10, degrees_per_frame: 7.5)", ""));
    for k in [0u32, 1, 4, 9] {
        let t = gem_at(&mut s, k as f32);
        let want = 10.0 + 7.5 * k as f32;
        assert!((angle_about_y(t.rotation) - want).abs() < 1e-3, "frame {k}");
        assert_eq!(t.translation, Vec3::new(1.0, 0.0, 0.0), "it turns in place");
    }
    // frames_per_revolution, and the default of one turn over the sequence (10 frames).
    let mut s = scene(&seq("Turntable(frames_per_revolution: 36)", ""));
    assert!((angle_about_y(gem_at(&mut s, 3.0).rotation) - 30.0).abs() < 1e-3);
    let mut s = scene(&seq("Turntable()", ""));
    assert!((angle_about_y(gem_at(&mut s, 2.0).rotation) - 72.0).abs() < 1e-3);
}

#[test]
fn keyframes_interpolate_linearly_or_smoothly_and_hold_outside() {
    let keys = "keys: [(frame: 2, translation: (0, 0, 0), scale: 1), (frame: 6, translation: (4, 8, 0), scale: 3)]";
    let mut s = scene(&seq(&format!("Keyframes({keys})"), ""));
    let t = gem_at(&mut s, 3.0);
    assert!((t.translation - Vec3::new(1.0, 2.0, 0.0)).length() < 1e-5);
    assert!((t.scale - 1.5).abs() < 1e-6);
    assert_eq!(
        gem_at(&mut s, 0.0).translation,
        Vec3::ZERO,
        "held before the first key"
    );
    assert_eq!(
        gem_at(&mut s, 9.0).translation,
        Vec3::new(4.0, 8.0, 0.0),
        "held after the last"
    );

    let mut s = scene(&seq(
        &format!("Keyframes(interpolation: Smooth, {keys})"),
        "",
    ));
    // Smooth-step at a quarter of the way: 3t² − 2t³ = 0.15625.
    let t = gem_at(&mut s, 3.0);
    assert!((t.translation.x - 4.0 * 0.15625).abs() < 1e-5);
    // Half way is half way either way.
    assert!((gem_at(&mut s, 4.0).translation.x - 2.0).abs() < 1e-5);

    // Rotation keys slerp; a turntable composes after the keyed rotation.
    let mut s = scene(&seq(
        "Keyframes(keys: [(frame: 0, rotation_deg: (0, 0, 0)), (frame: 4, rotation_deg: (0, 80, 0))]), Turntable(degrees_per_frame: 0)",
        "",
    ));
    assert!((angle_about_y(gem_at(&mut s, 1.0).rotation) - 20.0).abs() < 1e-3);
}

#[test]
fn the_orbit_camera_circles_its_target() {
    let mut s = scene(&seq(
        "",
        "Orbit(target: (0, 1, 0), radius: 3, height: 2, start_deg: 90, degrees_per_frame: 45)",
    ));
    let c = camera_at(&mut s, 0.0);
    assert!(
        (c.position - Vec3::new(3.0, 3.0, 0.0)).length() < 1e-5,
        "{:?}",
        c.position
    );
    assert_eq!(c.target, Vec3::new(0.0, 1.0, 0.0));
    // Two frames later the azimuth is 180°: the −z side.
    let c = camera_at(&mut s, 2.0);
    assert!(
        (c.position - Vec3::new(0.0, 3.0, -3.0)).length() < 1e-5,
        "{:?}",
        c.position
    );
    // The camera can also be keyed.
    let mut s = scene(&seq(
        "",
        "Keyframes(keys: [(frame: 0, translation: (0, 0, 5), target: (0, 0, 0)), (frame: 10, translation: (0, 0, 15), target: (0, 1, 0))])",
    ));
    let c = camera_at(&mut s, 5.0);
    assert!((c.position.z - 10.0).abs() < 1e-5 && (c.target.y - 0.5).abs() < 1e-6);
}

#[test]
fn frames_can_be_posed_in_any_order() {
    let mut s = scene(&seq("Turntable(degrees_per_frame: 13)", ""));
    let a = gem_at(&mut s, 7.0);
    gem_at(&mut s, 2.0);
    assert_eq!(gem_at(&mut s, 7.0), a);
}
