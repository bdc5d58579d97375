//! Fuzz target: bytes as a `.stats.jsonl` file through the reader and every report format
//! of `gemfire stats`.
#![forbid(unsafe_code)]

use gemfire::output::stats;

fn main() {
    afl::fuzz!(|data: &[u8]| {
        let path = gemfire_fuzz::scratch("run.stats.jsonl", data);
        if let Ok(seqs) = stats::read_sequences(&path, |_| {}) {
            for f in [
                stats::Format::Table,
                stats::Format::Csv,
                stats::Format::Json,
            ] {
                let _ = stats::report_sequences(&seqs, f);
            }
        }
    });
}
