//! The report commands on a directory shared by several sequences, and on bad input:
//! one sequence per view, malformed files are exit 2 at once, naming the path.

use std::path::Path;
use std::time::{Duration, Instant};

use crate::util::{gemfire, run, tempdir};

fn seq(name: &str) -> String {
    format!(
        r#"(name: "{name}", frames: 2, output: (resolution: (16, 12)), tracer: (spp: 1),
    camera: (position: (0.0, 2.6, 1.75), target: (0.0, -0.05, 0.0), fov_deg: 22.0),
    lights: [(shape: Disk(radius: 1.6), emission: (spectrum: D65, strength: Radiance(1.0)),
              transform: (translation: (0, 3, 0)), target: (0, 0, 0))],
    gems: [(shape: Brilliant(), material: Dielectric(index: Preset("diamond")))])"#
    )
}

/// Renders sequences `alpha` (frames 0-1) and `beta` (frame 1) into one directory.
fn two_sequences() -> (tempfile::TempDir, String) {
    let dir = tempdir();
    let out = dir.path().join("out");
    for (name, frames) in [("alpha", "0-1"), ("beta", "1")] {
        let file = dir.path().join(format!("{name}.ron"));
        std::fs::write(&file, seq(name)).unwrap();
        let o = gemfire(&[
            "render",
            file.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--frames",
            frames,
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    (dir, out.to_str().unwrap().to_string())
}

#[test]
fn stats_reports_each_sequence_apart() {
    let (_d, out) = two_sequences();
    let (code, table, err) = run(&["stats", &out]);
    assert_eq!(code, 0, "{err}");
    let a = table.find("sequence alpha").expect("alpha heading");
    let b = table.find("sequence beta").expect("beta heading");
    assert!(a < b, "{table}");
    // alpha's table has frames 0 and 1 and its own total; beta's only frame 1.
    let beta_rows: Vec<&str> = table[b..].lines().skip(2).collect();
    assert_eq!(beta_rows.len(), 2, "{table}");
    assert!(beta_rows[0].trim_start().starts_with("1 "), "{table}");

    let (code, csv, _) = run(&["stats", &out, "--format", "csv"]);
    assert_eq!(code, 0);
    let lines: Vec<&str> = csv.lines().collect();
    assert!(lines[0].starts_with("sequence,frame,"), "{csv}");
    assert_eq!(lines.len(), 1 + 3 + 2, "{csv}");
    assert_eq!(lines.iter().filter(|l| l.starts_with("alpha,")).count(), 3);
    assert_eq!(lines.iter().filter(|l| l.starts_with("beta,")).count(), 2);

    let (code, json, _) = run(&["stats", &out, "--format", "json", "--sequence", "beta"]);
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    let list = v["sequences"].as_array().unwrap();
    assert_eq!(list.len(), 1);
    assert_eq!(list[0]["sequence"], "beta");
    assert_eq!(list[0]["frames"].as_array().unwrap().len(), 1);

    let (code, _, err) = run(&["stats", &out, "--sequence", "gamma"]);
    assert_eq!(code, 2);
    assert!(
        err.contains("gamma") && err.contains("alpha, beta"),
        "{err}"
    );
}

#[test]
fn a_garbage_stats_line_is_skipped_with_a_warning() {
    let (_d, out) = two_sequences();
    let path = Path::new(&out).join("beta.stats.jsonl");
    let mut text = std::fs::read_to_string(&path).unwrap();
    text.push_str("{not json\n");
    std::fs::write(&path, text).unwrap();
    let (code, table, err) = run(&["stats", &out]);
    assert_eq!(code, 0, "{err}");
    assert!(
        err.contains(&format!("{}:2", path.display())),
        "names file:line: {err}"
    );
    assert!(table.contains("sequence beta"), "{table}");
}

#[test]
fn a_sheet_shows_one_sequence() {
    let (d, out) = two_sequences();
    let sheet = d.path().join("sheet.png");
    let s = sheet.to_str().unwrap();
    let (code, _, err) = run(&["sheet", &out, "-o", s]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("alpha, beta") && err.contains("--sequence"),
        "{err}"
    );
    assert!(!sheet.exists());

    let (code, _, err) = run(&[
        "sheet",
        &out,
        "-o",
        s,
        "--sequence",
        "alpha",
        "--thumb",
        "16",
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("alpha: 2 frames"), "{err}");
    let (code, _, err) = run(&["sheet", &out, "-o", s, "--sequence", "gamma"]);
    assert_eq!(code, 2);
    assert!(
        err.contains("gamma") && err.contains("alpha, beta"),
        "{err}"
    );

    // Frames without the header attribute go by their file-name prefix.
    let old = d.path().join("old");
    std::fs::create_dir(&old).unwrap();
    let mut film =
        gemfire::output::film::Film::read_exr(&Path::new(&out).join("beta.0001.exr")).unwrap();
    film.provenance = None;
    std::fs::write(old.join("legacy_0003.exr"), film.encode_exr().unwrap()).unwrap();
    let (code, _, err) = run(&["sheet", old.to_str().unwrap(), "-o", s]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("legacy: 1 frames"), "{err}");
}

#[test]
fn sheet_sizes_are_bounded() {
    let (d, out) = two_sequences();
    let s = d.path().join("sheet.png");
    let s = s.to_str().unwrap();
    for (flag, v) in [
        ("--thumb", "100000"),
        ("--thumb", "4294967295"),
        ("--thumb", "15"),
        ("--columns", "0"),
        ("--columns", "257"),
    ] {
        let (code, _, err) = run(&["sheet", &out, "-o", s, "--sequence", "alpha", flag, v]);
        assert_eq!(code, 2, "{flag} {v}: {err}");
        assert!(!err.contains("panicked"), "{err}");
    }
    let (code, _, err) = run(&[
        "sheet",
        &out,
        "-o",
        s,
        "--sequence",
        "alpha",
        "--thumb",
        "4096",
        "--columns",
        "256",
    ]);
    assert_eq!(code, 0, "{err}");
}

#[test]
fn malformed_input_is_exit_2_at_once_naming_the_path() {
    let dir = tempdir();
    let garbage = dir.path().join("garbage.exr");
    std::fs::write(&garbage, b"this is not an EXR file\n").unwrap();
    let stats_garbage = dir.path().join("x.stats.jsonl");
    std::fs::write(&stats_garbage, [0xff, 0xfe, 0x00, 0x01]).unwrap();
    let fifo = dir.path().join("fifo.exr");
    assert!(std::process::Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap()
        .success());
    let sheet_dir = dir.path().join("frames");
    std::fs::create_dir(&sheet_dir).unwrap();
    std::fs::copy(&garbage, sheet_dir.join("bad.0001.exr")).unwrap();
    let png = dir.path().join("o.png");
    let png = png.to_str().unwrap();

    let g = garbage.to_str().unwrap();
    let f = fifo.to_str().unwrap();
    let d = dir.path().to_str().unwrap();
    let sg = stats_garbage.to_str().unwrap();
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["preview", g, "-o", png], g),
        (vec!["preview", "/dev/zero", "-o", png], "/dev/zero"),
        (vec!["preview", f, "-o", png], f),
        (vec!["preview", d, "-o", png], d),
        (vec!["heatmap", g, "-o", png], g),
        (vec!["heatmap", "/dev/zero", "-o", png], "/dev/zero"),
        (vec!["heatmap", f, "-o", png], f),
        (vec!["stats", sg], sg),
        (vec!["stats", "/dev/zero"], "/dev/zero"),
        (vec!["stats", f], f),
        (
            vec!["sheet", sheet_dir.to_str().unwrap(), "-o", png],
            "bad.0001.exr",
        ),
        (vec!["sheet", "/dev/zero", "-o", png], "/dev/zero"),
        (vec!["sheet", g, "-o", png], g),
    ];
    for (args, path) in cases {
        let t = Instant::now();
        let (code, _, err) = run(&args);
        assert!(
            t.elapsed() < Duration::from_secs(1),
            "{args:?} took {:?}",
            t.elapsed()
        );
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(err.contains(path), "{args:?} names {path}: {err}");
    }
    // A truncated frame too.
    let (_d, out) = two_sequences();
    let frame = Path::new(&out).join("alpha.0000.exr");
    let bytes = std::fs::read(&frame).unwrap();
    std::fs::write(&frame, &bytes[..bytes.len() * 2 / 3]).unwrap();
    let (code, _, err) = run(&["preview", frame.to_str().unwrap(), "-o", png]);
    assert_eq!(code, 2, "{err}");
    // Failing to write the output stays exit 1.
    let ok = Path::new(&out).join("beta.0001.exr");
    let (code, _, err) = run(&[
        "preview",
        ok.to_str().unwrap(),
        "-o",
        "/nonexistent/dir/o.png",
    ]);
    assert_eq!(code, 1, "{err}");
}

#[test]
fn heatmaps_read_old_and_new_channel_names_and_refuse_a_frame_without_them() {
    use exr::prelude::*;
    let dir = tempdir();
    let png = dir.path().join("h.png");
    let write = |name: &str, extra: Option<&str>| {
        let mut chans = vec![AnyChannel::new("R", FlatSamples::F32(vec![0.5; 16]))];
        if let Some(e) = extra {
            chans.push(AnyChannel::new(
                e,
                FlatSamples::F32((0..16).map(|i| i as f32).collect()),
            ));
        }
        let layer = Layer::new(
            (4, 4),
            LayerAttributes::default(),
            Encoding::UNCOMPRESSED,
            AnyChannels::sort(SmallVec::from_vec(chans)),
        );
        let path = dir.path().join(name);
        Image::from_layer(layer).write().to_file(&path).unwrap();
        path
    };
    for (file, chan) in [("old.exr", "splits"), ("new.exr", "gemfire.splits")] {
        let p = write(file, Some(chan));
        let (code, _, err) = run(&["heatmap", p.to_str().unwrap(), "-o", png.to_str().unwrap()]);
        assert_eq!(code, 0, "{chan}: {err}");
        assert!(err.contains("0–15.00"), "{err}");
    }
    let p = write("none.exr", None);
    let (code, _, err) = run(&["heatmap", p.to_str().unwrap(), "-o", png.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("none.exr") && err.contains("no splits"),
        "{err}"
    );
}

#[test]
fn stats_totals_that_pass_two_to_the_64_are_an_error_not_a_wrap() {
    let (_d, out) = two_sequences();
    let path = Path::new(&out).join("alpha.stats.jsonl");
    let text = std::fs::read_to_string(&path).unwrap();
    let max = u64::MAX.to_string();
    // Both frames' rays set to 2⁶⁴ − 1: the sum would wrap to 2⁶⁴ − 2.
    let huge: String = text
        .lines()
        .map(|l| {
            let mut v: serde_json::Value = serde_json::from_str(l).unwrap();
            v["rays"] = serde_json::json!(u64::MAX);
            format!("{v}\n")
        })
        .collect();
    std::fs::write(&path, huge).unwrap();
    let (code, table, err) = run(&["stats", path.to_str().unwrap()]);
    assert_eq!(code, 2, "{table}{err}");
    assert!(
        err.contains("alpha.stats.jsonl") && err.contains("rays add up past 2^64 - 1"),
        "{err}"
    );
    assert!(!table.contains("18446744073709551614"), "{table}");
    // One such frame alone is a total that fits.
    let one = std::fs::read_to_string(&path).unwrap();
    std::fs::write(&path, one.lines().next().unwrap()).unwrap();
    let (code, table, err) = run(&["stats", path.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert!(table.contains(&max), "{table}");
}

#[test]
fn stats_of_a_file_without_statistics_fails_clearly() {
    let (d, out) = two_sequences();
    let ron = d.path().join("alpha.ron");
    let (code, table, err) = run(&["stats", ron.to_str().unwrap()]);
    assert_eq!(code, 2, "{table}{err}");
    assert!(
        err.contains("alpha.ron") && err.contains("not a statistics file"),
        "{err}"
    );
    assert!(table.is_empty(), "no row of zeros: {table}");
    let empty = d.path().join("empty.stats.jsonl");
    std::fs::write(&empty, "").unwrap();
    let (code, _, err) = run(&["stats", empty.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("is empty"), "{err}");
    // In a directory, such a file is passed over with a warning.
    std::fs::write(Path::new(&out).join("junk.stats.jsonl"), "hello\n").unwrap();
    let (code, table, err) = run(&["stats", &out]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("junk.stats.jsonl"), "{err}");
    assert!(!table.contains("sequence junk"), "{table}");
}
