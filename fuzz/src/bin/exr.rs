//! Fuzz target: bytes as an EXR file, read as a frame (as `preview`, `sheet` and `movie`
//! read them, and the header alone as they sort frames by sequence) and as an environment
//! map.
#![forbid(unsafe_code)]

fn main() {
    afl::fuzz!(|data: &[u8]| {
        let path = gemfire_fuzz::scratch("frame.exr", data);
        if let Ok(film) = gemfire::output::film::Film::read_exr(&path) {
            let _ = gemfire::output::preview::tonemap(&film, 0.0);
        }
        let _ = gemfire::output::report::sequence_of(&path);
        let _ = gemfire::output::movie::stored_fps(&path);
        if let Ok((w, h, texels)) = gemfire::scene::environment::read_exr(&path) {
            let _ = gemfire::scene::environment::Environment::from_texels(w, h, texels, 1.0, 0.0);
        }
    });
}
