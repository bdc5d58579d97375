//! The film: per-pixel linear sRGB, alpha and split counts, and its OpenEXR file.
//!
//! A frame is written after its render completes (the exr crate is kept single-threaded so
//! it does not start its own pool beside rayon's), to a temporary file in the output
//! directory that is synced and then renamed into place: a frame's final name only ever
//! holds a complete file.

use std::fs::File;
use std::io::{Cursor, Write};
use std::path::{Path, PathBuf};

use exr::prelude::*;

use crate::colour::SRGB_CHROMATICITIES;

/// A rendered frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Film {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Linear sRGB and coverage, row-major from the top-left.
    pub rgba: Vec<[f32; 4]>,
    /// Split events per camera sample in each pixel.
    pub splits: Vec<f32>,
    /// Ray casts per camera sample in each pixel (every kind): the price of the pixel.
    pub rays: Vec<f32>,
}

impl Film {
    /// A black film.
    pub fn new(width: u32, height: u32) -> Film {
        let n = (width * height) as usize;
        Film {
            width,
            height,
            rgba: vec![[0.0; 4]; n],
            splits: vec![0.0; n],
            rays: vec![0.0; n],
        }
    }

    /// Encodes the film as an OpenEXR file in memory: channels A, B, G, R (linear sRGB,
    /// sRGB chromaticities), `splits` and `rays`, 32-bit float, ZIP compression.
    pub fn encode_exr(&self) -> std::result::Result<Vec<u8>, exr::error::Error> {
        let chan = |name: &str, k: usize| {
            AnyChannel::new(
                name,
                FlatSamples::F32(self.rgba.iter().map(|p| p[k]).collect()),
            )
        };
        let channels = AnyChannels::sort(SmallVec::from_vec(vec![
            chan("R", 0),
            chan("G", 1),
            chan("B", 2),
            chan("A", 3),
            AnyChannel::new("splits", FlatSamples::F32(self.splits.clone())),
            AnyChannel::new("rays", FlatSamples::F32(self.rays.clone())),
        ]));
        let layer = Layer::new(
            (self.width as usize, self.height as usize),
            LayerAttributes::default(),
            Encoding::SMALL_LOSSLESS,
            channels,
        );
        let mut image = Image::from_layer(layer);
        let [r, g, b, w] = SRGB_CHROMATICITIES.map(|(x, y)| Vec2(x, y));
        image.attributes.chromaticities = Some(attribute::Chromaticities {
            red: r,
            green: g,
            blue: b,
            white: w,
        });
        let mut buf = Vec::new();
        image
            .write()
            .non_parallel()
            .to_buffered(Cursor::new(&mut buf))?;
        Ok(buf)
    }

    /// Reads a file written by [`Film::encode_exr`] (or any EXR with R, G, B and optionally
    /// A, `splits` and `rays`).
    pub fn read_exr(path: &Path) -> std::result::Result<Film, exr::error::Error> {
        let image = read()
            .no_deep_data()
            .largest_resolution_level()
            .all_channels()
            .first_valid_layer()
            .all_attributes()
            .non_parallel()
            .from_file(path)?;
        let layer = image.layer_data;
        let (w, h) = (layer.size.0 as u32, layer.size.1 as u32);
        let mut film = Film::new(w, h);
        for ch in &layer.channel_data.list {
            let values: Vec<f32> = ch.sample_data.values_as_f32().collect();
            let name = ch.name.to_string();
            match name.as_str() {
                "R" | "G" | "B" | "A" => {
                    let k = "RGBA".find(&name).unwrap_or(0);
                    for (p, v) in film.rgba.iter_mut().zip(values) {
                        p[k] = v;
                    }
                }
                "splits" => film.splits = values,
                "rays" => film.rays = values,
                _ => {}
            }
        }
        Ok(film)
    }
}

/// This machine's host name (for temporary file names that farm tasks can tell apart).
pub fn host_name() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|h| h.trim().replace(['/', '.'], "_"))
        .ok()
        .filter(|h| !h.is_empty())
        .unwrap_or_else(|| "host".into())
}

/// The temporary name a file is written under before it is renamed into place:
/// `.<name>.<host>.<pid>.tmp` in the same directory.
pub fn temp_path(final_path: &Path) -> PathBuf {
    let name = final_path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    final_path.with_file_name(format!(
        ".{name}.{}.{}.tmp",
        host_name(),
        std::process::id()
    ))
}

/// Whether `file_name` is a temporary file of `final_name` (any host, any process).
pub fn is_temp_of(file_name: &str, final_name: &str) -> bool {
    file_name.starts_with(&format!(".{final_name}.")) && file_name.ends_with(".tmp")
}

/// Whether a temporary file was left by a process that is gone: one of this host whose
/// process no longer runs, or any older than a day (its owner on another host is surely
/// dead by then).
pub fn is_stale_temp(path: &Path) -> bool {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let parts: Vec<&str> = name.trim_end_matches(".tmp").rsplitn(3, '.').collect();
    if let [pid, host, _] = parts.as_slice() {
        if *host == host_name() {
            if let Ok(pid) = pid.parse::<u32>() {
                return pid != std::process::id() && !Path::new(&format!("/proc/{pid}")).exists();
            }
        }
    }
    std::fs::metadata(path)
        .and_then(|m| m.modified())
        .ok()
        .and_then(|t| t.elapsed().ok())
        .is_some_and(|age| age.as_secs() > 24 * 3600)
}

/// Whether `path` holds a complete frame of `width` × `height`: it opens and its pixels read.
pub fn is_complete_frame(path: &Path, width: u32, height: u32) -> bool {
    Film::read_exr(path).is_ok_and(|f| f.width == width && f.height == height)
}

/// Creates `path` with `bytes` and waits until they are on disk.
pub fn write_synced(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let mut f = File::create(path)?;
    f.write_all(bytes)?;
    f.sync_all()
}

/// Writes `bytes` to `path` atomically: a temporary file in the same directory, synced,
/// then renamed. On failure the temporary file is removed.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let tmp = temp_path(path);
    let result = write_synced(&tmp, bytes).and_then(|()| std::fs::rename(&tmp, path));
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// The file name of `frame` under `pattern`: the first run of `#` becomes the frame number
/// zero-padded to the run's length (`turntable.####.exr` → `turntable.0007.exr`).
pub fn frame_file_name(pattern: &str, frame: u32) -> String {
    let Some(start) = pattern.find('#') else {
        return format!("{pattern}{frame}");
    };
    let len = pattern[start..].chars().take_while(|&c| c == '#').count();
    format!(
        "{}{:0len$}{}",
        &pattern[..start],
        frame,
        &pattern[start + len..]
    )
}
