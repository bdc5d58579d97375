//! Fuzz target: Wavefront OBJ text through the parser and the solid checks `check` warns
//! with.
#![forbid(unsafe_code)]

fn main() {
    afl::fuzz!(|data: &[u8]| {
        let Ok(text) = std::str::from_utf8(data) else {
            return;
        };
        if let Ok(mesh) = gemfire::shapes::obj::parse_obj(text, "<fuzz>") {
            let _ = gemfire::shapes::obj::solid_warnings(&mesh, "<fuzz>");
            let _ = mesh.volume();
        }
    });
}
