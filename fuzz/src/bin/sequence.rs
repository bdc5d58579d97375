//! Fuzz target: a sequence file's text through the parser and the whole resolution (every
//! check, the meshes of the built-in shapes, the animation systems at frame 0), as `gemfire
//! check` does. Files a sequence names resolve against an empty directory.
#![forbid(unsafe_code)]

fn main() {
    let base = std::env::temp_dir().join(format!("gemfire-fuzz-empty-{}", std::process::id()));
    let _ = std::fs::create_dir_all(&base);
    afl::fuzz!(|data: &[u8]| {
        let Ok(text) = std::str::from_utf8(data) else {
            return;
        };
        let Ok(spec) = gemfire::scene::sequence::parse(text, "<fuzz>") else {
            return;
        };
        let _ = gemfire::scene::sequence::to_ron(&spec);
        if let Ok(mut scene) = gemfire::scene::resolve::resolve(spec, "<fuzz>", &base) {
            gemfire::scene::animation::run_systems(&mut scene.world, 0.0);
        }
    });
}
