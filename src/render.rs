//! Orchestration: the frame loop, tiles on all cores, progress, output and statistics.
//!
//! Per frame, in this order: pose the world (animation systems), extract the flat frame
//! scene, trace its tiles in parallel with rayon, then (after the render) encode the EXR,
//! write it atomically and append the frame's statistics line.

use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::time::Instant;

use glam::Vec3;
use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::prelude::*;

use crate::animation::run_systems;
use crate::colour::xyz_to_srgb_matrix;
use crate::film::{frame_file_name, write_atomic, Film};
use crate::frame_scene::{extract, FrameScene};
use crate::resolve::Scene;
use crate::sampler::{radical_inverse2, Purpose, Sampler};
use crate::sequence::TracerSettings;
use crate::stats::{Counters, FrameRecord};
use crate::tracer::{Scratch, Tracer};

/// Tile edge in pixels.
pub const TILE: u32 = 16;

/// A failure while rendering or writing.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// An output path could not be created or written.
    #[error("{path}: {source}")]
    Io {
        /// The path.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The EXR encoder failed.
    #[error("{path}: cannot encode EXR: {source}")]
    Exr {
        /// The path.
        path: PathBuf,
        /// Why.
        source: exr::error::Error,
    },
    /// The thread pool could not be built.
    #[error("cannot start {0} render threads")]
    Threads(usize),
}

/// Renders one frame scene into a film. `on_tile` is called after each tile.
pub fn render_frame(
    fs: &FrameScene,
    settings: &TracerSettings,
    frame: u32,
    width: u32,
    height: u32,
    on_tile: &(dyn Fn() + Sync),
) -> (Film, Counters) {
    let tracer = Tracer::new(fs, settings);
    let to_rgb = xyz_to_srgb_matrix();
    let tiles: Vec<(u32, u32)> = (0..height.div_ceil(TILE))
        .flat_map(|ty| (0..width.div_ceil(TILE)).map(move |tx| (tx * TILE, ty * TILE)))
        .collect();
    let spp = settings.spp;
    let results: Vec<(Vec<[f32; 4]>, Vec<f32>, Counters)> = tiles
        .par_iter()
        .map_init(Scratch::default, |scratch, &(x0, y0)| {
            let (x1, y1) = ((x0 + TILE).min(width), (y0 + TILE).min(height));
            let mut rgba = Vec::with_capacity(((x1 - x0) * (y1 - y0)) as usize);
            let mut splits = Vec::with_capacity(rgba.capacity());
            let mut n = Counters::default();
            for y in y0..y1 {
                for x in x0..x1 {
                    let pixel = y * width + x;
                    // A per-pixel Cranley–Patterson shift of a stratified (s/spp, radical
                    // inverse) pattern: stratified in x and y for any sample count.
                    let shift =
                        Sampler::new(settings.seed, frame, pixel, u32::MAX).get(Purpose::Pixel, 0);
                    let mut xyz = Vec3::ZERO;
                    let (mut hits, mut split_count) = (0u32, 0u32);
                    for s in 0..spp {
                        let mut sampler = Sampler::new(settings.seed, frame, pixel, s);
                        let jx = (s as f32 + sampler.get(Purpose::Pixel, 1)) / spp as f32;
                        let jy = (radical_inverse2(s) + shift).fract();
                        let (o, d) = tracer.camera_ray(
                            x as f32 + jx,
                            y as f32 + jy,
                            width,
                            height,
                            &sampler,
                        );
                        let v = tracer.trace(o, d, &mut sampler, scratch, &mut n);
                        xyz += v.xyz;
                        hits += v.hit as u32;
                        split_count += v.splits;
                    }
                    let rgb = to_rgb * (xyz / spp as f32);
                    rgba.push([rgb.x, rgb.y, rgb.z, hits as f32 / spp as f32]);
                    splits.push(split_count as f32 / spp as f32);
                }
            }
            on_tile();
            (rgba, splits, n)
        })
        .collect();
    let mut film = Film::new(width, height);
    let mut total = Counters::default();
    for (&(x0, y0), (rgba, splits, n)) in tiles.iter().zip(results) {
        let w = (x0 + TILE).min(width) - x0;
        for (i, (p, s)) in rgba.into_iter().zip(splits).enumerate() {
            let (x, y) = (x0 + i as u32 % w, y0 + i as u32 / w);
            let k = (y * width + x) as usize;
            film.rgba[k] = p;
            film.splits[k] = s;
        }
        total += n;
    }
    (film, total)
}

/// Options of a render run that are not part of the sequence.
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// Render threads (default: all cores).
    pub threads: Option<usize>,
}

/// What a run did.
#[derive(Clone, Debug, Default)]
pub struct RunSummary {
    /// One record per rendered frame.
    pub records: Vec<FrameRecord>,
    /// Paths written.
    pub written: Vec<PathBuf>,
}

/// The EXR path of `frame`.
pub fn frame_path(scene: &Scene, frame: u32) -> PathBuf {
    let out = &scene.spec.output;
    let pattern = if out.pattern.is_empty() {
        format!("{}.####.exr", scene.spec.name)
    } else {
        out.pattern.clone()
    };
    Path::new(&out.dir).join(frame_file_name(&pattern, frame))
}

/// The statistics file of a run.
pub fn stats_path(scene: &Scene) -> PathBuf {
    Path::new(&scene.spec.output.dir).join(format!("{}.stats.jsonl", scene.spec.name))
}

/// Poses the world for `frame` and renders it.
pub fn render_one(
    scene: &mut Scene,
    frame: u32,
    on_tile: &(dyn Fn() + Sync),
) -> (Film, FrameRecord) {
    let (w, h) = scene.spec.output.resolution;
    let t0 = Instant::now();
    run_systems(&mut scene.world, frame as f32);
    let fs = extract(&scene.world, &scene.background, w as f32 / h as f32);
    let build_seconds = t0.elapsed().as_secs_f64();
    let t1 = Instant::now();
    let (film, counters) = render_frame(&fs, &scene.spec.tracer, frame, w, h, on_tile);
    let seconds = t1.elapsed().as_secs_f64();
    let record = FrameRecord {
        frame,
        width: w,
        height: h,
        spp: scene.spec.tracer.spp,
        wavelengths: scene.spec.tracer.wavelengths,
        seconds,
        build_seconds,
        mrays_per_s: counters.rays as f64 / seconds.max(1e-9) / 1e6,
        counters,
    };
    (film, record)
}

/// Renders `frames` of `scene`: one EXR per frame and one statistics line per frame.
pub fn run(
    scene: &mut Scene,
    frames: &[u32],
    opts: &RunOptions,
) -> Result<RunSummary, RenderError> {
    let dir = PathBuf::from(&scene.spec.output.dir);
    std::fs::create_dir_all(&dir).map_err(|source| RenderError::Io {
        path: dir.clone(),
        source,
    })?;
    let mut builder = rayon::ThreadPoolBuilder::new();
    if let Some(t) = opts.threads {
        builder = builder.num_threads(t);
    }
    let pool = builder
        .build()
        .map_err(|_| RenderError::Threads(opts.threads.unwrap_or(0)))?;

    let (w, h) = scene.spec.output.resolution;
    let tiles = (w.div_ceil(TILE) * h.div_ceil(TILE)) as u64;
    let terminal = std::io::stderr().is_terminal();
    let multi = MultiProgress::with_draw_target(if terminal {
        ProgressDrawTarget::stderr()
    } else {
        ProgressDrawTarget::hidden()
    });
    let overall = multi.add(ProgressBar::new(frames.len() as u64));
    overall.set_style(
        ProgressStyle::with_template("{prefix:>10} [{bar:30}] {pos}/{len} frames, ETA {eta}")
            .expect("valid template")
            .progress_chars("=> "),
    );
    overall.set_prefix(scene.spec.name.clone());
    let frame_bar = multi.add(ProgressBar::new(tiles));
    frame_bar.set_style(
        ProgressStyle::with_template("{prefix:>10} [{bar:30}] {pos}/{len} tiles")
            .expect("valid template")
            .progress_chars("=> "),
    );

    let stats = stats_path(scene);
    let mut summary = RunSummary::default();
    for (i, &frame) in frames.iter().enumerate() {
        frame_bar.reset();
        frame_bar.set_prefix(format!("frame {frame}"));
        let fb = frame_bar.clone();
        let (film, record) = pool.install(|| render_one(scene, frame, &move || fb.inc(1)));
        let path = frame_path(scene, frame);
        let bytes = film.encode_exr().map_err(|source| RenderError::Exr {
            path: path.clone(),
            source,
        })?;
        write_atomic(&path, &bytes).map_err(|source| RenderError::Io {
            path: path.clone(),
            source,
        })?;
        append_line(
            &stats,
            &serde_json::to_string(&record).expect("records serialize"),
        )
        .map_err(|source| RenderError::Io {
            path: stats.clone(),
            source,
        })?;
        overall.inc(1);
        let line = format!(
            "frame {frame} ({}/{}): {:.2} s, {:.2} Mrays/s, {} splits -> {}",
            i + 1,
            frames.len(),
            record.seconds,
            record.mrays_per_s,
            record.counters.splits,
            path.display()
        );
        if terminal {
            multi.println(line).ok();
        } else {
            eprintln!("{line}");
        }
        summary.records.push(record);
        summary.written.push(path);
    }
    frame_bar.finish_and_clear();
    overall.finish_and_clear();
    eprint!("{}", summary_table(&summary.records));
    Ok(summary)
}

/// Appends one line in a single write (O_APPEND), so concurrent writers do not interleave.
fn append_line(path: &Path, line: &str) -> std::io::Result<()> {
    let mut f = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(path)?;
    f.write_all(format!("{line}\n").as_bytes())
}

/// The end-of-run table: totals, the share of monochromatic rays, splits per camera ray.
pub fn summary_table(records: &[FrameRecord]) -> String {
    let mut t = Counters::default();
    let mut secs = 0.0;
    for r in records {
        t += r.counters;
        secs += r.seconds;
    }
    let pct = |a: u64, b: u64| {
        if b == 0 {
            0.0
        } else {
            100.0 * a as f64 / b as f64
        }
    };
    let ratio = |a: u64, b: u64| if b == 0 { 0.0 } else { a as f64 / b as f64 };
    format!(
        "\n{:<28}{:>14}\n{:<28}{:>14.2}\n{:<28}{:>14.2}\n{:<28}{:>14}\n{:<28}{:>14}\n{:<28}{:>14}\n\
         {:<28}{:>14}\n{:<28}{:>13.1}%\n{:<28}{:>14.3}\n{:<28}{:>14}\n{:<28}{:>14}\n{:<28}{:>14}\n",
        "frames",
        records.len(),
        "seconds (tracing)",
        secs,
        "Mrays/s",
        t.rays as f64 / secs.max(1e-9) / 1e6,
        "camera rays",
        t.camera_rays,
        "rays (all kinds)",
        t.rays,
        "splits",
        t.splits,
        "monochromatic rays created",
        t.mono_rays,
        "rays that were monochromatic",
        pct(t.mono_casts, t.rays),
        "splits per camera ray",
        ratio(t.splits, t.camera_rays),
        "total internal reflections",
        t.tir,
        "cut (depth / weight)",
        format!("{} / {}", t.cut_depth, t.cut_weight),
        "NaN samples",
        t.nan_samples,
    )
}
