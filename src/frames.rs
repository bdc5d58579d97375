//! Choosing frames: frame lists, Blender-style ranges, shards and chunks of a farm task.
//!
//! A list is comma-separated items, each `N`, `A-B` (inclusive) or `A-BxS` (every S-th
//! frame from A to B). Frames are rendered once each, in increasing order. A shard `K/N`
//! takes every N-th frame of the selection starting at the K-th (so
//! `--shard $SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT` works); with `--chunk C` the
//! selection is first cut into runs of C consecutive frames (the last one shorter) and the
//! shard takes every N-th run instead. Either way every selected frame belongs to exactly
//! one shard.
//!
//! Every range is checked against the sequence before it is expanded, so a list like
//! `0-4294967295` is refused at once instead of being materialised; the selection is never
//! larger than the sequence (itself bounded by [`crate::limits::MAX_FRAMES`]).

use thiserror::Error;

/// A frame-selection error; the message quotes the offending text.
#[derive(Debug, Error, Clone, PartialEq, Eq)]
pub enum FrameError {
    /// Malformed list.
    #[error("invalid frame list {list:?}: {why} in {item:?}")]
    Syntax {
        /// The whole list.
        list: String,
        /// The item at fault.
        item: String,
        /// What is wrong.
        why: &'static str,
    },
    /// A frame outside the sequence.
    #[error("frame {frame} is outside the sequence (frames 0–{last})")]
    OutOfRange {
        /// The frame.
        frame: u32,
        /// The last frame of the sequence.
        last: u32,
    },
    /// A malformed shard.
    #[error("invalid shard {0:?}: expected K/N with 0 ≤ K < N")]
    Shard(String),
    /// A zero chunk or step.
    #[error("{0} must be at least 1")]
    Zero(&'static str),
    /// `-e` before `-s`.
    #[error("--end {end} is before --start {start}")]
    Order {
        /// The first frame.
        start: u32,
        /// The last frame.
        end: u32,
    },
}

/// Parses a frame list like `0-47x2,50,60-70` of a sequence of `count` frames into sorted,
/// distinct frames; a frame at or past `count` is an error, found before any range is
/// expanded.
pub fn parse_frame_list(list: &str, count: u32) -> Result<Vec<u32>, FrameError> {
    let err = |item: &str, why| FrameError::Syntax {
        list: list.to_string(),
        item: item.to_string(),
        why,
    };
    if list.trim().is_empty() {
        return Err(err(list, "empty list"));
    }
    let num = |s: &str, item: &str| -> Result<u32, FrameError> {
        let s = s.trim();
        if s.is_empty() {
            return Err(err(item, "missing number"));
        }
        if !s.bytes().all(|b| b.is_ascii_digit()) {
            return Err(err(item, "not a non-negative whole number"));
        }
        s.parse().map_err(|_| err(item, "number too large"))
    };
    let mut out = Vec::new();
    for item in list.split(',') {
        if item.trim().is_empty() {
            return Err(err(item, "empty item"));
        }
        let (range, step) = match item.split_once(['x', 'X']) {
            Some((r, s)) => (r, num(s, item)?),
            None => (item, 1),
        };
        if step == 0 {
            return Err(err(item, "step must be at least 1"));
        }
        let (a, b) = match range.split_once('-') {
            Some((a, b)) => (num(a, item)?, num(b, item)?),
            None => {
                if item.contains(['x', 'X']) {
                    return Err(err(item, "a step needs a range A-B"));
                }
                let n = num(range, item)?;
                (n, n)
            }
        };
        if b < a {
            return Err(err(item, "range end before its start"));
        }
        // The first frame of the item at or past the end of the sequence, if any.
        if let Some(f) = first_at_or_past(a, b, step, count) {
            check_frame(f, count)?;
        }
        out.extend((a..=b).step_by(step as usize));
    }
    out.sort_unstable();
    out.dedup();
    Ok(out)
}

/// The first of the frames a, a + step, … ≤ b that is ≥ count.
fn first_at_or_past(a: u32, b: u32, step: u32, count: u32) -> Option<u32> {
    let f = if a >= count {
        a as u64
    } else {
        a as u64 + (count - a).div_ceil(step) as u64 * step as u64
    };
    (f <= b as u64).then_some(f as u32)
}

/// Checks `frame` is inside a sequence of `count` (≥ 1) frames.
fn check_frame(frame: u32, count: u32) -> Result<(), FrameError> {
    if frame < count {
        Ok(())
    } else {
        Err(FrameError::OutOfRange {
            frame,
            last: count.saturating_sub(1),
        })
    }
}

/// Blender-style `-s START -e END -j STEP` over a sequence of `count` frames (defaults: the
/// whole sequence, step 1), checked before it is expanded.
pub fn frame_range(
    start: Option<u32>,
    end: Option<u32>,
    step: Option<u32>,
    count: u32,
) -> Result<Vec<u32>, FrameError> {
    let start = start.unwrap_or(0);
    let end = end.unwrap_or(count.saturating_sub(1));
    let step = step.unwrap_or(1);
    if step == 0 {
        return Err(FrameError::Zero("--step"));
    }
    if end < start {
        return Err(FrameError::Order { start, end });
    }
    if let Some(f) = first_at_or_past(start, end, step, count) {
        check_frame(f, count)?;
    }
    Ok((start..=end).step_by(step as usize).collect())
}

/// Parses `K/N`.
pub fn parse_shard(s: &str) -> Result<(u32, u32), FrameError> {
    let bad = || FrameError::Shard(s.to_string());
    let (k, n) = s.split_once('/').ok_or_else(bad)?;
    let k: u32 = k.trim().parse().map_err(|_| bad())?;
    let n: u32 = n.trim().parse().map_err(|_| bad())?;
    if n == 0 || k >= n {
        return Err(bad());
    }
    Ok((k, n))
}

/// The frames of shard `k` of `n`: every n-th frame, or every n-th chunk of `chunk`
/// consecutive frames, starting at the k-th.
pub fn shard(selection: &[u32], k: u32, n: u32, chunk: Option<u32>) -> Vec<u32> {
    let c = chunk.unwrap_or(1).max(1) as usize;
    selection
        .chunks(c)
        .enumerate()
        .filter(|(i, _)| *i as u32 % n == k)
        .flat_map(|(_, run)| run.iter().copied())
        .collect()
}
