//! `--confine` and `input: (confine: true)`: every file a sequence names must lie under the
//! sequence's directory once symlinks are resolved; without it, files elsewhere are read
//! as before. The setting round-trips through `gemfire check`.

use std::path::Path;

use crate::util::{run, tempdir};

const DESIGN: &str = "GemCad 5.0\ng 4 0.0\na 90 1 0 1 2 3\na 0 1 0\na -0 1 0\n";

fn sequence(dir: &Path, path: &str, input: &str) -> String {
    let f = dir.join("s.ron");
    std::fs::write(
        &f,
        format!(
            r#"(name: "s", camera: (position: (0.0, 0.0, 3.0)), {input}
            gems: [(shape: Asc(path: "{path}"), material: Dielectric(index: Preset("diamond")))])"#
        ),
    )
    .unwrap();
    f.to_str().unwrap().to_string()
}

#[test]
fn confine_refuses_files_outside_the_sequence_directory_after_symlinks() {
    let d = tempdir();
    let seqdir = d.path().join("seq");
    std::fs::create_dir_all(seqdir.join("designs")).unwrap();
    std::fs::write(d.path().join("outside.asc"), DESIGN).unwrap();
    std::fs::write(seqdir.join("designs/inside.asc"), DESIGN).unwrap();
    std::os::unix::fs::symlink(d.path().join("outside.asc"), seqdir.join("link.asc")).unwrap();
    std::os::unix::fs::symlink("designs/inside.asc", seqdir.join("near.asc")).unwrap();
    let outside = d.path().join("outside.asc");
    let outside = outside.to_str().unwrap();
    for (path, ok) in [
        ("designs/inside.asc", true),
        ("near.asc", true),
        ("designs/../designs/inside.asc", true),
        ("../outside.asc", false),
        (outside, false),
        ("link.asc", false),
    ] {
        let f = sequence(&seqdir, path, "");
        // Without confine every one of them reads.
        let (code, _, err) = run(&["check", &f]);
        assert_eq!(code, 0, "{path}: {err}");
        for args in [
            vec!["check", f.as_str(), "--confine"],
            vec!["render", f.as_str(), "--confine", "--dry-run"],
        ] {
            let (code, _, err) = run(&args);
            if ok {
                assert_eq!(code, 0, "{args:?} {path}: {err}");
            } else {
                assert_eq!(code, 2, "{args:?} {path}: {err}");
                assert!(
                    err.contains("gems[0].shape.path")
                        && err.contains("outside the sequence's directory"),
                    "{path}: {err}"
                );
            }
        }
        // The same from the sequence file itself.
        let f = sequence(&seqdir, path, "input: (confine: true),");
        let (code, _, err) = run(&["check", &f]);
        assert_eq!(code, if ok { 0 } else { 2 }, "{path}: {err}");
    }
}

#[test]
fn the_confine_setting_round_trips_through_check() {
    let d = tempdir();
    std::fs::write(d.path().join("x.asc"), DESIGN).unwrap();
    let f = sequence(d.path(), "x.asc", "input: (confine: true),");
    let (code, text, err) = run(&["check", &f]);
    assert_eq!(code, 0, "{err}");
    assert!(text.contains("confine: true"), "{text}");
    let spec = gemfire::scene::sequence::parse(&text, "<check>").unwrap();
    assert!(spec.input.confine);
    // Off, it is not printed at all (files that never said it print back unchanged).
    let f = sequence(d.path(), "x.asc", "");
    let (_, text, _) = run(&["check", &f]);
    assert!(!text.contains("confine"), "{text}");
}

/// A bad `input` is refused naming where it stands: a value that is not a boolean, and a
/// field the section does not have.
#[test]
fn a_bad_input_section_is_refused_with_its_place() {
    let d = tempdir();
    for (input, what) in [
        ("input: (confine: 3),", "boolean"),
        ("input: (confine: true, jail: true),", "jail"),
    ] {
        let f = sequence(d.path(), "x.asc", input);
        let (code, _, err) = run(&["check", &f]);
        assert_eq!(code, 2, "{input}: {err}");
        assert!(
            err.contains(&format!("{f}:1:")),
            "{input}: file, line, column: {err}"
        );
        assert!(err.contains(what), "{input}: {err}");
    }
}
