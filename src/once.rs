//! Warnings said once per process: a material used outside its data, two objects that
//! overlap. A render (or `check`) meets the same condition frame after frame; the user
//! needs to hear of it once, at the first frame, not in every line of a log.

use std::collections::HashSet;
use std::sync::Mutex;

/// Whether `key` is seen for the first time in this process (and remembers it). Callers
/// prefix their keys with what they warn of, so two kinds of warning never share one.
pub fn first_time(key: String) -> bool {
    static SEEN: Mutex<Option<HashSet<String>>> = Mutex::new(None);
    let mut guard = SEEN.lock().unwrap_or_else(|e| e.into_inner());
    guard.get_or_insert_with(HashSet::new).insert(key)
}
