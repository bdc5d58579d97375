//! Movies of a run: the frames of one sequence in a directory, in frame order, as an
//! animated GIF or an animated PNG (chosen by the output's extension), or as MP4 or WebM
//! through `ffmpeg` when it is on the PATH.
//!
//! Frames are read, tone-mapped and encoded one at a time, so a long sequence never sits in
//! memory; for MP4 and WebM they are piped to ffmpeg's standard input, so nothing is
//! written outside the movie's own directory. The frame rate defaults to the sequence's own
//! (the `framesPerSecond` attribute gemfire writes in every frame). The movie is written to
//! a temporary file beside its final name and renamed when complete, like the frames
//! ([`crate::signals`]), and SIGINT or SIGTERM stops it between frames leaving nothing.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use crate::input::{open_regular, MAX_EXR_BYTES};
use crate::output::film::Film;
use crate::output::preview::tonemap;
use crate::output::report::{frames_of, warn_skipped, ReportError};
use crate::signals::{remove_stale_temps, TempFile};

/// The frame rates `movie --fps` accepts.
pub const FPS_RANGE: std::ops::RangeInclusive<f32> = 0.1..=240.0;

/// What a movie is written as.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MovieFormat {
    /// Animated GIF (256 colours a frame, quantised with NeuQuant).
    Gif,
    /// Animated PNG (lossless, 8-bit sRGB).
    Apng,
    /// H.264 in MP4, through ffmpeg.
    Mp4,
    /// VP9 in WebM, through ffmpeg.
    Webm,
}

impl MovieFormat {
    /// The format for an output path, by its extension.
    pub fn of(path: &Path) -> Result<MovieFormat, ReportError> {
        let ext = path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase())
            .unwrap_or_default();
        Ok(match ext.as_str() {
            "gif" => MovieFormat::Gif,
            "png" | "apng" => MovieFormat::Apng,
            "mp4" => MovieFormat::Mp4,
            "webm" => MovieFormat::Webm,
            _ => {
                return Err(ReportError::Input(format!(
                    "{}: a movie is .gif, .png (animated PNG), .mp4 or .webm",
                    path.display()
                )))
            }
        })
    }
}

/// The frame rate stored in a gemfire frame (`framesPerSecond`), if any.
pub fn stored_fps(path: &Path) -> Option<f32> {
    let file = open_regular(path, MAX_EXR_BYTES, "EXR frame").ok()?;
    let meta =
        exr::meta::MetaData::read_from_buffered(std::io::BufReader::new(file), false).ok()?;
    let (n, d) = meta.headers.first()?.own_attributes.frames_per_second?;
    (d != 0 && n > 0).then(|| n as f32 / d as f32)
}

/// What a movie was made of.
#[derive(Clone, Debug, PartialEq)]
pub struct MovieSummary {
    /// The sequence.
    pub sequence: String,
    /// Frames written.
    pub frames: usize,
    /// Frames per second.
    pub fps: f32,
    /// The file written.
    pub path: PathBuf,
}

/// Writes the frames of one sequence in `dir` to `out` (format by extension). `fps`
/// defaults to the sequence's own; `exposure` is in stops. A frame that does not read is
/// left out with a warning naming it. The process's stop flag ([`crate::signals`]) is
/// polled before every frame: a stop removes the temporary file (and ends ffmpeg) and
/// returns [`ReportError::Interrupted`].
pub fn movie(
    dir: &Path,
    out: Option<&Path>,
    fps: Option<f32>,
    exposure: f32,
    sequence: Option<&str>,
) -> Result<MovieSummary, ReportError> {
    if !exposure.is_finite() {
        return Err(ReportError::Input(format!(
            "--exposure {exposure} is not a number of stops"
        )));
    }
    let (name, frames) = frames_of(dir, sequence)?;
    let out = out.map_or_else(|| dir.join(format!("{name}.gif")), Path::to_path_buf);
    let format = MovieFormat::of(&out)?;
    let fps = match fps {
        Some(f) => f,
        None => stored_fps(&frames[0].1).unwrap_or(24.0),
    };
    if !FPS_RANGE.contains(&fps) {
        return Err(ReportError::Input(format!(
            "--fps {fps} is out of range: {}–{}",
            FPS_RANGE.start(),
            FPS_RANGE.end()
        )));
    }
    let mut paths: Vec<PathBuf> = frames.iter().map(|(_, p)| p.clone()).collect();
    if format == MovieFormat::Apng {
        // An animated PNG states its frame count before the first frame, so the frames
        // that do not read are found first (a second decode, for this format only).
        paths.retain(|p| match read(p) {
            Ok(_) => true,
            Err(e) => {
                warn_skipped(p, &e);
                false
            }
        });
    }
    // Every frame is read only when its turn comes; the first that reads sets the size.
    let mut queue = paths.into_iter();
    let first = loop {
        interrupted()?;
        let Some(p) = queue.next() else {
            return Err(ReportError::Input(format!(
                "{}: no frame of {name:?} reads",
                dir.display()
            )));
        };
        match read(&p) {
            Ok(f) => break f,
            Err(e) => warn_skipped(&p, &e),
        }
    };
    let (w, h) = (first.width, first.height);
    let count = 1 + queue.len();
    let mut written = 0usize;
    let mut next = {
        let mut cached = Some(first);
        let written = &mut written;
        move || -> Option<Result<Vec<u8>, ReportError>> {
            if let Err(e) = interrupted() {
                return Some(Err(e));
            }
            let film = match cached.take() {
                Some(f) => f,
                None => loop {
                    let p = queue.next()?;
                    match read(&p) {
                        Ok(f) if (f.width, f.height) != (w, h) => {
                            return Some(Err(ReportError::Input(format!(
                                "{}: {}x{} differs from the first frame's {w}x{h}",
                                p.display(),
                                f.width,
                                f.height
                            ))))
                        }
                        Ok(f) => break f,
                        Err(e) => warn_skipped(&p, &e),
                    }
                },
            };
            *written += 1;
            Some(Ok(tonemap(&film, exposure)))
        }
    };
    // Errors from here on name the movie as the user wrote it, not its temporary file.
    clean_stale_temps(&out);
    let tmp = TempFile::beside(&out);
    let file = std::fs::File::create(tmp.path()).map_err(|e| output_error(&out, e))?;
    match format {
        MovieFormat::Gif => write_gif(file, &out, w, h, fps, &mut next),
        MovieFormat::Apng => write_apng(file, &out, w, h, fps, count, &mut next),
        MovieFormat::Mp4 | MovieFormat::Webm => {
            drop(file);
            write_ffmpeg(tmp.path(), &out, format, w, h, fps, &mut next)
        }
    }?;
    tmp.persist(&out).map_err(|e| output_error(&out, e))?;
    Ok(MovieSummary {
        sequence: name,
        frames: written,
        fps,
        path: out,
    })
}

/// [`ReportError::Interrupted`] once a signal asked the process to stop.
fn interrupted() -> Result<(), ReportError> {
    match crate::signals::raised() {
        0 => Ok(()),
        sig => Err(ReportError::Interrupted(sig)),
    }
}

/// Removes the temporary files of `out` that killed runs left beside it.
fn clean_stale_temps(out: &Path) {
    let dir = match out.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let Some(name) = out.file_name() else {
        return;
    };
    for p in remove_stale_temps(dir, &[name.to_string_lossy().into_owned()]) {
        eprintln!(
            "gemfire: removed {} (left by an interrupted run)",
            p.display()
        );
    }
}

fn read(p: &Path) -> Result<Film, ReportError> {
    Film::read_exr(p).map_err(|e| ReportError::Input(format!("{}: {e}", p.display())))
}

type Frames<'a> = dyn FnMut() -> Option<Result<Vec<u8>, ReportError>> + 'a;

fn output_error(path: &Path, e: impl std::fmt::Display) -> ReportError {
    ReportError::Output(format!("{}: {e}", path.display()))
}

/// Encodes the frames into `file`; errors name `path`, the movie's final name.
fn write_gif(
    file: std::fs::File,
    path: &Path,
    w: u32,
    h: u32,
    fps: f32,
    next: &mut Frames,
) -> Result<(), ReportError> {
    let (gw, gh) = (u16::try_from(w), u16::try_from(h));
    let (Ok(gw), Ok(gh)) = (gw, gh) else {
        return Err(ReportError::Input(format!(
            "{w}x{h} frames are too large for a GIF (65535 a side): write a .png or .mp4"
        )));
    };
    let mut enc = gif::Encoder::new(std::io::BufWriter::new(file), gw, gh, &[])
        .map_err(|e| output_error(path, e))?;
    enc.set_repeat(gif::Repeat::Infinite)
        .map_err(|e| output_error(path, e))?;
    // GIF delays are whole hundredths of a second.
    let delay = (100.0 / fps).round().clamp(1.0, u16::MAX as f32) as u16;
    while let Some(rgb) = next() {
        let rgb = rgb?;
        // Speed 10 of NeuQuant's 1–30: a good palette at a modest cost.
        let mut frame = gif::Frame::from_rgb_speed(gw, gh, &rgb, 10);
        frame.delay = delay;
        enc.write_frame(&frame).map_err(|e| output_error(path, e))?;
    }
    let mut inner = enc.into_inner().map_err(|e| output_error(path, e))?;
    inner.flush().map_err(|e| output_error(path, e))?;
    inner
        .get_ref()
        .sync_all()
        .map_err(|e| output_error(path, e))
}

/// Encodes the `count` frames into `file`; errors name `path`, the movie's final name.
fn write_apng(
    file: std::fs::File,
    path: &Path,
    w: u32,
    h: u32,
    fps: f32,
    count: usize,
    next: &mut Frames,
) -> Result<(), ReportError> {
    let mut enc = png::Encoder::new(std::io::BufWriter::new(file), w, h);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    enc.set_source_srgb(png::SrgbRenderingIntent::Perceptual);
    enc.set_animated(count as u32, 0)
        .map_err(|e| output_error(path, e))?;
    // The delay as a fraction: 1000 / (1000 · fps) seconds, exact for whole and tenth fps.
    let den = (fps * 10.0).round().clamp(1.0, u16::MAX as f32) as u16;
    enc.set_frame_delay(10, den)
        .map_err(|e| output_error(path, e))?;
    let mut writer = enc.write_header().map_err(|e| output_error(path, e))?;
    while let Some(rgb) = next() {
        writer
            .write_image_data(&rgb?)
            .map_err(|e| output_error(path, e))?;
    }
    writer.finish().map_err(|e| output_error(path, e))
}

/// Whether `ffmpeg` runs.
pub fn ffmpeg_available() -> bool {
    Command::new("ffmpeg")
        .arg("-version")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

/// Pipes the frames to ffmpeg's standard input as raw 8-bit RGB, which encodes them into
/// `tmp`: nothing is written anywhere else. Errors name `path`, the movie's final name. On a
/// stop or an error ffmpeg is ended and waited for before returning.
fn write_ffmpeg(
    tmp: &Path,
    path: &Path,
    format: MovieFormat,
    w: u32,
    h: u32,
    fps: f32,
    next: &mut Frames,
) -> Result<(), ReportError> {
    if !ffmpeg_available() {
        return Err(ReportError::Output(
            "ffmpeg is not on the PATH: install it (Debian: apt-get install ffmpeg) for .mp4 \
             and .webm, or write a .gif or an animated .png, which need nothing"
                .into(),
        ));
    }
    let codec: &[&str] = match format {
        MovieFormat::Mp4 => &[
            "-c:v", "libx264", "-pix_fmt", "yuv420p", "-crf", "18", "-f", "mp4",
        ],
        _ => &[
            "-c:v",
            "libvpx-vp9",
            "-pix_fmt",
            "yuv420p",
            "-b:v",
            "0",
            "-crf",
            "24",
            "-f",
            "webm",
        ],
    };
    let mut child = Command::new("ffmpeg")
        .args([
            "-loglevel",
            "error",
            "-y",
            "-f",
            "rawvideo",
            "-pix_fmt",
            "rgb24",
        ])
        .arg("-video_size")
        .arg(format!("{w}x{h}"))
        .arg("-framerate")
        .arg(format!("{fps}"))
        .args(["-i", "pipe:0"])
        // yuv420p needs even sizes: pad by one pixel where needed.
        .args(["-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2"])
        .args(codec)
        .arg(tmp)
        .stdin(Stdio::piped())
        .stdout(Stdio::null())
        .spawn()
        .map_err(|e| output_error(path, format!("cannot start ffmpeg: {e}")))?;
    let mut stdin = child.stdin.take().expect("piped stdin");
    let fed = (|| -> Result<(), ReportError> {
        while let Some(rgb) = next() {
            if stdin.write_all(&rgb?).is_err() {
                // ffmpeg stopped reading: its status below says why.
                break;
            }
        }
        Ok(())
    })();
    drop(stdin);
    if fed.is_err() {
        let _ = child.kill();
        let _ = child.wait();
        return fed;
    }
    let status = child.wait().map_err(|e| output_error(path, e))?;
    if status.success() {
        Ok(())
    } else if crate::signals::raised() != 0 {
        // A Ctrl-C reaches ffmpeg too (one process group): the stop, not ffmpeg, failed.
        Err(ReportError::Interrupted(crate::signals::raised()))
    } else {
        Err(ReportError::Output(format!(
            "{}: ffmpeg failed ({status})",
            path.display()
        )))
    }
}
