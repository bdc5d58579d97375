//! Every command that writes stops at once on a signal and leaves nothing: `profile` and
//! `movie` exit 143 on SIGTERM and 130 on SIGINT within a second (1.5 s here, for a loaded
//! machine), `movie` leaving neither its temporary file nor anything in the system temp
//! directory; MP4/WebM frames go to ffmpeg's standard input, not to files.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use crate::util::tempdir;

/// One frame of a small scene, rendered once and copied to make a long sequence cheaply.
const SEQ: &str = r#"(
    name: "sig", frames: 1, fps: 24.0,
    output: (resolution: (WIDTH, HEIGHT)), tracer: (spp: 1),
    camera: (position: (0.0, 0.0, 3.0)),
    lights: [(shape: Rect(width: 1.0, height: 1.0), emission: (spectrum: D65, strength: Radiance(1.0)),
              transform: (translation: (0.0, 0.0, -2.0)), target: (0.0, 0.0, 0.0))],
    gems: [(shape: Cube(size: 0.8), material: Dielectric(index: Preset("diamond")))],
)"#;

/// A directory of `n` frames of sequence `sig` at `w`×`h` (copies of one render).
fn frames(n: u32, w: u32, h: u32) -> (tempfile::TempDir, PathBuf) {
    let d = tempdir();
    let file = d.path().join("sig.ron");
    std::fs::write(
        &file,
        SEQ.replace("WIDTH", &w.to_string())
            .replace("HEIGHT", &h.to_string()),
    )
    .unwrap();
    let out = d.path().join("out");
    let o = Command::new(env!("CARGO_BIN_EXE_gemfire"))
        .args([
            "render",
            file.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let first = out.join("sig.0000.exr");
    for i in 1..n {
        std::fs::copy(&first, out.join(format!("sig.{i:04}.exr"))).unwrap();
    }
    (d, out)
}

/// Names in `dir` (none if it does not exist).
fn names(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .map(|r| {
            r.map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default()
}

/// Sends `signal` to `child` once `ready` holds (at most a minute), then checks that it
/// exits with `code` within 1.5 s.
fn signal_and_wait(mut child: Child, signal: &str, code: i32, ready: impl Fn() -> bool) {
    let t = Instant::now();
    while !ready() {
        assert!(
            child.try_wait().unwrap().is_none(),
            "the command ended before it could be signalled"
        );
        assert!(t.elapsed() < Duration::from_secs(60), "never got ready");
        std::thread::sleep(Duration::from_millis(10));
    }
    let (status, waited) = crate::util::signal(&mut child, signal);
    assert_eq!(status.code(), Some(code), "{signal}");
    assert!(
        waited < Duration::from_millis(1500),
        "{signal}: stopped {waited:?} after the signal"
    );
}

fn profile_stops(signal: &str, code: i32) {
    let d = tempdir();
    let file = d.path().join("p.ron");
    std::fs::write(
        &file,
        SEQ.replace("WIDTH", "16")
            .replace("HEIGHT", "16")
            .replace("spp: 1", "spp: 1000000"),
    )
    .unwrap();
    let child = Command::new(env!("CARGO_BIN_EXE_gemfire"))
        .args(["profile", file.to_str().unwrap()])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let t = Instant::now();
    // Past the build, into the dispersive render.
    signal_and_wait(child, signal, code, || {
        t.elapsed() > Duration::from_millis(500)
    });
}

#[test]
fn profile_exits_143_on_sigterm_and_130_on_sigint_within_a_second() {
    profile_stops("-TERM", 143);
    profile_stops("-INT", 130);
}

/// Starts `movie` of `dir` to `out` with `PATH` and `TMPDIR` set.
fn spawn_movie(dir: &Path, out: &Path, path_env: &str, tmp: &Path) -> Child {
    Command::new(env!("CARGO_BIN_EXE_gemfire"))
        .args(["movie", dir.to_str().unwrap(), "-o", out.to_str().unwrap()])
        .env("PATH", path_env)
        .env("TMPDIR", tmp)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap()
}

/// Whether a temporary file of `out` exists beside it.
fn temp_of_exists(out: &Path) -> bool {
    let name = out.file_name().unwrap().to_string_lossy().into_owned();
    names(out.parent().unwrap())
        .iter()
        .any(|n| n.starts_with(&format!(".{name}.")) && n.ends_with(".tmp"))
}

/// A stand-in for ffmpeg on the PATH: `-version` succeeds; an encode copies its standard
/// input to the output (its last argument), so a test can see what was piped.
fn fake_ffmpeg(dir: &Path) -> String {
    let bin = dir.join("bin");
    std::fs::create_dir_all(&bin).unwrap();
    let script = bin.join("ffmpeg");
    std::fs::write(
        &script,
        "#!/bin/sh\n[ \"$1\" = -version ] && exit 0\nfor a; do last=\"$a\"; done\nexec cat > \"$last\"\n",
    )
    .unwrap();
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(&script, std::fs::Permissions::from_mode(0o755)).unwrap();
    format!("{}:/usr/bin:/bin", bin.display())
}

#[test]
fn movie_exits_143_on_sigterm_and_130_on_sigint_leaving_nothing() {
    let (d, out) = frames(200, 320, 240);
    let tmp = d.path().join("tmp");
    std::fs::create_dir_all(&tmp).unwrap();
    let path_env = fake_ffmpeg(d.path());
    for (ext, signal, code) in [
        ("gif", "-TERM", 143),
        ("gif", "-INT", 130),
        ("mp4", "-TERM", 143),
        ("webm", "-INT", 130),
    ] {
        let movie = d.path().join(format!("m.{ext}"));
        let child = spawn_movie(&out, &movie, &path_env, &tmp);
        signal_and_wait(child, signal, code, || temp_of_exists(&movie));
        assert!(!movie.exists(), "{ext} {signal}: no movie");
        let left: Vec<String> = names(d.path())
            .into_iter()
            .filter(|n| n.ends_with(".tmp"))
            .collect();
        assert!(left.is_empty(), "{ext} {signal}: left {left:?}");
        assert!(names(&tmp).is_empty(), "{ext}: {:?} in TMPDIR", names(&tmp));
    }
}

#[test]
fn an_mp4_pipes_raw_frames_to_ffmpeg_and_writes_nothing_elsewhere() {
    let (d, out) = frames(3, 24, 16);
    let tmp = d.path().join("tmp");
    std::fs::create_dir_all(&tmp).unwrap();
    let path_env = fake_ffmpeg(d.path());
    let movie = d.path().join("m.mp4");
    let o = Command::new(env!("CARGO_BIN_EXE_gemfire"))
        .args([
            "movie",
            out.to_str().unwrap(),
            "-o",
            movie.to_str().unwrap(),
        ])
        .env("PATH", &path_env)
        .env("TMPDIR", &tmp)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // The stand-in copied its standard input: three frames of raw 8-bit RGB.
    assert_eq!(std::fs::metadata(&movie).unwrap().len(), 3 * 24 * 16 * 3);
    assert!(names(&tmp).is_empty(), "{:?} in TMPDIR", names(&tmp));
    let mut left = names(d.path());
    left.sort();
    assert_eq!(left, ["bin", "m.mp4", "out", "sig.ron", "tmp"]);
}
