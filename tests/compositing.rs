//! What a compositor needs from a frame: depth (Z), an object id, the cost channels under
//! a `gemfire` layer, and an optional mapping of out-of-gamut spectral colours into gamut.

use glam::Vec3;

use crate::util::{gemfire, render, scene, tempdir, xy_of_rgb};

/// Two diffuse slabs facing a camera on +z, with background between and around them; the
/// light is behind the camera, out of view.
const TWO: &str = r#"(name: "two", output: (resolution: (40, 20)), tracer: (spp: 4),
    camera: (position: (0, 0, 5), target: (0, 0, 0), fov_deg: 10.0),
    lights: [(shape: Rect(width: 1, height: 1), emission: (spectrum: E, strength: Radiance(1.0)),
              transform: (translation: (0, 0, 9)), target: (0, 0, 0))],
    gems: [(shape: Slab(width: 0.25, height: 0.25, depth: 0.1), material: Diffuse(albedo: Constant(0.5)),
            transform: (translation: (-0.2, 0, 0))),
           (shape: Slab(width: 0.25, height: 0.25, depth: 0.1), material: Diffuse(albedo: Constant(0.5)),
            transform: (translation: (0.2, 0, 0)))])"#;

#[test]
fn z_is_the_camera_distance_and_id_tells_objects_from_background() {
    let (film, _) = render(TWO, 0);
    let s = scene(TWO);
    let fs = gemfire::trace::extract::extract(&s.world, &s.background, 2.0);
    let c = fs.camera;
    let (w, h) = (film.width, film.height);
    let (mut seen, mut checked) = ([0usize; 4], 0);
    for y in 0..h {
        for x in 0..w {
            let k = (y * w + x) as usize;
            let id = film.id[k];
            assert!(id.fract() == 0.0 && (0.0..=3.0).contains(&id), "id {id}");
            seen[id as usize] += 1;
            let z = film.depth[k];
            assert!(z.is_finite() && z >= 0.0);
            if film.rgba[k][3] == 0.0 {
                assert_eq!((z, id), (0.0, 0.0), "no hit: Z and id are 0");
            }
            // Pixels wholly on a slab's front face (z = 0.05): distance = 4.95 / cos.
            if film.rgba[k][3] == 1.0 {
                let sx = (2.0 * (x as f32 + 0.5) / w as f32 - 1.0) * c.tan_half * c.aspect;
                let sy = (1.0 - 2.0 * (y as f32 + 0.5) / h as f32) * c.tan_half;
                let d = (c.forward + sx * c.right + sy * c.up).normalize();
                let want = 4.95 / d.dot(Vec3::NEG_Z);
                assert!(
                    ((z - want) / want).abs() < 1e-3,
                    "pixel ({x}, {y}): Z {z} vs {want}"
                );
                checked += 1;
                // Left slab is the second object (the light is the first).
                let left = (x as f32) < w as f32 / 2.0;
                assert_eq!(id, if left { 2.0 } else { 3.0 }, "({x}, {y})");
            }
        }
    }
    assert!(checked > 20, "{checked} pixels on a face");
    assert!(seen[0] > 0 && seen[2] > 0 && seen[3] > 0, "{seen:?}");
    assert_eq!(seen[1], 0, "the light is out of view");
}

const MONO: &str = r#"(name: "mono", output: (resolution: (8, 8), clamp_gamut: CLAMP), tracer: (spp: 2),
    camera: (position: (0, 0, 5), target: (0, 0, 0), fov_deg: 4.0),
    lights: [(shape: Rect(width: 10, height: 10), emission: (spectrum: Lines([(500, 1)]), strength: Radiance(1.0)),
              transform: (translation: (0, 0, -1)), target: (0, 0, 5))])"#;

#[test]
fn clamp_gamut_removes_negative_components_and_keeps_luminance() {
    let (raw, _) = render(&MONO.replace("CLAMP", "false"), 0);
    let (clamped, _) = render(&MONO.replace("CLAMP", "true"), 0);
    assert!(
        raw.rgba.iter().any(|p| p[..3].iter().any(|&v| v < 0.0)),
        "500 nm is outside sRGB"
    );
    for (a, b) in raw.rgba.iter().zip(&clamped.rgba) {
        assert!(b[..3].iter().all(|&v| v >= 0.0), "{b:?}");
        let (ya, yb) = (xy_of_rgb(*a).2, xy_of_rgb(*b).2);
        assert!(ya > 0.0);
        assert!(((ya - yb) / ya).abs() < 1e-4, "Y {ya} vs {yb}");
    }
    // In-gamut colours are left alone.
    let grey = Vec3::new(0.2, 0.3, 0.4);
    assert_eq!(gemfire::spectral::colour::clamp_to_gamut(grey), grey);
}

#[test]
fn frames_carry_z_id_and_the_gemfire_layer_and_clamp_is_a_setting() {
    let dir = tempdir();
    let seq = dir.path().join("two.ron");
    std::fs::write(&seq, TWO).unwrap();
    let out = dir.path().join("out");
    let o = gemfire(&[
        "render",
        seq.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let path = out.join("two.0000.exr");
    let meta = exr::meta::MetaData::read_from_file(&path, false).unwrap();
    let names: Vec<String> = meta.headers[0]
        .channels
        .list
        .iter()
        .map(|c| c.name.to_string())
        .collect();
    for n in [
        "R",
        "G",
        "B",
        "A",
        "Z",
        "id",
        "gemfire.splits",
        "gemfire.rays",
    ] {
        assert!(names.iter().any(|x| x == n), "{n} in {names:?}");
    }
    let film = gemfire::output::film::Film::read_exr(&path).unwrap();
    assert!(film.id.contains(&2.0) && film.depth.iter().any(|&z| z > 4.0));
    // --clamp-gamut changes the settings hash: the frame is rendered again.
    let o = gemfire(&[
        "render",
        seq.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--clamp-gamut",
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("frame 0: settings changed (scene)"), "{err}");
}
