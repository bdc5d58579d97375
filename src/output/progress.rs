//! Progress a farm log can read: timestamped plain lines, and a frame's live figures.
//!
//! A farm task's stderr is a file, where indicatif's bars are hidden, so a long frame would
//! be silent until it ends. Every plain line a render prints carries a UTC timestamp, and a
//! ticker thread prints a progress line (tiles, elapsed, ETA, Mrays/s) at a fixed interval
//! while a frame renders, however long its tiles take.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::time::{Duration, Instant, SystemTime};

/// The environment variable that sets the progress interval in seconds (default 10). A
/// testing and tuning knob, not a user setting.
pub const INTERVAL_VAR: &str = "GEMFIRE_PROGRESS_SECONDS";

/// The progress interval: [`INTERVAL_VAR`] if it holds a positive number of seconds, else
/// 10 s. A bad value falls back to the default rather than failing a render.
pub fn interval() -> Duration {
    std::env::var(INTERVAL_VAR)
        .ok()
        .and_then(|v| v.trim().parse::<f64>().ok())
        .filter(|s| s.is_finite() && *s > 0.0 && *s < 1e6)
        .map_or(Duration::from_secs(10), Duration::from_secs_f64)
}

/// The current UTC time as `2026-12-14T01:02:03Z`.
pub fn stamp() -> String {
    humantime::format_rfc3339_seconds(SystemTime::now()).to_string()
}

/// `line` prefixed with the current timestamp.
pub fn stamped(line: &str) -> String {
    format!("{} {line}", stamp())
}

/// The live figures of the frame being rendered, updated by the render threads.
pub struct FrameProgress {
    /// Frame number.
    pub frame: u32,
    /// Tiles in the frame.
    pub tiles: u64,
    /// Tiles finished.
    pub done: AtomicU64,
    /// Rays cast by the finished tiles.
    pub rays: AtomicU64,
    /// When the frame started (posing and building included).
    pub start: Instant,
}

impl FrameProgress {
    /// A frame of `tiles` tiles starting now.
    pub fn new(frame: u32, tiles: u64) -> FrameProgress {
        FrameProgress {
            frame,
            tiles,
            done: AtomicU64::new(0),
            rays: AtomicU64::new(0),
            start: Instant::now(),
        }
    }

    /// Records a finished tile and its rays.
    pub fn tile_done(&self, rays: u64) {
        self.rays.fetch_add(rays, Ordering::Relaxed);
        self.done.fetch_add(1, Ordering::Relaxed);
    }

    /// Million rays per second over the finished tiles so far.
    pub fn mrays_per_s(&self) -> f64 {
        let secs = self.start.elapsed().as_secs_f64().max(1e-9);
        self.rays.load(Ordering::Relaxed) as f64 / secs / 1e6
    }

    /// The progress line: `progress frame 3: 12/40 tiles, 31 s elapsed, ETA 72 s,
    /// 4.21 Mrays/s`. The ETA extrapolates the finished tiles' pace; before the first tile
    /// it is unknown.
    pub fn line(&self) -> String {
        let done = self.done.load(Ordering::Relaxed);
        let elapsed = self.start.elapsed().as_secs_f64();
        let eta = if done == 0 {
            "?".to_string()
        } else {
            format!(
                "{:.0} s",
                elapsed * (self.tiles.saturating_sub(done)) as f64 / done as f64
            )
        };
        format!(
            "progress frame {}: {done}/{} tiles, {elapsed:.0} s elapsed, ETA {eta}, {:.2} Mrays/s",
            self.frame,
            self.tiles,
            self.mrays_per_s()
        )
    }

    /// Prints a stamped progress line to stderr every `every` until `done` is signalled
    /// (a message or its sender dropped): run on its own thread beside the render.
    pub fn tick(&self, every: Duration, done: Receiver<()>) {
        while let Err(RecvTimeoutError::Timeout) = done.recv_timeout(every) {
            eprintln!("{}", stamped(&self.line()));
        }
    }
}
