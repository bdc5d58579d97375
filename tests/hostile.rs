//! Hostile input: a corpus of malformed sequence files (`tests/hostile/*.ron`), each run
//! through `gemfire check` and `gemfire render`, plus cases made on the fly (FIFOs, devices,
//! huge files and names, byte-order marks, many lights, frame ranges past the sequence).
//!
//! Every file's first line says what its error message must contain (`// expect: FIELD` or
//! `// expect: :LINE:COL:`). Each must exit 2 with that message, quickly, and leave nothing
//! written: no output directory, no file anywhere in the working directory, nothing at the
//! absolute paths a hostile `name` or `pattern` points at.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use crate::util::tempdir;

fn corpus_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/hostile")
}

/// Runs gemfire in `cwd` and returns (exit code, stderr).
fn run_in(cwd: &Path, args: &[&str]) -> (i32, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_gemfire"))
        .args(args)
        .current_dir(cwd)
        .output()
        .expect("run gemfire");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Every file below `dir`, relative to it, sorted.
fn listing(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p.clone());
            }
            out.push(p.strip_prefix(dir).unwrap().to_path_buf());
        }
    }
    out.sort();
    out
}

/// Copies the corpus into a fresh directory (so relative mesh paths resolve and nothing is
/// ever written into the repository).
fn corpus_copy() -> (tempfile::TempDir, Vec<(String, String)>) {
    let dir = tempdir();
    let mut cases = Vec::new();
    for e in std::fs::read_dir(corpus_dir()).unwrap().flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        std::fs::copy(e.path(), dir.path().join(&name)).unwrap();
        if let Some(stem) = name.strip_suffix(".ron") {
            let bytes = std::fs::read(e.path()).unwrap();
            let first = bytes.split(|&b| b == b'\n').next().unwrap();
            let first = String::from_utf8_lossy(first);
            let expect = first
                .strip_prefix("// expect: ")
                .unwrap_or_else(|| panic!("{name}: first line must be `// expect: …`"))
                .to_string();
            cases.push((stem.to_string(), expect));
        }
    }
    cases.sort();
    (dir, cases)
}

#[test]
fn the_corpus_has_every_class_of_hostile_input() {
    let (_d, cases) = corpus_copy();
    assert!(cases.len() >= 60, "{} files", cases.len());
    for class in [
        "name-",
        "pattern-",
        "spp-",
        "resolution-",
        "camera-",
        "camera-keyed",
        "index-",
        "mesh-",
        "encoding-",
        "syntax-",
        "radiance-",
    ] {
        assert!(
            cases.iter().any(|(n, _)| n.starts_with(class)),
            "no {class}* case"
        );
    }
}

#[test]
fn every_hostile_file_exits_2_naming_the_field_and_writes_nothing() {
    let (dir, cases) = corpus_copy();
    let before = listing(dir.path());
    let mut failures = Vec::new();
    for (stem, expect) in &cases {
        let file = format!("{stem}.ron");
        let mut runs = vec![vec!["check", file.as_str()], vec!["render", file.as_str()]];
        // `--out` replaces output.dir, so it would hide an invalid one.
        if !expect.starts_with("output.dir") {
            runs.push(vec!["render", file.as_str(), "--out", "out"]);
        }
        for args in runs {
            let t0 = Instant::now();
            let (code, err) = run_in(dir.path(), &args);
            let took = t0.elapsed();
            if code != 2 || !err.contains(expect.as_str()) || took > Duration::from_secs(5) {
                failures.push(format!(
                    "{args:?}: exit {code} in {took:?}, expected {expect:?} in: {}",
                    err.chars().take(300).collect::<String>()
                ));
            }
            if err.len() > 2000 {
                failures.push(format!("{args:?}: a {}-byte message", err.len()));
            }
            if err.contains("panicked") {
                failures.push(format!("{args:?}: panicked: {err}"));
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    assert_eq!(listing(dir.path()), before, "nothing written");
    for p in [
        "/tmp/gemfire-hostile-abs.stats.jsonl",
        "/tmp/gemfire-hostile-abs.0000.exr",
        "/tmp/p.0000.exr",
    ] {
        assert!(!Path::new(p).exists(), "{p} was written");
    }
}

/// A valid sequence with `name`, rendering 8×8 at one sample.
fn valid(name: &str) -> String {
    format!(
        "(name: {name:?}, output: (resolution: (8, 8)), tracer: (spp: 1), \
         camera: (position: (0.0, 0.0, 3.0)), gems: [(shape: Cube(), \
         material: Dielectric(index: Constant(1.5)))])\n"
    )
}

#[test]
fn fifos_devices_and_directories_are_refused_at_once() {
    let dir = tempdir();
    let fifo = dir.path().join("seq.ron");
    let made = Command::new("mkfifo").arg(&fifo).status().unwrap();
    assert!(made.success());
    let fifo = fifo.to_str().unwrap();
    let sub = dir.path().join("sub.ron");
    std::fs::create_dir(&sub).unwrap();
    for path in [fifo, "/dev/zero", "/dev/null", sub.to_str().unwrap()] {
        for cmd in ["check", "render"] {
            let t0 = Instant::now();
            let (code, err) = run_in(dir.path(), &[cmd, path]);
            assert_eq!(code, 2, "{cmd} {path}: {err}");
            assert!(
                err.contains(path) && err.contains("not a regular file"),
                "{err}"
            );
            assert!(
                t0.elapsed() < Duration::from_secs(2),
                "{cmd} {path} was read"
            );
        }
    }
    // A mesh that is a FIFO.
    let mesh_fifo = dir.path().join("mesh.obj");
    Command::new("mkfifo").arg(&mesh_fifo).status().unwrap();
    let seq = dir.path().join("mesh.ron");
    std::fs::write(
        &seq,
        valid("m").replace("Cube()", "Obj(path: \"mesh.obj\")"),
    )
    .unwrap();
    let (code, err) = run_in(dir.path(), &["check", "mesh.ron"]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("gems[0].shape.path") && err.contains("FIFO"),
        "{err}"
    );
}

#[test]
fn oversized_files_and_names_give_short_messages() {
    let dir = tempdir();
    // Over the sequence size cap: refused before it is read or parsed.
    let big = dir.path().join("big.ron");
    let f = std::fs::File::create(&big).unwrap();
    f.set_len(gemfire::input::MAX_SEQUENCE_BYTES + 1).unwrap();
    let (code, err) = run_in(dir.path(), &["check", "big.ron"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("big.ron") && err.contains("bytes"), "{err}");
    // A 10 MB name inside the cap: the message quotes 40 characters of it.
    let name = "n".repeat(10 << 20);
    std::fs::write(dir.path().join("long.ron"), valid(&name)).unwrap();
    let (code, err) = run_in(dir.path(), &["render", "long.ron", "--out", "out"]);
    assert_eq!(code, 2, "{}", &err[..err.len().min(300)]);
    assert!(
        err.len() < 500 && err.contains("name"),
        "{} bytes",
        err.len()
    );
    assert!(!dir.path().join("out").exists());
}

#[test]
fn a_byte_order_mark_is_read() {
    let dir = tempdir();
    let text = format!("\u{feff}{}", valid("bom"));
    std::fs::write(dir.path().join("bom.ron"), text).unwrap();
    let (code, err) = run_in(dir.path(), &["check", "bom.ron"]);
    assert_eq!(code, 0, "{err}");
}

#[test]
fn too_many_lights_are_refused_naming_the_field() {
    let dir = tempdir();
    let light = "(shape: Rect(width: 0.1, height: 0.1), emission: (spectrum: D65, \
                 strength: Radiance(1.0)), transform: (translation: (0.0, 2.0, 0.0)))";
    let lights = vec![light; gemfire::limits::MAX_LIGHTS + 1].join(",");
    let text = valid("many").replace("gems:", &format!("lights: [{lights}], gems:"));
    std::fs::write(dir.path().join("many.ron"), text).unwrap();
    let (code, err) = run_in(dir.path(), &["check", "many.ron"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("lights") && err.contains("4096"), "{err}");
}

#[test]
fn frame_selections_past_the_sequence_are_refused_before_they_are_expanded() {
    let dir = tempdir();
    std::fs::write(dir.path().join("s.ron"), valid("s")).unwrap();
    for args in [
        vec!["--frames", "0-4294967295"],
        vec!["--frames", "0-999999999"],
        vec!["--frames", "4294967295"],
        vec!["-s", "0", "-e", "4294967295"],
        vec!["--frames", "0-4294967295x1000", "--dry-run"],
    ] {
        let mut all = vec!["render", "s.ron", "--out", "out"];
        all.extend(&args);
        let t0 = Instant::now();
        let (code, err) = run_in(dir.path(), &all);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(err.contains("outside the sequence (frames 0–0)"), "{err}");
        assert!(
            t0.elapsed() < Duration::from_secs(2),
            "{args:?} took {:?}",
            t0.elapsed()
        );
    }
    // A step that never reaches past the end is fine.
    let (code, err) = run_in(
        dir.path(),
        &[
            "render",
            "s.ron",
            "--out",
            "out",
            "--frames",
            "0-5x10",
            "--dry-run",
        ],
    );
    assert_eq!(code, 0, "{err}");
    // `frames: 0` is reported as such, not as a range ending at 4294967295.
    std::fs::write(
        dir.path().join("zero.ron"),
        valid("z").replace("(name:", "(frames: 0, name:"),
    )
    .unwrap();
    let (code, err) = run_in(dir.path(), &["render", "zero.ron", "--frames", "0"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("invalid value for frames"), "{err}");
    assert!(!err.contains("4294967295"), "{err}");
    assert!(!dir.path().join("out").exists());
}

#[test]
fn threads_are_bounded() {
    let dir = tempdir();
    std::fs::write(dir.path().join("s.ron"), valid("s")).unwrap();
    for t in ["0", "100000"] {
        let (code, err) = run_in(dir.path(), &["render", "s.ron", "--threads", t]);
        assert_eq!(code, 2, "--threads {t}: {err}");
    }
}

#[test]
fn an_exr_header_declaring_a_huge_frame_is_refused_at_once() {
    // Found by the fuzzer (scripts/fuzz.sh exr): a 3.5 kB frame whose header declares
    // 503316466 × 12 pixels. Reading it used to abort on a 193 GB allocation.
    let d = tempdir();
    let frames = d.path().join("frames");
    std::fs::create_dir_all(&frames).unwrap();
    let bad = frames.join("x.0000.exr");
    std::fs::copy(corpus_dir().join("exr-huge-header.exr"), &bad).unwrap();
    let bad_s = bad.to_str().unwrap();
    let dir_s = frames.to_str().unwrap();
    let png = d.path().join("p.png");
    let png = png.to_str().unwrap();
    for args in [
        vec!["preview", bad_s, "-o", png],
        vec!["heatmap", bad_s, "-o", png],
        vec!["measure", "peaks", bad_s],
        vec!["sheet", dir_s, "-o", png],
        vec!["movie", dir_s, "-o", png],
    ] {
        let t0 = Instant::now();
        let (code, err) = run_in(d.path(), &args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(
            err.contains("x.0000.exr") && !err.contains("memory allocation"),
            "{args:?}: {err}"
        );
        assert!(
            t0.elapsed() < Duration::from_secs(2),
            "{args:?}: {:?}",
            t0.elapsed()
        );
    }
    // As an environment map it is refused by its size too.
    std::fs::copy(&bad, d.path().join("env.exr")).unwrap();
    std::fs::write(
        d.path().join("env.ron"),
        r#"(name: "e", camera: (position: (0.0, 0.0, 3.0)), environment: File(path: "env.exr"))"#,
    )
    .unwrap();
    let (code, err) = run_in(d.path(), &["check", "env.ron"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("environment.path"), "{err}");
}
