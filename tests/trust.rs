//! Farm trust: a renderer a farm can rely on stops within a second of a signal whatever the
//! settings, reports progress a log can read, never writes a non-finite pixel, builds each
//! frame in time linear in its lights, and cleans every temporary file a killed run leaves.

use std::path::Path;
use std::process::Command;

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
        gemfire::film::host_name()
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

/// `n` small square emitters in a grid above the origin, light `i` with `k` lines of its own
/// (every wavelength distinct in the scene), with `tracer` settings and `gems` in RON.
fn many_lights(n: usize, k: usize, resolution: (u32, u32), tracer: &str, gems: &str) -> String {
    let lights: Vec<String> = (0..n)
        .map(|i| {
            let (x, z) = ((i % 64) as f32 * 0.2 - 6.4, (i / 64) as f32 * 0.2 - 6.4);
            let lines: Vec<String> = (0..k)
                .map(|j| {
                    format!(
                        "({:.4}, 1.0)",
                        400.0 + ((i * k + j) as f32 * 0.0071) % 380.0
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
    // 2,000 lights with 16 distinct lines each: 32,000 lines in the scene. A dense weight
    // per light and scene line was 64 M entries; the sparse lists hold 32,000.
    let seq = many_lights(2000, 16, (4, 4), "spp: 1", "");
    let (_, record) = crate::util::render(&seq, 0);
    assert!(
        record.build_seconds < 2.0,
        "built in {} s (a complexity guard, not a benchmark)",
        record.build_seconds
    );
}
