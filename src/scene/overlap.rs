//! Overlapping objects: the tracer's media model has no nesting (a ray is inside at most one
//! object), so two solids that interpenetrate render wrongly without any error. This finds,
//! in a posed world, the pairs of convex objects (those built from half-spaces: every cut,
//! crystal form, GemCAD design and slab) whose interiors overlap by more than a small
//! tolerance, so that the render can say so. Objects that only touch (a stone resting on a
//! table) do not count.
//!
//! The test is the separating-axis theorem: two convex polytopes are apart exactly when
//! their projections on some axis do not overlap, and it suffices to try the face normals
//! of both and the cross products of an edge direction of each. The least overlap of the
//! projections over those axes is how deep they interpenetrate.

use glam::Vec3;

use crate::scene::components::{Gem, Name, SpawnOrder, Transform};
use crate::shapes::Mesh;

/// The depth of overlap that counts, relative to the larger object's bounding radius.
const TOLERANCE: f32 = 1e-4;

/// A convex object in world space.
struct Solid {
    name: String,
    /// Outward unit normals.
    normals: Vec<Vec3>,
    /// Distinct unit edge directions.
    edges: Vec<Vec3>,
    vertices: Vec<Vec3>,
    centre: Vec3,
    radius: f32,
}

/// At most this many edge-pair axes are tried for one pair of objects (two brilliants,
/// 225 edge directions each, take about 51 000); beyond it only the face normals are
/// (which may call a pair that only nearly touches overlapping).
const MAX_EDGE_AXES: usize = 1 << 18;

impl Solid {
    fn new(name: String, mesh: &Mesh, t: &Transform) -> Option<Solid> {
        if mesh.planes.is_empty() {
            return None;
        }
        let m = t.matrix();
        let normals = mesh
            .planes
            .iter()
            .map(|&(n, _)| (t.rotation * n).normalize())
            .collect();
        let vertices: Vec<Vec3> = mesh
            .positions
            .iter()
            .map(|&p| m.transform_point3(p))
            .collect();
        // Edge directions up to sign, rounded to merge the parallel ones.
        let mut edges: Vec<([i32; 3], Vec3)> = mesh
            .triangles
            .iter()
            .flat_map(|&[a, b, c]| [(a, b), (b, c), (c, a)])
            .filter_map(|(a, b)| {
                let d = (vertices[b as usize] - vertices[a as usize]).try_normalize()?;
                let d = if (d.x, d.y, d.z) < (0.0, 0.0, 0.0) {
                    -d
                } else {
                    d
                };
                Some(((d * 1e5).round().as_ivec3().to_array(), d))
            })
            .collect();
        edges.sort_unstable_by_key(|e| e.0);
        edges.dedup_by_key(|e| e.0);
        let (lo, hi) = vertices
            .iter()
            .fold((Vec3::MAX, Vec3::MIN), |(lo, hi), &v| {
                (lo.min(v), hi.max(v))
            });
        let centre = 0.5 * (lo + hi);
        let radius = vertices
            .iter()
            .map(|v| v.distance(centre))
            .fold(0.0, f32::max);
        Some(Solid {
            name,
            normals,
            edges: edges.into_iter().map(|e| e.1).collect(),
            vertices,
            centre,
            radius,
        })
    }

    /// The solid's extent along unit axis `a`.
    fn span(&self, a: Vec3) -> (f32, f32) {
        self.vertices
            .iter()
            .map(|v| v.dot(a))
            .fold((f32::MAX, f32::MIN), |(lo, hi), x| (lo.min(x), hi.max(x)))
    }
}

/// How deep two convex solids interpenetrate: the least overlap of their projections over
/// the separating-axis candidates (0 or less: apart or touching).
fn depth(a: &Solid, b: &Solid) -> f32 {
    let gap = a.centre.distance(b.centre) - (a.radius + b.radius);
    if gap >= 0.0 {
        return -gap;
    }
    let overlap = |axis: Vec3| {
        let ((a0, a1), (b0, b1)) = (a.span(axis), b.span(axis));
        a1.min(b1) - a0.max(b0)
    };
    let mut least = f32::MAX;
    for &n in a.normals.iter().chain(&b.normals) {
        least = least.min(overlap(n));
        if least <= 0.0 {
            return least;
        }
    }
    if a.edges.len() * b.edges.len() <= MAX_EDGE_AXES {
        for &ea in &a.edges {
            for &eb in &b.edges {
                let c = ea.cross(eb);
                let len2 = c.length_squared();
                if len2 < 1e-8 {
                    // (Nearly) parallel edges: their cross product is no axis to trust, and
                    // the faces they bound have been tried.
                    continue;
                }
                least = least.min(overlap(c / len2.sqrt()));
                if least <= 0.0 {
                    return least;
                }
            }
        }
    }
    least
}

/// Whether two convex solids share interior points deeper than the tolerance.
fn overlap(a: &Solid, b: &Solid) -> bool {
    depth(a, b) > TOLERANCE * a.radius.max(b.radius)
}

/// The names of the pairs of convex objects of a posed world that overlap, in the
/// sequence's order.
pub fn overlapping(world: &hecs::World) -> Vec<(String, String)> {
    let mut q = world.query::<(&Gem, &Transform, &SpawnOrder, &Name)>();
    let mut gems: Vec<_> = q.iter().filter(|g| !g.0.mesh.planes.is_empty()).collect();
    if gems.len() < 2 {
        // One stone (the usual turntable): no pair, and no solid to build each frame.
        return Vec::new();
    }
    gems.sort_by_key(|g| *g.2);
    let solids: Vec<Solid> = gems
        .into_iter()
        .filter_map(|(g, t, _, name)| Solid::new(name.0.clone(), &g.mesh, t))
        .collect();
    let mut pairs = Vec::new();
    for (i, a) in solids.iter().enumerate() {
        for b in &solids[i + 1..] {
            if overlap(a, b) {
                pairs.push((a.name.clone(), b.name.clone()));
            }
        }
    }
    pairs
}

/// Says once per pair and process, naming the first frame it is seen in, that two objects
/// of the posed world overlap. Returns the pairs newly reported.
pub fn warn_overlaps(world: &hecs::World, frame: u32) -> Vec<(String, String)> {
    let new: Vec<_> = overlapping(world)
        .into_iter()
        .filter(|(a, b)| crate::once::first_time(format!("overlap: {a:?} {b:?}")))
        .collect();
    for (a, b) in &new {
        eprintln!(
            "warning: gems {a:?} and {b:?} overlap in frame {frame}; a ray is inside one \
             object at a time (media do not nest), so the render is wrong where they do"
        );
    }
    new
}

/// At most this many frames are posed by `gemfire check` to look for overlaps.
pub const MAX_SCANNED_FRAMES: u32 = 10_000;

/// The frames `gemfire check` poses: every one of a sequence of up to
/// [`MAX_SCANNED_FRAMES`], else that many spread evenly from the first to the last (a
/// render still checks each frame it renders).
pub fn frames_to_scan(frames: u32) -> impl Iterator<Item = u32> {
    let n = frames.min(MAX_SCANNED_FRAMES);
    (0..n).map(move |k| {
        if n == frames {
            k
        } else {
            (k as u64 * (frames as u64 - 1) / (n as u64 - 1)) as u32
        }
    })
}
