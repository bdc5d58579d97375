//! The command line refuses what it would otherwise ignore or misreport: flags that do
//! nothing without another (exit 2), an output path that is a file, non-finite measure
//! parameters and frames without the channels a measure needs; `materials` speaks JSON;
//! `check` warns of an OBJ solid that is open or inside out.

use std::path::Path;

use crate::util::{run, tempdir};

const SEQ: &str = r#"(name: "c", output: (resolution: (8, 8)), tracer: (spp: 1),
    camera: (position: (0.0, 0.0, 3.0)),
    lights: [(shape: Rect(width: 1.0, height: 1.0), emission: (spectrum: D65, strength: Radiance(1.0)),
              transform: (translation: (0.0, 2.0, 0.0)), target: (0.0, 0.0, 0.0))],
    gems: [(shape: SHAPE, material: Dielectric(index: Preset("diamond")))])"#;

fn sequence(dir: &Path, shape: &str) -> String {
    let f = dir.join("c.ron");
    std::fs::write(&f, SEQ.replace("SHAPE", shape)).unwrap();
    f.to_str().unwrap().to_string()
}

#[test]
fn flags_that_need_another_are_refused_with_exit_2() {
    let d = tempdir();
    let f = sequence(d.path(), "Cube()");
    let out = d.path().join("out");
    let out = out.to_str().unwrap();
    for (args, needs) in [
        (vec!["render", &f, "--out", out, "--chunk", "5"], "--shard"),
        (
            vec!["render", &f, "--out", out, "--exposure", "1"],
            "--preview",
        ),
    ] {
        let (code, _, err) = run(&args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(err.contains(needs), "{args:?}: {err}");
    }
    assert!(!Path::new(out).exists(), "nothing rendered");
    // With their partners they are fine.
    let (code, _, err) = run(&["render", &f, "--out", out, "--chunk", "5", "--shard", "0/1"]);
    assert_eq!(code, 0, "{err}");
    let (code, _, err) = run(&["render", &f, "--out", out, "--preview", "--exposure", "1"]);
    assert_eq!(code, 0, "{err}");
    let (code, _, err) = run(&["render", &f, "--out", out, "--preview", "--exposure", "nan"]);
    assert_eq!(code, 2, "{err}");
}

#[test]
fn an_output_path_that_is_a_file_is_named_clearly() {
    let d = tempdir();
    let f = sequence(d.path(), "Cube()");
    let file = d.path().join("taken");
    std::fs::write(&file, b"x").unwrap();
    let (code, _, err) = run(&["render", &f, "--out", file.to_str().unwrap()]);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains(file.to_str().unwrap()) && err.contains("is a file, not a directory"),
        "{err}"
    );
    assert!(!err.contains("os error 17"), "{err}");
    assert_eq!(std::fs::read(&file).unwrap(), b"x");
}

#[test]
fn materials_speak_json() {
    let (code, json, err) = run(&["materials", "--format", "json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    let diamond = v["materials"]
        .as_array()
        .unwrap()
        .iter()
        .find(|m| m["id"] == "diamond")
        .expect("diamond");
    let n_d = diamond["n"]["D"].as_f64().unwrap();
    assert!((n_d - 2.417).abs() < 0.002, "{n_d}");
    assert!(diamond["V_D"].as_f64().unwrap() > 50.0);
    assert_eq!(v["lines_nm"]["D"], 589.3);
}

/// Writes an RGBA EXR without gemfire's channels (no `id`).
fn plain_exr(path: &Path) {
    exr::prelude::write_rgba_file(path, 8, 8, |x, _y| {
        let v = x as f32 / 8.0;
        (v, v, v, 1.0)
    })
    .unwrap();
}

#[test]
fn measures_refuse_what_they_cannot_measure() {
    let d = tempdir();
    let frame = d.path().join("plain.exr");
    plain_exr(&frame);
    let frame = frame.to_str().unwrap();
    let (code, out, err) = run(&["measure", "coloured", frame]);
    assert_eq!(code, 2, "{out}{err}");
    assert!(err.contains("no `id` channel"), "{err}");
    for (args, what) in [
        (
            vec!["measure", "coloured", frame, "--min-luminance", "NaN"],
            "--min-luminance NaN",
        ),
        (
            vec!["measure", "highlight", frame, "--threshold", "inf"],
            "--threshold inf",
        ),
    ] {
        let (code, out, err) = run(&args);
        assert_eq!(code, 2, "{args:?}: {out}{err}");
        assert!(
            err.contains(what) && err.contains("not a luminance"),
            "{err}"
        );
    }
}

#[test]
fn check_warns_of_an_open_or_inside_out_obj_solid() {
    let d = tempdir();
    // A tetrahedron with its faces counter-clockwise from outside, then reversed, then
    // missing a face.
    let v = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\n";
    let good = "f 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n";
    let flipped = "f 1 2 3\nf 1 4 2\nf 1 3 4\nf 2 4 3\n";
    let open = "f 1 3 2\nf 1 2 4\nf 1 4 3\n";
    for (name, faces, warning) in [
        ("good", good, None),
        ("flipped", flipped, Some("inside out")),
        ("open", open, Some("the mesh is open: 3 edges")),
    ] {
        std::fs::write(d.path().join(format!("{name}.obj")), format!("{v}{faces}")).unwrap();
        let f = sequence(d.path(), &format!("Obj(path: \"{name}.obj\")"));
        let (code, _, err) = run(&["check", &f]);
        assert_eq!(code, 0, "{name}: {err}");
        match warning {
            Some(w) => assert!(
                err.contains("warning") && err.contains(&format!("{name}.obj")) && err.contains(w),
                "{name}: {err}"
            ),
            None => assert!(!err.contains("warning"), "{name}: {err}"),
        }
    }
}
