//! Fuzz target: GemCAD `.asc` bytes through decoding, the parser and the exact half-space
//! build of the stone.
#![forbid(unsafe_code)]

use gemfire::shapes::asc;

fn main() {
    afl::fuzz!(|data: &[u8]| {
        let text = asc::decode(data);
        if let Ok(design) = asc::parse(&text, "<fuzz>") {
            let _ = asc::build(&design, "<fuzz>");
        }
    });
}
