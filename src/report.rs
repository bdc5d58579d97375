//! Pictures for people: contact sheets of a run's frames and false-colour maps of where the
//! splitting cost lands (the `splits` channel), with a small built-in bitmap font for frame
//! numbers and scale labels.

use std::path::{Path, PathBuf};

use crate::film::Film;
use crate::preview::{encode_png, tonemap};

/// An 8-bit RGB canvas.
struct Canvas {
    w: u32,
    h: u32,
    px: Vec<u8>,
}

impl Canvas {
    fn new(w: u32, h: u32, bg: [u8; 3]) -> Canvas {
        Canvas {
            w,
            h,
            px: bg
                .iter()
                .copied()
                .cycle()
                .take((w * h * 3) as usize)
                .collect(),
        }
    }

    fn set(&mut self, x: u32, y: u32, c: [u8; 3]) {
        if x < self.w && y < self.h {
            let i = ((y * self.w + x) * 3) as usize;
            self.px[i..i + 3].copy_from_slice(&c);
        }
    }

    fn fill(&mut self, x: u32, y: u32, w: u32, h: u32, c: [u8; 3]) {
        for yy in y..y + h {
            for xx in x..x + w {
                self.set(xx, yy, c);
            }
        }
    }

    /// Draws `text` with its top-left at (x, y), each font pixel `scale` pixels wide.
    fn text(&mut self, x: u32, y: u32, scale: u32, text: &str, c: [u8; 3]) {
        let mut cx = x;
        for ch in text.chars() {
            if let Some(rows) = glyph(ch) {
                for (ry, row) in rows.iter().enumerate() {
                    for rx in 0..5 {
                        if row & (0b10000 >> rx) != 0 {
                            self.fill(cx + rx * scale, y + ry as u32 * scale, scale, scale, c);
                        }
                    }
                }
            }
            cx += 6 * scale;
        }
    }

    fn write_png(&self, path: &Path) -> Result<(), String> {
        let png =
            encode_png(self.w, self.h, &self.px).map_err(|e| format!("{}: {e}", path.display()))?;
        crate::film::write_atomic(path, &png).map_err(|e| format!("{}: {e}", path.display()))
    }
}

/// Width in pixels of `text` at `scale`.
fn text_width(text: &str, scale: u32) -> u32 {
    (text.chars().count() as u32 * 6).saturating_sub(1) * scale
}

/// 5×7 glyphs for digits and the few characters the labels need.
fn glyph(c: char) -> Option<[u8; 7]> {
    Some(match c {
        '0' => [0x0E, 0x11, 0x13, 0x15, 0x19, 0x11, 0x0E],
        '1' => [0x04, 0x0C, 0x04, 0x04, 0x04, 0x04, 0x0E],
        '2' => [0x0E, 0x11, 0x01, 0x02, 0x04, 0x08, 0x1F],
        '3' => [0x1F, 0x02, 0x04, 0x02, 0x01, 0x11, 0x0E],
        '4' => [0x02, 0x06, 0x0A, 0x12, 0x1F, 0x02, 0x02],
        '5' => [0x1F, 0x10, 0x1E, 0x01, 0x01, 0x11, 0x0E],
        '6' => [0x06, 0x08, 0x10, 0x1E, 0x11, 0x11, 0x0E],
        '7' => [0x1F, 0x01, 0x02, 0x04, 0x08, 0x08, 0x08],
        '8' => [0x0E, 0x11, 0x11, 0x0E, 0x11, 0x11, 0x0E],
        '9' => [0x0E, 0x11, 0x11, 0x0F, 0x01, 0x02, 0x0C],
        '.' => [0, 0, 0, 0, 0, 0x0C, 0x0C],
        '-' => [0, 0, 0, 0x1F, 0, 0, 0],
        '/' => [0x01, 0x01, 0x02, 0x04, 0x08, 0x10, 0x10],
        's' => [0, 0, 0x0E, 0x10, 0x0E, 0x01, 0x1E],
        'p' => [0, 0, 0x1E, 0x11, 0x1E, 0x10, 0x10],
        'l' => [0x0C, 0x04, 0x04, 0x04, 0x04, 0x04, 0x0E],
        'i' => [0x04, 0, 0x0C, 0x04, 0x04, 0x04, 0x0E],
        't' => [0x08, 0x08, 0x1C, 0x08, 0x08, 0x09, 0x06],
        'r' => [0, 0, 0x16, 0x19, 0x10, 0x10, 0x10],
        'a' => [0, 0, 0x0E, 0x01, 0x0F, 0x11, 0x0F],
        'y' => [0, 0, 0x11, 0x11, 0x0F, 0x01, 0x0E],
        ' ' => [0; 7],
        _ => return None,
    })
}

/// The frame number in a file name: the last run of digits (`turntable.0007.exr` → 7).
fn frame_number(name: &str) -> Option<u32> {
    let stem = name.strip_suffix(".exr")?;
    let digits: String = stem
        .chars()
        .rev()
        .skip_while(|c| !c.is_ascii_digit())
        .take_while(|c| c.is_ascii_digit())
        .collect();
    digits.chars().rev().collect::<String>().parse().ok()
}

/// Box-filters 8-bit RGB pixels down to `tw` × `th`.
fn downscale(rgb: &[u8], w: u32, h: u32, tw: u32, th: u32) -> Vec<u8> {
    let mut out = vec![0u8; (tw * th * 3) as usize];
    for ty in 0..th {
        for tx in 0..tw {
            let (x0, x1) = (tx * w / tw, ((tx + 1) * w / tw).max(tx * w / tw + 1).min(w));
            let (y0, y1) = (ty * h / th, ((ty + 1) * h / th).max(ty * h / th + 1).min(h));
            let mut acc = [0u32; 3];
            for y in y0..y1 {
                for x in x0..x1 {
                    let i = ((y * w + x) * 3) as usize;
                    for k in 0..3 {
                        acc[k] += rgb[i + k] as u32;
                    }
                }
            }
            let n = (x1 - x0) * (y1 - y0);
            let o = ((ty * tw + tx) * 3) as usize;
            for k in 0..3 {
                out[o + k] = (acc[k] / n) as u8;
            }
        }
    }
    out
}

/// Assembles every EXR frame in `dir` (sorted by frame number) into one PNG grid with each
/// frame's number under it. Returns the number of frames.
pub fn contact_sheet(
    dir: &Path,
    out: &Path,
    columns: u32,
    thumb_w: u32,
    exposure: f32,
) -> Result<usize, String> {
    let mut frames: Vec<(u32, PathBuf)> = std::fs::read_dir(dir)
        .map_err(|e| format!("{}: {e}", dir.display()))?
        .filter_map(|e| {
            let p = e.ok()?.path();
            let name = p.file_name()?.to_string_lossy().into_owned();
            if name.starts_with('.') {
                return None;
            }
            Some((frame_number(&name)?, p))
        })
        .collect();
    frames.sort();
    if frames.is_empty() {
        return Err(format!("{}: no EXR frames", dir.display()));
    }
    let films: Vec<(u32, Film)> = frames
        .iter()
        .map(|(n, p)| {
            Film::read_exr(p)
                .map(|f| (*n, f))
                .map_err(|e| format!("{}: {e}", p.display()))
        })
        .collect::<Result<_, _>>()?;
    let (fw, fh) = (films[0].1.width, films[0].1.height);
    let thumb_h = (thumb_w * fh / fw).max(1);
    let (pad, label) = (6, 18);
    let cols = columns.min(films.len() as u32);
    let rows = (films.len() as u32).div_ceil(cols);
    let mut c = Canvas::new(
        pad + cols * (thumb_w + pad),
        pad + rows * (thumb_h + label + pad),
        [24, 24, 24],
    );
    for (i, (n, film)) in films.iter().enumerate() {
        let (col, row) = (i as u32 % cols, i as u32 / cols);
        let (x0, y0) = (
            pad + col * (thumb_w + pad),
            pad + row * (thumb_h + label + pad),
        );
        let small = downscale(
            &tonemap(film, exposure),
            film.width,
            film.height,
            thumb_w,
            thumb_h,
        );
        for y in 0..thumb_h {
            for x in 0..thumb_w {
                let i = ((y * thumb_w + x) * 3) as usize;
                c.set(x0 + x, y0 + y, [small[i], small[i + 1], small[i + 2]]);
            }
        }
        let text = n.to_string();
        c.text(
            x0 + (thumb_w - text_width(&text, 2)) / 2,
            y0 + thumb_h + 2,
            2,
            &text,
            [230, 230, 230],
        );
    }
    c.write_png(out)?;
    Ok(films.len())
}

/// A perceptual dark-to-bright colour ramp (black, purple, red, orange, yellow, white).
fn ramp(t: f32) -> [u8; 3] {
    const STOPS: [[f32; 3]; 6] = [
        [0.0, 0.0, 0.02],
        [0.26, 0.04, 0.41],
        [0.73, 0.22, 0.33],
        [0.98, 0.55, 0.04],
        [0.99, 0.91, 0.32],
        [1.0, 1.0, 1.0],
    ];
    let x = t.clamp(0.0, 1.0) * (STOPS.len() - 1) as f32;
    let i = (x as usize).min(STOPS.len() - 2);
    let f = x - i as f32;
    let c = |k: usize| ((STOPS[i][k] + f * (STOPS[i + 1][k] - STOPS[i][k])) * 255.0 + 0.5) as u8;
    [c(0), c(1), c(2)]
}

/// The per-pixel cost channels a heat map can show.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum CostChannel {
    /// Split events per camera sample: where the splitting happens.
    Splits,
    /// Ray casts per camera sample: what each pixel cost.
    Rays,
}

/// Writes a cost channel of `frame` as a false-colour PNG with a scale bar labelled from 0
/// to the frame's maximum (per camera sample). Returns that maximum.
pub fn heatmap(frame: &Path, out: &Path, channel: CostChannel) -> Result<f32, String> {
    let film = Film::read_exr(frame).map_err(|e| format!("{}: {e}", frame.display()))?;
    let (values, label) = match channel {
        CostChannel::Splits => (&film.splits, "splits/spp"),
        CostChannel::Rays => (&film.rays, "rays/spp"),
    };
    if values.len() != (film.width * film.height) as usize {
        return Err(format!("{}: no {label} channel", frame.display()));
    }
    let max = values.iter().copied().fold(0.0f32, f32::max);
    let scale = if max > 0.0 { 1.0 / max } else { 0.0 };
    let bar_w = 24;
    let label_w = text_width(&format!("{max:.2}"), 2).max(text_width(label, 1)) + 12;
    let margin = 16;
    let (w, h) = (film.width, film.height.max(80));
    let mut c = Canvas::new(w + margin + bar_w + label_w, h + 2 * margin, [16, 16, 16]);
    for y in 0..film.height {
        for x in 0..film.width {
            let v = values[(y * film.width + x) as usize];
            c.set(x, y + margin, ramp(v * scale));
        }
    }
    let bx = w + margin;
    for y in 0..h {
        let col = ramp(1.0 - y as f32 / (h - 1) as f32);
        c.fill(bx, y + margin, bar_w, 1, col);
    }
    let lx = bx + bar_w + 6;
    let white = [230, 230, 230];
    c.text(lx, margin, 2, &format!("{max:.2}"), white);
    c.text(
        lx,
        margin + h / 2 - 7,
        2,
        &format!("{:.2}", max / 2.0),
        white,
    );
    c.text(lx, margin + h - 14, 2, "0", white);
    c.text(bx, 4, 1, label, white);
    c.write_png(out)?;
    Ok(max)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_numbers_come_from_the_last_digit_run() {
        assert_eq!(frame_number("turntable.0007.exr"), Some(7));
        assert_eq!(frame_number("hd2.0120.exr"), Some(120));
        assert_eq!(frame_number("notes.txt"), None);
    }

    #[test]
    fn every_label_character_has_a_glyph() {
        for ch in "0123456789.-/splits rays".chars() {
            assert!(glyph(ch).is_some(), "{ch}");
        }
    }
}
