//! Farm trust: a renderer a farm can rely on stops within a second of a signal whatever the
//! settings, reports progress a log can read, never writes a non-finite pixel, builds each
//! frame in time linear in its lights, and cleans every temporary file a killed run leaves.

use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::sync::mpsc::{channel, Receiver};
use std::time::{Duration, Instant};

use crate::util::tempdir;

/// A small scene: one brilliant under one light, `frames` frames.
const SEQ: &str = r#"(
    name: "trust",
    frames: 4,
    output: (resolution: (32, 24)),
    tracer: (spp: 2),
    camera: (position: (0.0, 2.6, 1.75), target: (0.0, -0.05, 0.0), fov_deg: 22.0),
    lights: [(shape: Disk(radius: 1.6), emission: (spectrum: D65, strength: Radiance(1.0)),
              transform: (translation: (0, 3, 0)), target: (0, 0, 0))],
    gems: [(shape: Brilliant(), material: Dielectric(index: Preset("diamond")))],
)"#;

/// Writes `seq` to a temporary directory: (the directory, the sequence file, the output dir).
fn setup(seq: &str) -> (tempfile::TempDir, String, String) {
    let dir = tempdir();
    let file = dir.path().join("trust.ron");
    std::fs::write(&file, seq).unwrap();
    let out = dir.path().join("out");
    (
        dir,
        file.to_str().unwrap().to_string(),
        out.to_str().unwrap().to_string(),
    )
}

/// Runs `gemfire render` to completion: exit code and stderr.
fn render(file: &str, out: &str, extra: &[&str], env: &[(&str, &str)]) -> (i32, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_gemfire"))
        .args(["render", file, "--out", out])
        .args(extra)
        .envs(env.iter().copied())
        .output()
        .unwrap();
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
fn a_stale_statistics_temporary_is_removed() {
    let (_d, file, out) = setup(SEQ);
    std::fs::create_dir_all(&out).unwrap();
    // A pid above the kernel's maximum (2²² − 1 is the largest pid_max) never runs.
    let stale = Path::new(&out).join(format!(
        ".trust.stats.jsonl.{}.4194303.tmp",
        gemfire::output::film::host_name()
    ));
    std::fs::write(&stale, b"{\"frame\":").unwrap();
    let (code, err) = render(&file, &out, &["--frames", "0"], &[]);
    assert_eq!(code, 0, "{err}");
    assert!(!stale.exists(), "the stale statistics temporary is gone");
    assert!(
        err.lines()
            .any(|l| l.contains("removed") && l.contains(".trust.stats.jsonl.")),
        "the log says so: {err}"
    );
    assert!(Path::new(&out).join("trust.stats.jsonl").exists());
}

/// `n` small square emitters in a grid above the origin, light `i` with `k` lines drawn in
/// turn from 256 distinct wavelengths (the most a scene may have), with `tracer` settings
/// and `gems` in RON.
fn many_lights(n: usize, k: usize, resolution: (u32, u32), tracer: &str, gems: &str) -> String {
    let lights: Vec<String> = (0..n)
        .map(|i| {
            let (x, z) = ((i % 64) as f32 * 0.2 - 6.4, (i / 64) as f32 * 0.2 - 6.4);
            let lines: Vec<String> = (0..k)
                .map(|j| {
                    format!(
                        "({:.4}, 1.0)",
                        400.0 + ((i * k + j) % gemfire::limits::MAX_LINES) as f32 * 1.25
                    )
                })
                .collect();
            format!(
                "(shape: Rect(width: 0.1, height: 0.1), emission: (spectrum: Lines([{}]), \
                 strength: Radiance(1.0)), transform: (translation: ({x}, 4, {z})), \
                 target: ({x}, 0, {z}))",
                lines.join(",")
            )
        })
        .collect();
    format!(
        r#"(name: "many", output: (resolution: ({}, {})), tracer: ({tracer}),
            camera: (position: (0, 2.6, 1.75), target: (0, 0, 0), fov_deg: 30.0),
            lights: [{}], gems: [{gems}])"#,
        resolution.0,
        resolution.1,
        lights.join(",\n")
    )
}

#[test]
fn the_frame_build_is_linear_in_the_lights() {
    // 2,000 lights with 16 lines each, out of the scene's 256 distinct lines: a dense weight
    // per light and scene line is 512,000 entries, the sparse lists hold 32,000.
    let seq = many_lights(2000, 16, (4, 4), "spp: 1", "");
    let (_, record) = crate::util::render(&seq, 0);
    assert!(
        record.build_seconds < 2.0,
        "built in {} s (a complexity guard, not a benchmark)",
        record.build_seconds
    );
}

/// Starts `gemfire render` with stderr piped; its lines arrive on the receiver.
fn spawn(file: &str, out: &str, extra: &[&str]) -> (Child, Receiver<String>) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_gemfire"))
        .args(["render", file, "--out", out])
        .args(extra)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let err = child.stderr.take().unwrap();
    let (tx, rx) = channel();
    std::thread::spawn(move || {
        for line in BufReader::new(err).lines().map_while(Result::ok) {
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    (child, rx)
}

/// Waits (at most a minute) for a stderr line containing `what`.
fn wait_for_line(rx: &Receiver<String>, what: &str) {
    let t = Instant::now();
    loop {
        let left = Duration::from_secs(60).saturating_sub(t.elapsed());
        match rx.recv_timeout(left) {
            Ok(l) if l.contains(what) => return,
            Ok(_) => {}
            Err(e) => panic!("no line with {what:?}: {e}"),
        }
    }
}

/// Starts a render of one very slow frame, sends SIGTERM once it is tracing, and checks
/// that it exits 143 within 1.5 s leaving neither an EXR nor a temporary file.
fn sigterm_stops_within_a_second(seq: &str) {
    let (_d, file, out) = setup(seq);
    let (mut child, rx) = spawn(&file, &out, &["--frames", "0"]);
    wait_for_line(&rx, "start frame 0");
    // Past the build, well into the first samples.
    std::thread::sleep(Duration::from_millis(400));
    assert!(child.try_wait().unwrap().is_none(), "still rendering");
    let t = Instant::now();
    Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    let status = child.wait().unwrap();
    let waited = t.elapsed();
    assert_eq!(status.code(), Some(143));
    assert!(
        waited < Duration::from_millis(1500),
        "stopped {waited:?} after the signal"
    );
    let left: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".exr") || n.ends_with(".tmp"))
        .collect();
    assert!(left.is_empty(), "no frame, no temporary file: {left:?}");
}

#[test]
fn sigterm_stops_a_million_samples_per_pixel_within_a_second() {
    // One tile whose every pixel takes minutes: only polling per sample and per ray helps.
    sigterm_stops_within_a_second(
        &SEQ.replace("resolution: (32, 24)", "resolution: (16, 16)")
            .replace("spp: 2", "spp: 1000000"),
    );
}

#[test]
fn sigterm_stops_thousands_of_lights_and_shadow_samples_within_a_second() {
    // Every camera sample on the floor casts 4,000 × 1,024 shadow rays: seconds per sample,
    // so the tracer must poll inside the per-light and the shadow-sample loops.
    let floor = "(shape: Slab(width: 40, height: 0.1, depth: 40), \
                 material: Diffuse(albedo: Constant(0.5)))";
    sigterm_stops_within_a_second(&many_lights(
        4000,
        1,
        (16, 16),
        "spp: 1, shadow_samples: 1024",
        floor,
    ));
}

#[test]
fn a_piped_log_gets_timestamped_progress_lines_during_a_long_frame() {
    // About a second of tracing on two cores with a progress line every 0.1 s: a margin of
    // ten for a faster tracer or machine (at 1 s, a faster tracer once outran it).
    let seq = SEQ.replace("spp: 2", "spp: 1200");
    let (_d, file, out) = setup(&seq);
    let (code, err) = render(
        &file,
        &out,
        &["--frames", "0", "--resolution", "32x32"],
        &[("GEMFIRE_PROGRESS_SECONDS", "0.1")],
    );
    assert_eq!(code, 0, "{err}");
    let lines: Vec<&str> = err.lines().collect();
    let frame_line = lines
        .iter()
        .position(|l| l.contains("Z frame 0 (1/1)"))
        .unwrap_or_else(|| panic!("a frame line: {err}"));
    let stamped = |l: &str| {
        let (ts, _) = l.split_once(' ').unwrap_or_default();
        let b = ts.as_bytes();
        ts.len() == 20
            && b[4] == b'-'
            && b[10] == b'T'
            && b[19] == b'Z'
            && humantime::parse_rfc3339(ts).is_ok()
    };
    assert!(stamped(lines[frame_line]), "{}", lines[frame_line]);
    assert!(
        lines[..frame_line]
            .iter()
            .any(|l| stamped(l) && l.contains("progress frame 0") && l.contains(" tiles")),
        "a timestamped progress line before the frame line: {err}"
    );
}

#[test]
fn a_stop_flag_cuts_even_one_diffuse_hit_short() {
    // Settings no sequence file may hold (the library does not re-validate): one camera
    // sample on the floor would cast 1,000 × 2²⁴ shadow rays, hours of work inside a single
    // `direct` loop. The stop flag must end it within a second, with no film.
    let floor = "(shape: Slab(width: 40, height: 0.1, depth: 40), \
                 material: Diffuse(albedo: Constant(0.5)))";
    let mut s = crate::util::scene(&many_lights(1000, 1, (1, 1), "spp: 1", floor));
    s.spec.tracer.shadow_samples = 1 << 24;
    let stop = std::sync::atomic::AtomicUsize::new(0);
    let hooks = gemfire::render::Hooks {
        on_tile: &|_| {},
        stop: &stop,
    };
    let stopped_at = std::thread::scope(|sc| {
        let flag = &stop;
        let setter = sc.spawn(move || {
            std::thread::sleep(Duration::from_millis(300));
            flag.store(15, std::sync::atomic::Ordering::Relaxed);
            Instant::now()
        });
        assert!(gemfire::render::render_one(&mut s, 0, hooks).is_none());
        let returned = Instant::now();
        returned.duration_since(setter.join().unwrap())
    });
    assert!(
        stopped_at < Duration::from_secs(1),
        "returned {stopped_at:?} after the flag"
    );
}

#[test]
fn overflowing_light_yields_a_finite_film_and_counts_non_finite_samples() {
    // A radiance no sequence file may hold, set through the library: each camera sample
    // that sees the light is finite (Y ≈ 1e38), but four of them sum past f32::MAX.
    let seq = r#"(name: "hot", output: (resolution: (8, 8)), tracer: (spp: 4),
        camera: (position: (0, 0, 5), target: (0, 0, 0), fov_deg: 10.0),
        lights: [(shape: Rect(width: 20, height: 20),
                  emission: (spectrum: D65, strength: Radiance(1.0)),
                  transform: (translation: (0, 0, -3)), target: (0, 0, 10))])"#;
    let mut s = crate::util::scene(seq);
    for l in s
        .world
        .query_mut::<&mut gemfire::scene::components::Light>()
    {
        l.strength = gemfire::scene::sequence::Strength::Radiance(1e38);
    }
    let (film, record) =
        gemfire::render::render_one(&mut s, 0, gemfire::render::Hooks::none()).unwrap();
    assert!(
        film.rgba.iter().flatten().all(|v| v.is_finite()),
        "only finite pixels"
    );
    assert!(record.counters.nan_samples > 0, "{:?}", record.counters);
}
