//! `gemfire movie`: the frames of one sequence as an animated GIF or PNG, in frame order at
//! the sequence's frame rate, MP4/WebM only through ffmpeg (and a clear message without it),
//! and a directory mixing sequences refused unless one is chosen.

use std::path::Path;
use std::process::Command;

use crate::util::tempdir;

const SEQ: &str = r#"(
    name: "mv", frames: 3, fps: 12.0,
    output: (resolution: (24, 16)), tracer: (spp: 1),
    camera: (position: (0.0, 0.0, 3.0)),
    lights: [(shape: Rect(width: 1.0, height: 1.0), emission: (spectrum: D65, strength: Radiance(1.0)),
              transform: (translation: (0.0, 0.0, -2.0)), target: (0.0, 0.0, 0.0))],
    gems: [(shape: Cube(size: 0.8), material: Dielectric(index: Preset("diamond")),
            animation: [Turntable(degrees_per_frame: 20.0)])],
)"#;

fn run(args: &[&str], path_env: Option<&str>) -> (i32, String) {
    let mut c = Command::new(env!("CARGO_BIN_EXE_gemfire"));
    c.args(args);
    if let Some(p) = path_env {
        c.env("PATH", p);
    }
    let o = c.output().unwrap();
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

fn rendered(seq: &str, name: &str) -> (tempfile::TempDir, String) {
    let d = tempdir();
    let file = d.path().join(format!("{name}.ron"));
    std::fs::write(&file, seq.replace("\"mv\"", &format!("{name:?}"))).unwrap();
    let out = d.path().join("out");
    let (code, err) = run(
        &[
            "render",
            file.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
        None,
    );
    assert_eq!(code, 0, "{err}");
    (d, out.to_str().unwrap().to_string())
}

#[test]
fn a_gif_has_every_frame_in_order_at_the_sequence_rate() {
    let (_d, out) = rendered(SEQ, "mv");
    let gif_path = Path::new(&out).join("m.gif");
    let (code, err) = run(&["movie", &out, "-o", gif_path.to_str().unwrap()], None);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("3 frames at 12 fps"), "{err}");
    let mut opts = gif::DecodeOptions::new();
    opts.set_color_output(gif::ColorOutput::RGBA);
    let mut dec = opts
        .read_info(std::fs::File::open(&gif_path).unwrap())
        .unwrap();
    let mut frames = Vec::new();
    while let Some(f) = dec.read_next_frame().unwrap() {
        assert_eq!(f.delay, 8, "1/12 s is 8 hundredths");
        frames.push(f.buffer.to_vec());
    }
    assert_eq!(frames.len(), 3);
    assert!(frames[0] != frames[1], "the cube turns between frames");
    // The first frame of the movie is frame 0: compare with its own preview.
    let film = gemfire::output::film::Film::read_exr(&Path::new(&out).join("mv.0000.exr")).unwrap();
    let rgb = gemfire::output::preview::tonemap(&film, 0.0);
    let lum = |v: &[u8], stride: usize| {
        v.chunks(stride)
            .map(|p| p[0] as u32 + p[1] as u32 + p[2] as u32)
            .sum::<u32>()
    };
    let (a, b) = (lum(&frames[0], 4) as f64, lum(&rgb, 3) as f64);
    assert!(
        (a - b).abs() <= 0.05 * b.max(1.0),
        "frame 0 {a} vs preview {b}"
    );
}

#[test]
fn an_animated_png_has_every_frame() {
    let (_d, out) = rendered(SEQ, "mv");
    let png_path = Path::new(&out).join("m.png");
    let (code, err) = run(
        &[
            "movie",
            &out,
            "-o",
            png_path.to_str().unwrap(),
            "--fps",
            "25",
        ],
        None,
    );
    assert_eq!(code, 0, "{err}");
    let dec = png::Decoder::new(std::fs::File::open(&png_path).unwrap());
    let reader = dec.read_info().unwrap();
    let info = reader.info();
    let actl = info.animation_control.expect("an animated PNG");
    assert_eq!(actl.num_frames, 3);
    let fctl = info.frame_control.expect("frame control");
    assert!(
        (fctl.delay_num as f32 / fctl.delay_den as f32 - 1.0 / 25.0).abs() < 1e-6,
        "{} / {}",
        fctl.delay_num,
        fctl.delay_den
    );
}

#[test]
fn mp4_without_ffmpeg_says_so_and_bad_requests_exit_2() {
    let (_d, out) = rendered(SEQ, "mv");
    let mp4 = Path::new(&out).join("m.mp4");
    let (code, err) = run(
        &["movie", &out, "-o", mp4.to_str().unwrap()],
        Some("/nonexistent"),
    );
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("ffmpeg is not on the PATH"), "{err}");
    assert!(!mp4.exists());
    let (code, err) = run(&["movie", &out, "-o", "/tmp/x.avi"], None);
    assert_eq!(code, 2, "{err}");
    let (code, err) = run(&["movie", &out, "--fps", "0"], None);
    assert_eq!(code, 2, "{err}");
    let empty = tempdir();
    let (code, err) = run(&["movie", empty.path().to_str().unwrap()], None);
    assert_eq!(code, 2, "{err}");
}

#[test]
fn a_directory_of_two_sequences_needs_a_choice() {
    let (_d, out) = rendered(SEQ, "aa");
    // A second sequence into the same directory.
    let d2 = tempdir();
    let file = d2.path().join("bb.ron");
    std::fs::write(&file, SEQ.replace("\"mv\"", "\"bb\"")).unwrap();
    let (code, err) = run(&["render", file.to_str().unwrap(), "--out", &out], None);
    assert_eq!(code, 0, "{err}");
    let (code, err) = run(&["movie", &out], None);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("aa") && err.contains("bb") && err.contains("--sequence"),
        "{err}"
    );
    let (code, err) = run(&["movie", &out, "--sequence", "bb"], None);
    assert_eq!(code, 0, "{err}");
    assert!(Path::new(&out).join("bb.gif").exists());
}

#[test]
fn an_unwritable_output_is_named_as_given_and_nan_exposure_is_refused() {
    let (_d, out) = rendered(SEQ, "mv");
    let (code, err) = run(&["movie", &out, "-o", "/proc/m.gif"], None);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("/proc/m.gif:") && !err.contains(".tmp"),
        "the -o path, not its temporary file: {err}"
    );
    let (code, err) = run(&["movie", &out, "--exposure", "NaN"], None);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--exposure") && err.contains("NaN"), "{err}");
}

#[test]
fn a_corrupt_frame_is_skipped_with_a_warning_naming_it() {
    let (_d, out) = rendered(SEQ, "mv");
    let dir = Path::new(&out);
    // Frame 1 truncated (its header reads, its pixels do not); frame 7 not an EXR at all.
    let one = dir.join("mv.0001.exr");
    let bytes = std::fs::read(&one).unwrap();
    std::fs::write(&one, &bytes[..bytes.len() / 2]).unwrap();
    std::fs::write(dir.join("mv.0007.exr"), b"not an exr").unwrap();
    for (ext, want) in [("gif", "2 frames"), ("png", "2 frames")] {
        let movie = dir.join(format!("m.{ext}"));
        let (code, err) = run(&["movie", &out, "-o", movie.to_str().unwrap()], None);
        assert_eq!(code, 0, "{ext}: {err}");
        assert!(err.contains(want), "{ext}: {err}");
        for bad in ["mv.0001.exr", "mv.0007.exr"] {
            assert!(
                err.lines()
                    .any(|l| l.contains("warning") && l.contains(bad) && l.contains("skipped")),
                "{ext}: a warning naming {bad}: {err}"
            );
        }
    }
    let sheet = dir.join("sheet.png");
    let (code, err) = run(&["sheet", &out, "-o", sheet.to_str().unwrap()], None);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("2 frames"), "{err}");
    assert!(
        err.contains("mv.0001.exr") && err.contains("mv.0007.exr"),
        "{err}"
    );
}
