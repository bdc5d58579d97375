//! Wavefront OBJ meshes: `v` and `f` records (polygons fan-triangulated, `v/vt/vn` and
//! negative indices accepted); everything else is ignored. Errors name the line.

use std::path::Path;

use crate::shapes::{Mesh, MeshFileError};
use glam::Vec3;

/// Reads an OBJ file into a mesh; each face becomes one facet.
pub fn load_obj(path: &Path) -> Result<Mesh, MeshFileError> {
    let name = path.display().to_string();
    let text = crate::input::read_text(path, crate::input::MAX_MESH_BYTES, "mesh file").map_err(
        |source| MeshFileError::Io {
            path: name.clone(),
            source,
        },
    )?;
    parse_obj(&text, &name)
}

/// What is wrong with a mesh that is to be a refracting solid, for warnings: an open
/// surface (edges that bound one face only: a ray entering it may never leave), and a
/// closed one whose faces point inward (negative volume: inside and outside swapped, so
/// every refraction goes the wrong way). `name` names the file.
pub fn solid_warnings(mesh: &Mesh, name: &str) -> Vec<String> {
    let mut edges = std::collections::HashSet::new();
    for t in &mesh.triangles {
        for k in 0..3 {
            edges.insert((t[k], t[(k + 1) % 3]));
        }
    }
    let open = edges
        .iter()
        .filter(|(a, b)| !edges.contains(&(*b, *a)))
        .count();
    if open > 0 {
        return vec![format!(
            "{name}: the mesh is open: {open} edges bound only one face, so light may enter \
             the solid and never leave it (close the mesh, or orient its faces alike)"
        )];
    }
    if mesh.volume() < 0.0 {
        return vec![format!(
            "{name}: the mesh is inside out: its faces point inward (its volume is \
             negative), so inside and outside are swapped (reverse each face's vertex order)"
        )];
    }
    Vec::new()
}

/// Parses OBJ text; `name` is used in error messages.
pub fn parse_obj(text: &str, name: &str) -> Result<Mesh, MeshFileError> {
    let mut mesh = Mesh::default();
    let err = |line: usize, what: String| MeshFileError::Syntax {
        path: name.to_string(),
        line,
        what,
    };
    for (ln, raw) in text.lines().enumerate() {
        let line = ln + 1;
        let mut it = raw.split_whitespace();
        match it.next() {
            Some("v") => {
                let c: Vec<f32> = it
                    .take(3)
                    .map(|s| s.parse::<f32>())
                    .collect::<Result<_, _>>()
                    .map_err(|e| err(line, format!("bad vertex coordinate: {e}")))?;
                if c.len() != 3 || c.iter().any(|v| !v.is_finite()) {
                    return Err(err(line, "a vertex needs three finite coordinates".into()));
                }
                mesh.positions.push(Vec3::new(c[0], c[1], c[2]));
            }
            Some("f") => {
                let n = mesh.positions.len() as i64;
                let ids: Vec<u32> = it
                    .map(|s| {
                        let first = s.split('/').next().unwrap_or("");
                        let i: i64 = first
                            .parse()
                            .map_err(|_| err(line, format!("bad vertex index {s:?}")))?;
                        let k = if i < 0 { n + i } else { i - 1 };
                        if k < 0 || k >= n {
                            return Err(err(line, format!("vertex index {i} out of range")));
                        }
                        Ok(k as u32)
                    })
                    .collect::<Result<_, _>>()?;
                if ids.len() < 3 {
                    return Err(err(line, "a face needs at least three vertices".into()));
                }
                let facet = mesh.facets.last().map_or(0, |f| f + 1);
                for k in 1..ids.len() - 1 {
                    mesh.triangles.push([ids[0], ids[k], ids[k + 1]]);
                    mesh.facets.push(facet);
                }
            }
            _ => {}
        }
    }
    if mesh.triangles.is_empty() {
        return Err(MeshFileError::Shape {
            path: name.to_string(),
            what: "the file has no faces",
        });
    }
    Ok(mesh)
}
