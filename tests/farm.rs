//! What a farm expects of a frame renderer: frame lists, shards and chunks, resume, atomic
//! output under kills and signals, farm-safe statistics, and the report commands.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use gemfire::frames::{parse_frame_list, shard};

use crate::util::{gemfire, tempdir};

const SEQ: &str = r#"(
    name: "farm",
    frames: 12,
    output: (resolution: (48, 32)),
    tracer: (spp: 2),
    camera: (position: (0.0, 2.6, 1.75), target: (0.0, -0.05, 0.0), fov_deg: 22.0),
    lights: [(shape: Disk(radius: 1.6), emission: (spectrum: D65, strength: Radiance(1.0)),
              transform: (translation: (0, 3, 0)), target: (0, 0, 0)),
             (shape: Rect(width: 0.25, height: 0.25), emission: (spectrum: D65, strength: Radiance(60.0)),
              transform: (translation: (2.0, 1.7, 1.0)), target: (0, 0, 0))],
    gems: [(shape: Brilliant(), material: Dielectric(index: Preset("diamond")),
            animation: [Turntable()])],
)"#;

fn setup(seq: &str) -> (tempfile::TempDir, String, String) {
    let dir = tempdir();
    let file = dir.path().join("farm.ron");
    std::fs::write(&file, seq).unwrap();
    let out = dir.path().join("out");
    let (f, o) = (
        file.to_str().unwrap().to_string(),
        out.to_str().unwrap().to_string(),
    );
    (dir, f, o)
}

fn render(file: &str, out: &str, extra: &[&str]) -> (i32, String, String) {
    let mut args = vec!["render", file, "--out", out];
    args.extend_from_slice(extra);
    let o = gemfire(&args);
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

fn exr_names(out: &str) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(out)
        .map(|d| {
            d.map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default();
    v.retain(|n| n.ends_with(".exr") || n.ends_with(".tmp"));
    v.sort();
    v
}

fn stats_frames(out: &str) -> Vec<u64> {
    let text = std::fs::read_to_string(Path::new(out).join("farm.stats.jsonl")).unwrap();
    let mut f: Vec<u64> = text
        .lines()
        .map(|l| {
            serde_json::from_str::<serde_json::Value>(l).unwrap()["frame"]
                .as_u64()
                .unwrap()
        })
        .collect();
    f.sort();
    f
}

#[test]
fn frame_lists_parse_ranges_steps_and_mixtures() {
    assert_eq!(
        parse_frame_list("0-5", 1000).unwrap(),
        vec![0, 1, 2, 3, 4, 5]
    );
    assert_eq!(parse_frame_list("0-9x3", 1000).unwrap(), vec![0, 3, 6, 9]);
    assert_eq!(
        parse_frame_list("1,5,10-12", 1000).unwrap(),
        vec![1, 5, 10, 11, 12]
    );
    assert_eq!(
        parse_frame_list("3,1-3,3", 1000).unwrap(),
        vec![1, 2, 3],
        "listed twice renders once"
    );
    assert_eq!(parse_frame_list("7", 1000).unwrap(), vec![7]);
    assert_eq!(parse_frame_list("4-4", 1000).unwrap(), vec![4]);
    assert_eq!(parse_frame_list("0-47x2", 1000).unwrap().len(), 24);
    for bad in [
        "5-3", "x2", "1,,2", "-1", "", "a", "1-", "2x", "0-4x0", "1.5",
    ] {
        assert!(parse_frame_list(bad, 1000).is_err(), "{bad:?} is refused");
    }
}

#[test]
fn malformed_frame_lists_exit_2_quoting_the_text() {
    let (_d, file, out) = setup(SEQ);
    for bad in ["5-3", "x2", "1,,2", "-1", "3-20"] {
        let (code, _, err) = render(&file, &out, &[&format!("--frames={bad}")]);
        assert_eq!(code, 2, "{bad}: {err}");
        let quoted = if bad == "3-20" {
            "frame 12".to_string()
        } else {
            format!("{bad:?}")
        };
        assert!(err.contains(&quoted), "{quoted} in {err}");
    }
    let (code, _, err) = render(&file, &out, &["--shard", "4/4"]);
    assert_eq!(code, 2, "{err}");
    assert!(!Path::new(&out).exists(), "nothing written");
}

#[test]
fn shards_and_chunks_cover_every_frame_exactly_once() {
    // A few selections, including gaps and steps, against N = 1..7 with and without chunks.
    let selections: Vec<Vec<u32>> = vec![
        (0..48).collect(),
        parse_frame_list("0-47x5,3,100-103", 1000).unwrap(),
        vec![9],
        (0..7).collect(),
        (0..1000).filter(|f| f % 7 != 3).collect(),
    ];
    for sel in &selections {
        for n in 1..=7 {
            for chunk in [None, Some(1), Some(2), Some(3), Some(5), Some(64)] {
                let mut all: Vec<u32> = (0..n).flat_map(|k| shard(sel, k, n, chunk)).collect();
                all.sort_unstable();
                assert_eq!(&all, sel, "n = {n}, chunk = {chunk:?}");
                if let Some(c) = chunk {
                    // Chunks are consecutive runs of the selection.
                    let s0 = shard(sel, 0, n, chunk);
                    let run: Vec<u32> = sel.iter().take(c as usize).copied().collect();
                    assert_eq!(
                        &s0[..run.len().min(s0.len())],
                        &run[..run.len().min(s0.len())]
                    );
                }
            }
        }
    }
    assert_eq!(
        shard(&(0..10).collect::<Vec<_>>(), 1, 3, None),
        vec![1, 4, 7]
    );
    assert_eq!(
        shard(&(0..10).collect::<Vec<_>>(), 1, 3, Some(2)),
        vec![2, 3, 8, 9]
    );
}

#[test]
fn blender_style_ranges_and_dry_run() {
    let (_d, file, out) = setup(SEQ);
    let (code, stdout, err) = render(&file, &out, &["-s", "2", "-e", "8", "-j", "3", "--dry-run"]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(
        stdout
            .lines()
            .filter(|l| l.starts_with("render frame"))
            .count(),
        3,
        "{stdout}"
    );
    assert!(
        stdout.contains("frame 2 ") && stdout.contains("frame 5 ") && stdout.contains("frame 8 ")
    );
    assert!(!Path::new(&out).exists(), "a dry run writes nothing");
}

#[test]
fn resume_skips_complete_frames_and_rerenders_truncated_ones() {
    let (_d, file, out) = setup(SEQ);
    let (code, _, err) = render(&file, &out, &["--frames", "0-2"]);
    assert_eq!(code, 0, "{err}");
    let f1 = Path::new(&out).join("farm.0001.exr");
    let original = std::fs::read(&f1).unwrap();
    // Truncate frame 1 as a crash of a non-atomic writer would.
    std::fs::write(&f1, &original[..original.len() / 2]).unwrap();
    let (code, _, err) = render(&file, &out, &["--frames", "0-2"]);
    assert_eq!(code, 0, "{err}");
    assert!(
        err.contains("skip frame 0") && err.contains("skip frame 2"),
        "{err}"
    );
    assert!(
        err.contains("frame 1 (1/1)"),
        "frame 1 is rendered again: {err}"
    );
    assert_eq!(
        std::fs::read(&f1).unwrap(),
        original,
        "bit-identical when rendered again"
    );
    // Complete: nothing to do.
    let (_, _, err) = render(&file, &out, &["--frames", "0-2"]);
    assert_eq!(err.matches("skip frame").count(), 3, "{err}");
    // --overwrite renders everything; the statistics keep one record per frame.
    let (_, _, err) = render(&file, &out, &["--frames", "0-2", "--overwrite"]);
    assert_eq!(
        err.lines().filter(|l| l.contains("Z frame ")).count(),
        3,
        "{err}"
    );
    assert_eq!(stats_frames(&out), vec![0, 1, 2]);
}

fn spawn(file: &str, out: &str, extra: &[&str]) -> std::process::Child {
    Command::new(env!("CARGO_BIN_EXE_gemfire"))
        .args(["render", file, "--out", out])
        .args(extra)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

fn wait_for(cond: impl Fn() -> bool, what: &str) {
    let t = Instant::now();
    while !cond() {
        assert!(
            t.elapsed() < Duration::from_secs(60),
            "timed out waiting for {what}"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// A sequence whose frames take about a second each.
fn slow() -> String {
    SEQ.replace("resolution: (48, 32)", "resolution: (200, 150)")
        .replace("spp: 2", "spp: 12")
}

#[test]
fn sigterm_during_a_frame_exits_143_and_leaves_no_temporary_file() {
    let (_d, file, out) = setup(&slow());
    let mut child = spawn(&file, &out, &["--frames", "0-11"]);
    wait_for(
        || Path::new(&out).join("farm.0000.exr").exists(),
        "the first frame",
    );
    std::thread::sleep(Duration::from_millis(300));
    let t = Instant::now();
    Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    let status = child.wait().unwrap();
    assert!(
        t.elapsed() < Duration::from_secs(5),
        "stops within a few seconds"
    );
    assert_eq!(status.code(), Some(143));
    let names = exr_names(&out);
    assert!(
        names.iter().all(|n| n.ends_with(".exr")),
        "no temporary file: {names:?}"
    );
    assert!(names.len() < 12, "it stopped part-way: {names:?}");
    for n in &names {
        assert!(gemfire::output::film::is_complete_frame(
            &Path::new(&out).join(n),
            200,
            150
        ));
    }
    // SIGINT is 130.
    let mut child = spawn(&file, &out, &["--frames", "0-11"]);
    std::thread::sleep(Duration::from_millis(500));
    Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert_eq!(child.wait().unwrap().code(), Some(130));
}

#[test]
fn a_sigkilled_run_leaves_only_complete_frames_and_the_next_run_finishes() {
    let (_d, file, out) = setup(&slow());
    let mut child = spawn(&file, &out, &["--frames", "0-5"]);
    wait_for(
        || Path::new(&out).join("farm.0001.exr").exists(),
        "two frames",
    );
    // Kill mid-frame, then plant the temporary file a writer killed mid-write leaves.
    std::thread::sleep(Duration::from_millis(400));
    child.kill().unwrap();
    child.wait().unwrap();
    let fake_tmp = Path::new(&out).join(format!(
        ".farm.0004.exr.{}.{}.tmp",
        gemfire::output::film::host_name(),
        child.id()
    ));
    std::fs::write(&fake_tmp, b"half a frame").unwrap();
    for n in exr_names(&out).iter().filter(|n| n.ends_with(".exr")) {
        assert!(
            gemfire::output::film::is_complete_frame(&Path::new(&out).join(n), 200, 150),
            "{n}"
        );
    }
    let done_before = exr_names(&out)
        .iter()
        .filter(|n| n.ends_with(".exr"))
        .count();
    assert!(done_before < 6);
    let (code, _, err) = render(&file, &out, &["--frames", "0-5"]);
    assert_eq!(code, 0, "{err}");
    assert!(
        err.contains("removed") && !fake_tmp.exists(),
        "stale temporary file cleaned: {err}"
    );
    assert_eq!(err.matches("skip frame").count(), done_before);
    let names = exr_names(&out);
    assert_eq!(names.len(), 6, "{names:?}");
    assert_eq!(stats_frames(&out), vec![0, 1, 2, 3, 4, 5]);
}

#[test]
fn concurrent_tasks_keep_one_record_per_frame() {
    let (_d, file, out) = setup(SEQ);
    let children: Vec<_> = (0..4)
        .map(|k| {
            spawn(
                &file,
                &out,
                &["--shard", &format!("{k}/4"), "--threads", "1"],
            )
        })
        .collect();
    for mut c in children {
        assert!(c.wait().unwrap().success());
    }
    assert_eq!(stats_frames(&out), (0..12).collect::<Vec<u64>>());
    // The shards' frames are the frames one process renders.
    let (_d2, file2, out2) = setup(SEQ);
    let (code, _, _) = render(&file2, &out2, &[]);
    assert_eq!(code, 0);
    for f in 0..12 {
        let name = format!("farm.{f:04}.exr");
        assert_eq!(
            std::fs::read(Path::new(&out).join(&name)).unwrap(),
            std::fs::read(Path::new(&out2).join(&name)).unwrap(),
            "{name}"
        );
    }
}

#[test]
fn stats_previews_sheets_and_heatmaps() {
    let (_d, file, out) = setup(SEQ);
    let (code, _, err) = render(
        &file,
        &out,
        &["--frames", "0-3", "--preview", "--exposure", "0.5"],
    );
    assert_eq!(code, 0, "{err}");
    let png_size = |p: &Path| {
        let d = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(p).unwrap()));
        let r = d.read_info().unwrap();
        (r.info().width, r.info().height)
    };
    assert_eq!(png_size(&Path::new(&out).join("farm.0002.png")), (48, 32));

    let o = gemfire(&["stats", &out, "--format", "csv"]);
    assert!(o.status.success());
    let csv = String::from_utf8(o.stdout).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert!(lines[0].starts_with("sequence,frame,seconds,mrays_per_s"));
    assert_eq!(lines.len(), 1 + 4 + 1, "{csv}");
    assert!(lines[5].starts_with("farm,total,"));
    let o = gemfire(&["stats", &out, "--format", "json"]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let v = &v["sequences"][0];
    assert_eq!(v["sequence"], "farm");
    assert_eq!(v["frames"].as_array().unwrap().len(), 4);
    let share = v["totals"]["derived"]["split_time_share"].as_f64().unwrap();
    assert!(share > 0.0 && share < 1.0, "{share}");
    let o = gemfire(&["stats", &format!("{out}/farm.stats.jsonl")]);
    let table = String::from_utf8(o.stdout).unwrap();
    assert!(
        table.contains("split time") && table.contains("total"),
        "{table}"
    );

    let sheet = Path::new(&out).join("sheet.png");
    let o = gemfire(&[
        "sheet",
        &out,
        "-o",
        sheet.to_str().unwrap(),
        "--columns",
        "2",
        "--thumb",
        "48",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (w, h) = png_size(&sheet);
    assert_eq!(w, 6 + 2 * (48 + 6));
    // The sequence's name heads the sheet.
    assert_eq!(h, 6 + 18 + 2 * (32 + 18 + 6));

    let heat = Path::new(&out).join("heat.png");
    let o = gemfire(&[
        "heatmap",
        &format!("{out}/farm.0001.exr"),
        "-o",
        heat.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut r = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&heat).unwrap()))
        .read_info()
        .unwrap();
    let mut buf = vec![0; r.output_buffer_size()];
    r.next_frame(&mut buf).unwrap();
    // Split pixels are drawn bright over the dark background.
    assert!(
        buf.chunks(3).any(|p| p[0] > 200 && p[1] > 150),
        "a hot spot"
    );
}

#[test]
fn a_failing_write_is_exit_1_naming_the_file_and_keeps_completed_frames() {
    // A file-size limit stands in for a full disk: with SIGXFSZ ignored (inherited through
    // exec), writes past the limit fail with EFBIG, through the same error path as ENOSPC.
    let (_d, file, out) = setup(SEQ);
    let (code, _, err) = render(&file, &out, &["--frames", "0-1"]);
    assert_eq!(code, 0, "{err}");
    let before: Vec<Vec<u8>> = (0..2)
        .map(|f| std::fs::read(Path::new(&out).join(format!("farm.{f:04}.exr"))).unwrap())
        .collect();
    let limit_kib = before[0].len() / 1024 / 2;
    let script = format!(
        "trap '' XFSZ; ulimit -f {limit_kib}; exec '{}' render '{file}' --out '{out}' --frames 0-3",
        env!("CARGO_BIN_EXE_gemfire")
    );
    let o = Command::new("bash").args(["-c", &script]).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("farm.0002.exr"),
        "the message names the file: {err}"
    );
    for (f, old) in before.iter().enumerate() {
        let now = std::fs::read(Path::new(&out).join(format!("farm.{f:04}.exr"))).unwrap();
        assert_eq!(&now, old, "completed frame {f} stays");
    }
    let names = exr_names(&out);
    assert_eq!(
        names,
        ["farm.0000.exr", "farm.0001.exr"],
        "no partial frame, no temporary file"
    );
}
