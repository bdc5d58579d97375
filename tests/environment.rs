//! Studio light: environment maps seen directly (the direction → texel convention and the
//! RGB → spectrum round trip), a white furnace, a Lambertian plane under a uniform sky, the
//! built-in studio, and bad input refused by `gemfire check` with the field named.

use std::path::Path;
use std::process::Command;

use gemfire::scene::environment::basis;
use gemfire::spectral::colour::{xyz_smooth, xyz_to_linear_srgb};
use glam::Vec3;

use crate::util::{render, tempdir};

/// Writes a `w` × `h` RGB EXR whose texel (x, y) is `f(x, y)`.
fn write_map(path: &Path, w: usize, h: usize, f: impl Fn(usize, usize) -> Vec3 + Sync) {
    exr::prelude::write_rgb_file(path, w, h, |x, y| {
        let c = f(x, y);
        (c.x, c.y, c.z)
    })
    .unwrap();
}

/// |got − want| ≤ 1 % of each channel (plus a hair of the brightest, for zero channels).
#[track_caller]
fn assert_rgb(got: Vec3, want: Vec3, what: &str) {
    let tol = want.abs() * 0.01 + Vec3::splat(1e-4 * want.max_element().max(1e-3));
    assert!(
        (got - want).abs().cmple(tol).all(),
        "{what}: {got} vs {want}"
    );
}

fn rgb(p: [f32; 4]) -> Vec3 {
    Vec3::new(p[0], p[1], p[2])
}

/// A sequence with `environment` and `gems`, camera at `position` looking at `target`.
fn seq(environment: &str, position: Vec3, target: Vec3, up: Vec3, fov: f32, extra: &str) -> String {
    format!(
        r#"(
    name: "env",
    output: (resolution: (16, 16)),
    tracer: (spp: 16, wavelengths: 9, shadow_samples: 16, min_throughput: 0.0),
    camera: (position: ({}, {}, {}), target: ({}, {}, {}), up: ({}, {}, {}), fov_deg: {fov}),
    environment: {environment},
    {extra}
)"#,
        position.x, position.y, position.z, target.x, target.y, target.z, up.x, up.y, up.z
    )
}

/// The test map: 9 × 5 texels (odd, so the centre column and row have a texel centre on
/// −z), each a distinct colour; the top row (around +y) is one colour.
fn texel(x: usize, y: usize) -> Vec3 {
    if y == 0 {
        Vec3::new(0.2, 0.5, 0.9)
    } else {
        Vec3::new(
            0.1 + 0.1 * x as f32,
            0.05 + 0.2 * y as f32,
            0.85 - 0.09 * x as f32,
        )
    }
}

#[test]
fn a_camera_sees_the_texels_of_the_convention() {
    let dir = tempdir();
    let map = dir.path().join("map.exr");
    write_map(&map, 9, 5, texel);
    let file = |rot: f32| {
        format!(
            "File(path: {:?}, strength: 1.0, rotation_deg: {rot})",
            map.display()
        )
    };
    // (view direction, up, rotation, expected texel): u = ½ + atan2(x, −z)/2π,
    // v = acos(y)/π, nearest texel (⌊9u⌋, ⌊5v⌋).
    let cases = [
        (Vec3::NEG_Z, Vec3::Y, 0.0, (4, 2)),
        (Vec3::X, Vec3::Y, 0.0, (6, 2)),     // u = 3/4 → 6.75
        (Vec3::NEG_X, Vec3::Y, 0.0, (2, 2)), // u = 1/4 → 2.25
        (Vec3::Y, Vec3::NEG_Z, 0.0, (0, 0)),
        (Vec3::new(0.0, -0.95, -0.3122), Vec3::Y, 0.0, (4, 4)),
        // Turned by +90° about +y, the map's −z centre moves to −x.
        (Vec3::NEG_X, Vec3::Y, 90.0, (4, 2)),
    ];
    for (d, up, rot, (x, y)) in cases {
        let (film, _) = render(&seq(&file(rot), Vec3::ZERO, d, up, 2.0, ""), 0);
        for p in &film.rgba {
            assert_rgb(
                rgb(*p),
                texel(x, y),
                &format!("looking along {d} (rot {rot})"),
            );
        }
    }
}

#[test]
fn every_texel_round_trips_through_its_spectrum() {
    let b = basis();
    let mut colours = vec![
        Vec3::new(1.0, 0.0, 0.0),
        Vec3::new(0.0, 1.0, 0.0),
        Vec3::new(0.0, 0.0, 1.0),
        Vec3::new(1.0, 1.0, 0.0),
        Vec3::new(0.0, 1.0, 1.0),
        Vec3::new(1.0, 0.0, 1.0),
        Vec3::new(0.3, 0.02, 0.9),
        Vec3::new(2500.0, 40.0, 7.0),
    ];
    colours.extend([0.0, 0.001, 0.18, 0.5, 1.0, 64.0].map(Vec3::splat));
    colours.extend((0..45).map(|k| texel(k % 9, k / 9)));
    for c in colours {
        let s = b.spectrum(c);
        assert!(s.0.iter().all(|&v| v >= 0.0), "{c}: negative spectrum");
        assert_rgb(xyz_to_linear_srgb(xyz_smooth(&s)), c, "round trip");
    }
    for s in &b.spectra {
        // Smooth: no step between neighbouring 5 nm samples above 25 % of the peak (a Gaussian
        // of σ = 16 nm steps by at most 5/σ · e^(−½) ≈ 19 %).
        let steps =
            s.0.windows(2)
                .map(|w| (w[1] - w[0]).abs())
                .fold(0.0, f32::max);
        assert!(steps < 0.25 * s.max(), "basis is not smooth: step {steps}");
    }
}

#[test]
fn a_white_furnace_renders_the_environment_radiance() {
    let dir = tempdir();
    let map = dir.path().join("sky.exr");
    let l = Vec3::new(0.3, 0.6, 0.9);
    write_map(&map, 8, 4, |_, _| l);
    let env = format!("File(path: {:?})", map.display());
    let (film, _) = render(
        &seq(
            &env,
            Vec3::new(1.0, 2.0, 3.0),
            Vec3::ZERO,
            Vec3::Y,
            120.0,
            "",
        ),
        0,
    );
    for p in &film.rgba {
        assert_rgb(rgb(*p), l, "furnace");
    }
}

#[test]
fn a_lambertian_plane_under_a_uniform_sky_has_radiance_albedo_times_sky() {
    let dir = tempdir();
    let map = dir.path().join("sky.exr");
    let l = Vec3::new(0.4, 0.8, 1.2);
    write_map(&map, 16, 8, |_, _| l);
    // A large thin slab facing +z; the camera looks down at its top face, which sees the
    // whole upper hemisphere (shadow rays below it are culled by cos θ ≤ 0).
    let env = format!(
        "File(path: {:?}, strength: 2.0, rotation_deg: 33.0)",
        map.display()
    );
    let gems = r#"gems: [(shape: Slab(width: 100, height: 100, depth: 0.1),
                        material: Diffuse(albedo: Constant(0.5)))],"#;
    let (film, rec) = render(
        &seq(
            &env,
            Vec3::new(0.0, 0.0, 5.0),
            Vec3::ZERO,
            Vec3::Y,
            10.0,
            gems,
        ),
        0,
    );
    assert!(rec.counters.shadow_rays > 0);
    let want = 0.5 * 2.0 * l;
    let mean = film.rgba.iter().map(|p| rgb(*p)).sum::<Vec3>() / film.rgba.len() as f32;
    assert_rgb(mean, want, "mean over the plane");
    // Each pixel averages 256 samples of an estimator with a relative deviation of about 1.3.
    for p in &film.rgba {
        let g = rgb(*p);
        assert!(
            (g - want).abs().cmple(0.3 * want).all(),
            "pixel {g} vs {want}"
        );
    }
}

#[test]
fn the_builtin_studio_lights_a_plane_and_renders_the_same_twice() {
    let gems = r#"gems: [(shape: Slab(width: 4, height: 4, depth: 0.1),
                        material: Diffuse(albedo: Constant(0.8)),
                        transform: (rotation_deg: (-90, 0, 0)))],"#;
    let s = seq(
        r#"Builtin(name: "studio", strength: 1.0, rotation_deg: 0.0)"#,
        Vec3::new(0.0, 3.0, 3.0),
        Vec3::ZERO,
        Vec3::Y,
        60.0,
        gems,
    );
    let (a, _) = render(&s, 0);
    let (b, _) = render(&s, 0);
    assert_eq!(a.rgba, b.rgba);
    assert!(a
        .rgba
        .iter()
        .all(|p| p.iter().all(|v| v.is_finite() && *v >= 0.0)));
    // The top face (normal +y after the turn) faces the key light: brighter than the map's
    // darkest grey, and not coloured (the studio is neutral).
    let centre = rgb(a.rgba[8 * 16 + 8]);
    assert!(centre.y > 0.2, "{centre}");
    assert!((centre - Vec3::splat(centre.y)).abs().max_element() < 0.1 * centre.y);
}

#[test]
fn a_dispersive_gem_under_the_studio_splits_and_shows_colour() {
    let gems = r#"gems: [(shape: Brilliant(), material: Dielectric(index: Preset("diamond")))],"#;
    let s = seq(
        r#"Builtin(name: "studio")"#,
        Vec3::new(0.0, 2.6, 1.75),
        Vec3::new(0.0, -0.05, 0.0),
        Vec3::Y,
        22.0,
        gems,
    );
    let (film, rec) = render(&s, 0);
    assert!(rec.counters.splits > 0 && rec.counters.mono_rays > 0);
    assert!(film.rgba.iter().all(|p| p.iter().all(|v| v.is_finite())));
    // The studio is neutral grey, so any colour is fire.
    let coloured = film
        .rgba
        .iter()
        .filter(|p| {
            let c = rgb(**p);
            c.max_element() > 0.05 && c.max_element() > 1.3 * c.min_element()
        })
        .count();
    assert!(coloured > 0, "no fire");
}

/// Runs `gemfire check` on `ron` written into `dir`: (exit code, stderr).
fn check(dir: &Path, ron: &str) -> (i32, String) {
    std::fs::write(dir.join("seq.ron"), ron).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_gemfire"))
        .args(["check", "seq.ron"])
        .current_dir(dir)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn bad_environments_exit_2_naming_the_field() {
    let dir = tempdir();
    let d = dir.path();
    std::fs::write(d.join("text.exr"), "not an EXR file\n").unwrap();
    assert!(Command::new("mkfifo")
        .arg(d.join("fifo.exr"))
        .status()
        .unwrap()
        .success());
    std::fs::create_dir(d.join("dir.exr")).unwrap();
    write_map(&d.join("ok.exr"), 4, 2, |_, _| Vec3::ONE);
    // One texel wider than the limit: refused from the header, before decoding.
    write_map(&d.join("wide.exr"), 16385, 1, |_, _| Vec3::ONE);
    write_map(&d.join("nan.exr"), 4, 2, |x, _| {
        Vec3::splat(if x == 1 { f32::NAN } else { 1.0 })
    });
    let with = |env: &str, tracer: &str| {
        format!(
            "(name: \"bad\", tracer: ({tracer}), camera: (position: (0, 0, 3)), environment: {env})"
        )
    };
    let cases = [
        (with(r#"File(path: "missing.exr")"#, ""), "environment.path"),
        (with(r#"File(path: "text.exr")"#, ""), "environment.path"),
        (with(r#"File(path: "fifo.exr")"#, ""), "environment.path"),
        (with(r#"File(path: "dir.exr")"#, ""), "environment.path"),
        (with(r#"File(path: "nan.exr")"#, ""), "environment.path"),
        (with(r#"File(path: "wide.exr")"#, ""), "16385x1"),
        (with(r#"Builtin(name: "garage")"#, ""), "environment.name"),
        (
            with(r#"File(path: "ok.exr", strength: -1.0)"#, ""),
            "environment.strength",
        ),
        (
            with(r#"File(path: "ok.exr", strength: NaN)"#, ""),
            "environment.strength",
        ),
        (
            with(r#"Builtin(name: "studio", strength: 1e30)"#, ""),
            "environment.strength",
        ),
        (
            with(r#"Builtin(name: "studio", rotation_deg: inf)"#, ""),
            "environment.rotation_deg",
        ),
        (
            with(
                r#"Builtin(name: "studio")"#,
                "background: (spectrum: D65, strength: Radiance(1.0))",
            ),
            "environment",
        ),
        (with(r#"Builtin(nam: "studio")"#, ""), "seq.ron:1:"),
    ];
    for (ron, field) in cases {
        let (code, err) = check(d, &ron);
        assert_eq!(code, 2, "{ron}: {err}");
        assert!(err.contains(field), "{ron}: {err} should name {field}");
    }
    // And a good one passes.
    let (code, err) = check(d, &with(r#"File(path: "ok.exr", rotation_deg: 45)"#, ""));
    assert_eq!(code, 0, "{err}");
}

/// Writes the largest map allowed, 16384 × 8192, of one half-float colour, ZIP-compressed
/// in blocks of 16 lines: under a megabyte of file for 1.3e8 texels.
fn largest_map(path: &Path) {
    use exr::prelude::*;
    let c = (
        f16::from_f32(0.5),
        f16::from_f32(0.25),
        f16::from_f32(0.125),
    );
    let channels = SpecificChannels::rgb(move |_p: Vec2<usize>| c);
    let layer = Layer::new(
        (16384, 8192),
        LayerAttributes::default(),
        Encoding::SMALL_LOSSLESS,
        channels,
    );
    Image::from_layer(layer).write().to_file(path).unwrap();
}

#[test]
fn the_largest_map_stops_within_a_second_of_a_signal_and_is_held_once() {
    let d = tempdir();
    let map = d.path().join("big.exr");
    largest_map(&map);
    let file = d.path().join("env.ron");
    std::fs::write(
        &file,
        r#"(name: "env", output: (resolution: (8, 8)), tracer: (spp: 1),
            camera: (position: (0.0, 0.0, 3.0)),
            environment: File(path: "big.exr"))"#,
    )
    .unwrap();
    let out = d.path().join("out");
    for (command, signal, code) in [("render", "-TERM", 143), ("check", "-INT", 130)] {
        let mut child = Command::new(env!("CARGO_BIN_EXE_gemfire"))
            .args([command, file.to_str().unwrap()])
            .args(
                ["--out", out.to_str().unwrap()]
                    .iter()
                    .take(if command == "render" { 2 } else { 0 }),
            )
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        // Into the decode (3 s of it on the project's machine; a signal used to wait for
        // the end of the decode, up to 7 s on a loaded machine).
        std::thread::sleep(std::time::Duration::from_millis(400));
        assert!(child.try_wait().unwrap().is_none(), "still loading");
        let (status, waited) = crate::util::signal(&mut child, signal);
        assert_eq!(status.code(), Some(code), "{signal}");
        assert!(
            waited < std::time::Duration::from_millis(1500),
            "{signal}: stopped {waited:?} after the signal"
        );
    }
    the_largest_map_is_held_once(&d);
}

/// The largest map is held once (checked in the test above, after the signals: one map and
/// one process of 2 GB at a time).
fn the_largest_map_is_held_once(d: &tempfile::TempDir) {
    // 16384 × 8192 texels of 12 bytes are 1.6 GB and the column CDF (f32) 0.5 GB: a check
    // of such a map peaked at 3.7 GB when the texels were copied once more; it must now
    // stay near the one copy. The kernel's high-water mark of the process is read until it
    // exits.
    let file = d.path().join("env.ron");
    let mut child = Command::new(env!("CARGO_BIN_EXE_gemfire"))
        .args(["check", file.to_str().unwrap()])
        .stdout(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let status_path = format!("/proc/{}/status", child.id());
    let mut peak_kb = 0u64;
    while child.try_wait().unwrap().is_none() {
        if let Ok(s) = std::fs::read_to_string(&status_path) {
            if let Some(v) = s
                .lines()
                .find_map(|l| l.strip_prefix("VmHWM:"))
                .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
            {
                peak_kb = peak_kb.max(v);
            }
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    assert!(child.wait().unwrap().success());
    assert!(peak_kb > 0, "the high-water mark was read");
    assert!(
        peak_kb < 2_600_000,
        "peak {:.2} GB for one copy of 2.1 GB",
        peak_kb as f64 / 1e6
    );
}
