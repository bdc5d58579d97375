//! Sequence files: every file in sequences/ parses, validates and renders; settings
//! round-trip; malformed files fail with exit code 2 and say where, and write nothing.

use std::path::{Path, PathBuf};

use gemfire::scene::sequence::{parse, to_ron};

use crate::util::{gemfire, scene, tempdir};

fn sequence_files() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("sequences");
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "ron"))
        .collect();
    files.sort();
    files
}

#[test]
fn every_sequence_parses_validates_and_round_trips() {
    let files = sequence_files();
    for name in [
        "turntable.ron",
        "turntable-hd.ron",
        "prism.ron",
        "octahedron-quartz.ron",
        "cuts.ron",
        "fig8-crystals.ron",
        "gemcad.ron",
    ] {
        assert!(
            files.iter().any(|f| f.ends_with(name)),
            "sequences/{name} exists"
        );
    }
    for f in &files {
        let text = std::fs::read_to_string(f).unwrap();
        let spec = parse(&text, &f.display().to_string()).unwrap_or_else(|e| panic!("{e}"));
        let back = parse(&to_ron(&spec), "round trip").unwrap();
        assert_eq!(spec, back, "{} round-trips", f.display());
        let out = gemfire(&["check", f.to_str().unwrap()]);
        assert!(
            out.status.success(),
            "{}: {}",
            f.display(),
            String::from_utf8_lossy(&out.stderr)
        );
    }
}

#[test]
fn every_sequence_renders_a_small_frame() {
    for f in sequence_files() {
        let text = std::fs::read_to_string(&f).unwrap();
        let mut spec = parse(&text, "x").unwrap();
        spec.output.resolution = (24, 16);
        spec.tracer.spp = 1;
        if let Some(c) = spec.tracer.caustics.as_mut() {
            c.photons = c.photons.min(20_000);
            c.passes = 1;
        }
        // Relative mesh and design paths resolve against the sequence's folder.
        let mut s = gemfire::scene::resolve::resolve(spec, "x", f.parent().unwrap())
            .unwrap_or_else(|e| panic!("{e}"));
        let (film, rec) =
            gemfire::render::render_one(&mut s, 0, gemfire::render::Hooks::none()).unwrap();
        assert_eq!(film.rgba.len(), 24 * 16);
        assert_eq!(rec.counters.nan_samples, 0, "{}", f.display());
        assert!(rec.counters.rays > 0);
    }
}

/// Frame `frame` of the default turntable at 96×72, 4 samples, with `seed`.
fn turntable_frame(frame: u32, seed: u64) -> Vec<[f32; 4]> {
    let mut spec = parse(gemfire::scene::sequence::DEFAULT_SEQUENCE, "turntable").unwrap();
    spec.output.resolution = (96, 72);
    spec.tracer.spp = 4;
    spec.tracer.seed = seed;
    let mut s = scene(&to_ron(&spec));
    gemfire::render::render_one(&mut s, frame, gemfire::render::Hooks::none())
        .unwrap()
        .0
        .rgba
}

/// Mean squared difference of two films' RGB.
fn msd(a: &[[f32; 4]], b: &[[f32; 4]]) -> f64 {
    let sum: f64 = a
        .iter()
        .zip(b)
        .map(|(p, q)| (0..3).map(|k| ((p[k] - q[k]) as f64).powi(2)).sum::<f64>())
        .sum();
    sum / a.len() as f64
}

#[test]
fn no_two_frames_of_the_default_turntable_repeat() {
    // The old turntable turned 15° a frame, so frames 0, 3 and 6 (0°, 45°, 90°) were the
    // same view of an eight-fold brilliant. Noise is measured as frame 0 against itself
    // with another seed; frames 0, 3 and 6 must differ from each other far more than that.
    let f0 = turntable_frame(0, 0);
    let noise = msd(&f0, &turntable_frame(0, 1));
    let f3 = turntable_frame(3, 0);
    let f6 = turntable_frame(6, 0);
    for (name, d) in [
        ("0–3", msd(&f0, &f3)),
        ("3–6", msd(&f3, &f6)),
        ("0–6", msd(&f0, &f6)),
    ] {
        assert!(d > 3.0 * noise, "frames {name}: {d} vs noise {noise}");
    }
}

#[test]
fn the_default_sequence_is_the_turntable_file() {
    let file = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("sequences/turntable.ron"),
    )
    .unwrap();
    assert_eq!(gemfire::scene::sequence::DEFAULT_SEQUENCE, file);
}

/// Writes `text` to a file, runs `gemfire render` on it into a fresh directory and returns
/// the exit code, stderr and whether the output directory was created.
fn render_file(text: &str) -> (i32, String, bool) {
    let dir = tempdir();
    let seq = dir.path().join("bad.ron");
    std::fs::write(&seq, text).unwrap();
    let out = dir.path().join("out");
    let o = gemfire(&[
        "render",
        seq.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stderr).into_owned(),
        out.exists(),
    )
}

const GOOD: &str = r#"(
    name: "t",
    output: (resolution: (8, 8)),
    tracer: (spp: 1),
    camera: (position: (0, 0, 5)),
    lights: [(shape: Rect(width: 1, height: 1), emission: (spectrum: D65, strength: Radiance(1.0)))],
    gems: [(shape: Cube(), material: Dielectric(index: Preset("diamond")))],
)"#;

#[test]
fn the_good_file_renders() {
    let (code, err, wrote) = render_file(GOOD);
    assert_eq!(code, 0, "{err}");
    assert!(wrote);
}

#[test]
fn a_typo_a_wrong_type_or_a_missing_field_names_the_line_and_column() {
    let cases = [
        // A typo in an optional field.
        (GOOD.replace("spp: 1", "sp: 1"), "bad.ron:4:14:", "`sp`"),
        // A wrong type.
        (
            GOOD.replace("spp: 1", "spp: \"many\""),
            "bad.ron:4:",
            "integer",
        ),
        // A missing required field.
        (
            GOOD.replace("camera: (position: (0, 0, 5)),", "camera: (fov_deg: 30),"),
            "bad.ron:5:",
            "position",
        ),
        // A syntax error.
        (
            GOOD.replace("name: \"t\",", "name: \"t\""),
            "bad.ron:3:",
            "",
        ),
        // An unknown preset is a value error naming the field.
        (
            GOOD.replace("\"diamond\"", "\"diamant\""),
            "gems[0].material.index",
            "diamant",
        ),
    ];
    for (text, place, what) in cases {
        let (code, err, wrote) = render_file(&text);
        assert_eq!(code, 2, "{err}");
        assert!(err.contains(place), "{place:?} not in {err}");
        assert!(err.contains(what), "{what:?} not in {err}");
        assert!(!wrote, "nothing is written for an invalid file");
    }
}

#[test]
fn invalid_values_name_their_field() {
    let cases = [
        (GOOD.replace("spp: 1", "spp: 0"), "tracer.spp"),
        (
            GOOD.replace("tracer: (spp: 1)", "tracer: (spp: 1, wavelengths: 0)"),
            "tracer.wavelengths",
        ),
        (
            GOOD.replace("Rect(width: 1, height: 1)", "Rect(width: 0, height: 1)"),
            "lights[0].shape",
        ),
        (
            GOOD.replace(
                "camera: (position: (0, 0, 5))",
                "camera: (position: (0, 0, 5), fov_deg: 0)",
            ),
            "camera.fov_deg",
        ),
        (
            GOOD.replace("position: (0, 0, 5)", "position: (0, NaN, 5)"),
            "camera.position",
        ),
        (
            GOOD.replace("Radiance(1.0)", "Radiance(NaN)"),
            "lights[0].emission.strength",
        ),
        (GOOD.replace("Cube()", "Cube(size: -1)"), "gems[0].shape"),
        (GOOD.replace("(8, 8)", "(0, 8)"), "output.resolution"),
        (
            GOOD.replace("Preset(\"diamond\")", "Constant(0.5)"),
            "gems[0].material.index",
        ),
        (
            GOOD.replace(
                "Preset(\"diamond\")",
                "Sellmeier(a: 1, terms: [(1.0, 0.25)])",
            ),
            "gems[0].material.index",
        ),
        (
            GOOD.replace("D65", "Lines([(300, 1)])"),
            "lights[0].emission.spectrum",
        ),
    ];
    for (text, field) in cases {
        let (code, err, wrote) = render_file(&text);
        assert_eq!(code, 2, "{field}: {err}");
        assert!(err.contains(field), "{field:?} not in {err}");
        assert!(err.contains("bad.ron"), "the file is named: {err}");
        assert!(!wrote);
    }
}

#[test]
fn the_example_in_the_format_reference_is_valid() {
    let doc = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/sequence-format.md"),
    )
    .unwrap();
    let start = doc.find("```ron\n").expect("an example") + 7;
    let end = start + doc[start..].find("```").unwrap();
    let mut spec = scene(&doc[start..end]).spec;
    spec.output.resolution = (16, 16);
    spec.tracer.spp = 1;
    let (_, rec) = gemfire::render::render_one(
        &mut scene(&to_ron(&spec)),
        0,
        gemfire::render::Hooks::none(),
    )
    .unwrap();
    assert!(rec.counters.splits > 0);
}

#[test]
fn typos_inside_enum_variants_are_caught_too() {
    for (text, what) in [
        (GOOD.replace("Cube()", "Cube(sise: 2)"), "`sise`"),
        (
            GOOD.replace(
                "gems: [(",
                "gems: [(animation: [Turntable(axs: (0, 1, 0))], ",
            ),
            "`axs`",
        ),
        (
            GOOD.replace(
                "Dielectric(index: Preset(\"diamond\"))",
                "Dielectric(index: Preset(\"diamond\"), absorbtion: Constant(1))",
            ),
            "`absorbtion`",
        ),
        (
            GOOD.replace("Rect(width: 1, height: 1)", "Rect(width: 1, hieght: 1)"),
            "`hieght`",
        ),
    ] {
        let (code, err, _) = render_file(&text);
        assert_eq!(code, 2, "{err}");
        assert!(
            err.contains(what) && err.contains("bad.ron:"),
            "{what} in {err}"
        );
    }
}

#[test]
fn obj_meshes_load_with_their_faces_and_report_bad_lines() {
    let dir = tempdir();
    let obj = dir.path().join("tet.obj");
    std::fs::write(
        &obj,
        "# a tetrahedron\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2/1 3/1 4/1\n",
    )
    .unwrap();
    let m = gemfire::shapes::obj::load_obj(&obj).unwrap();
    assert_eq!(m.triangles.len(), 4);
    assert!((m.volume() - 1.0 / 6.0).abs() < 1e-6, "outward-facing");
    let seq = GOOD.replace("Cube()", "Obj(path: \"tet.obj\")");
    let file = dir.path().join("obj.ron");
    std::fs::write(&file, &seq).unwrap();
    let o = gemfire(&["check", file.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));

    std::fs::write(&obj, "v 0 0 0\nv 1 0 0\nf 1 2 7\n").unwrap();
    let o = gemfire(&["check", file.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("tet.obj:3") && err.contains("gems[0].shape.path"),
        "{err}"
    );
}

/// The per-ray reference switch of the tests is not part of the file format: a sequence
/// that names it is refused, with the place.
#[test]
fn the_per_ray_reference_switch_is_not_a_sequence_field() {
    let text = r#"(name: "p", camera: (position: (0, 0, 5), target: (0, 0, 0)),
        tracer: (per_ray: true))"#;
    let e = parse(text, "p.ron")
        .expect_err("per_ray is not a field")
        .to_string();
    assert!(e.contains("p.ron") && e.contains("per_ray"), "{e}");
    assert!(e.contains(":2:"), "names the line: {e}");
}
