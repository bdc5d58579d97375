//! Crystal forms: the polyhedra of the paper's Fig. 8 and a quartz crystal for its Fig. 7.
//!
//! Each is convex and built like every faceted shape here, as an intersection of half-spaces
//! ([`crate::shapes::convex_from_planes`]), so its facet planes serve the tracer's convex
//! exits. Sizes are circumradii of the base solid (the untruncated one for the truncated
//! forms), so a form of `radius: 0.5` is about one unit across like the cuts; truncations
//! are the fraction of each edge of the base solid cut away at each of its vertices, with
//! the Archimedean value (all edges of the result equal) as the default.

use std::f64::consts::PI;

use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::shapes::{Plane, ShapeError};

fn half() -> f32 {
    0.5
}
fn one() -> f32 {
    1.0
}
fn third() -> f32 {
    1.0 / 3.0
}
/// The Archimedean truncation of a cube: 1 − 1/√2 of each edge at each corner.
fn cube_archimedean() -> f32 {
    (1.0 - std::f64::consts::FRAC_1_SQRT_2) as f32
}
fn quartz_radius() -> f32 {
    0.25
}
/// The angle between the normal of quartz's rhombohedral faces r{10-11} and z{01-11} and
/// its c axis: tan ρ = (2/√3)·(c/a) with c/a = 1.1000 (α-quartz) gives 51.8°.
fn quartz_termination() -> f32 {
    51.8
}

fn size(field: &'static str, v: f32) -> Result<f64, ShapeError> {
    crate::shapes::positive(field, v)
}

fn fraction(field: &'static str, v: f32) -> Result<f64, ShapeError> {
    crate::shapes::ranges::TRUNCATION.check(field, v)
}

/// Planes with outward normals `dirs` (any length) at distance `d`.
fn faces(dirs: &[DVec3], d: f64, first: u32) -> Vec<Plane> {
    dirs.iter()
        .enumerate()
        .map(|(k, n)| Plane {
            n: n.normalize(),
            d,
            facet: first + k as u32,
        })
        .collect()
}

/// The corners (±1, ±1, ±1) with an even number of minus signs: a regular tetrahedron.
fn tetra_corners() -> Vec<DVec3> {
    vec![
        DVec3::new(1.0, 1.0, 1.0),
        DVec3::new(1.0, -1.0, -1.0),
        DVec3::new(-1.0, 1.0, -1.0),
        DVec3::new(-1.0, -1.0, 1.0),
    ]
}

fn cube_corners() -> Vec<DVec3> {
    let mut v = Vec::new();
    for x in [1.0, -1.0] {
        for y in [1.0, -1.0] {
            for z in [1.0, -1.0] {
                v.push(DVec3::new(x, y, z));
            }
        }
    }
    v
}

fn axes() -> Vec<DVec3> {
    vec![
        DVec3::X,
        -DVec3::X,
        DVec3::Y,
        -DVec3::Y,
        DVec3::Z,
        -DVec3::Z,
    ]
}

/// A regular tetrahedron (vertices at `radius`) with its four corners cut off.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TruncatedTetrahedron {
    /// Circumradius of the tetrahedron.
    pub radius: f32,
    /// Fraction of each edge cut at each end, (0, 0.5); 1/3 is Archimedean.
    pub truncation: f32,
}

impl Default for TruncatedTetrahedron {
    fn default() -> Self {
        TruncatedTetrahedron {
            radius: half(),
            truncation: third(),
        }
    }
}

impl TruncatedTetrahedron {
    /// The half-spaces of the form.
    pub(crate) fn planes(&self) -> Result<Vec<Plane>, ShapeError> {
        let TruncatedTetrahedron { radius, truncation } = self;
        let (r, f) = (
            size("radius", *radius)?,
            fraction("truncation", *truncation)?,
        );
        // Vertices at r along the corner directions; a face opposite each corner at r/3.
        // Along a corner's axis the solid spans from −r/3 to r, and cutting a fraction f
        // of the edges at that corner is cutting at r − f·(4r/3).
        let corners = tetra_corners();
        let mut p = faces(&corners.iter().map(|c| -*c).collect::<Vec<_>>(), r / 3.0, 0);
        p.extend(faces(&corners, r - f * 4.0 * r / 3.0, 4));
        Ok(p)
    }
}

/// A cube (vertices at `radius`) with its eight corners cut off.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TruncatedCube {
    /// Circumradius of the cube.
    pub radius: f32,
    /// Fraction of each edge cut at each end, (0, 0.5); 1 − 1/√2 is Archimedean.
    pub truncation: f32,
}

impl Default for TruncatedCube {
    fn default() -> Self {
        TruncatedCube {
            radius: half(),
            truncation: cube_archimedean(),
        }
    }
}

impl TruncatedCube {
    /// The half-spaces of the form.
    pub(crate) fn planes(&self) -> Result<Vec<Plane>, ShapeError> {
        let TruncatedCube { radius, truncation } = self;
        let (r, f) = (
            size("radius", *radius)?,
            fraction("truncation", *truncation)?,
        );
        // Half-edge h = r/√3; a corner plane cuts each of the corner's edges at f·2h.
        let h = r / 3f64.sqrt();
        let mut p = faces(&axes(), h, 0);
        p.extend(faces(
            &cube_corners(),
            (3.0 * h - f * 2.0 * h) / 3f64.sqrt(),
            6,
        ));
        Ok(p)
    }
}

/// A regular octahedron (vertices at `radius`) with its six corners cut off.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TruncatedOctahedron {
    /// Circumradius of the octahedron.
    pub radius: f32,
    /// Fraction of each edge cut at each end, (0, 0.5); 1/3 is Archimedean.
    pub truncation: f32,
}

impl Default for TruncatedOctahedron {
    fn default() -> Self {
        TruncatedOctahedron {
            radius: half(),
            truncation: third(),
        }
    }
}

impl TruncatedOctahedron {
    /// The half-spaces of the form.
    pub(crate) fn planes(&self) -> Result<Vec<Plane>, ShapeError> {
        let TruncatedOctahedron { radius, truncation } = self;
        let (r, f) = (
            size("radius", *radius)?,
            fraction("truncation", *truncation)?,
        );
        // Faces |x| + |y| + |z| = r; a vertex plane cuts the vertex's edges (length
        // r√2) at f of their length, which is at r(1 − f) along the axis.
        let mut p = faces(&cube_corners(), r / 3f64.sqrt(), 0);
        p.extend(faces(&axes(), r * (1.0 - f), 8));
        Ok(p)
    }
}

/// A regular icosahedron with vertices at `radius`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Icosahedron {
    /// Circumradius.
    pub radius: f32,
}

impl Default for Icosahedron {
    fn default() -> Self {
        Icosahedron { radius: half() }
    }
}

impl Icosahedron {
    /// The half-spaces of the form.
    pub(crate) fn planes(&self) -> Result<Vec<Plane>, ShapeError> {
        let Icosahedron { radius } = self;
        let r = size("radius", *radius)?;
        // Face normals point at the vertices of the dual dodecahedron.
        let phi = (1.0 + 5f64.sqrt()) / 2.0;
        let mut dirs = cube_corners();
        for (a, b) in [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)] {
            dirs.push(DVec3::new(0.0, a / phi, b * phi));
            dirs.push(DVec3::new(a / phi, b * phi, 0.0));
            dirs.push(DVec3::new(a * phi, 0.0, b / phi));
        }
        // Inradius of an icosahedron of circumradius r: r · φ² / √(3(φ² + 1)).
        let inradius = r * phi * phi / (3.0 * (phi * phi + 1.0)).sqrt();
        Ok(faces(&dirs, inradius, 0))
    }
}

/// A hexagonal prism standing on a hexagon, axis along y.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HexPrism {
    /// Circumradius of the hexagon.
    pub radius: f32,
    /// Length along y.
    pub height: f32,
}

impl Default for HexPrism {
    fn default() -> Self {
        HexPrism {
            radius: half(),
            height: one(),
        }
    }
}

impl HexPrism {
    /// The half-spaces of the form.
    pub(crate) fn planes(&self) -> Result<Vec<Plane>, ShapeError> {
        let HexPrism { radius, height } = self;
        let (r, h) = (size("radius", *radius)?, size("height", *height)?);
        let apothem = r * (PI / 6.0).cos();
        let mut p = prism_sides(6, apothem);
        p.push(Plane::through(DVec3::Y, DVec3::Y * h / 2.0, 6));
        p.push(Plane::through(-DVec3::Y, -DVec3::Y * h / 2.0, 7));
        Ok(p)
    }
}

/// A pyramid on a regular octagon, base down, apex up.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OctagonalPyramid {
    /// Circumradius of the octagon.
    pub radius: f32,
    /// Base-to-apex height.
    pub height: f32,
}

impl Default for OctagonalPyramid {
    fn default() -> Self {
        OctagonalPyramid {
            radius: half(),
            height: one(),
        }
    }
}

impl OctagonalPyramid {
    /// The half-spaces of the form.
    pub(crate) fn planes(&self) -> Result<Vec<Plane>, ShapeError> {
        let OctagonalPyramid { radius, height } = self;
        let (r, h) = (size("radius", *radius)?, size("height", *height)?);
        let apothem = r * (PI / 8.0).cos();
        let apex = DVec3::new(0.0, h / 2.0, 0.0);
        let mut p = vec![Plane::through(-DVec3::Y, -apex, 0)];
        for k in 0..8 {
            let phi = PI / 8.0 + k as f64 * PI / 4.0;
            let u = DVec3::new(phi.cos(), 0.0, phi.sin());
            // The side through the base edge at the apothem and the apex.
            let n = DVec3::new(h * u.x, apothem, h * u.z).normalize();
            p.push(Plane::through(n, apex, 1 + k));
        }
        Ok(p)
    }
}

/// A quartz crystal: a hexagonal prism m{10-10} along y terminated at both ends by the
/// six faces of the rhombohedra r and z, each above a prism face.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct QuartzCrystal {
    /// Circumradius of the prism's hexagon.
    pub radius: f32,
    /// Length of the prism body (without the terminations).
    pub length: f32,
    /// Angle between a termination face's normal and the c axis, degrees (51.8 for
    /// quartz).
    pub termination_deg: f32,
}

impl Default for QuartzCrystal {
    fn default() -> Self {
        QuartzCrystal {
            radius: quartz_radius(),
            length: one(),
            termination_deg: quartz_termination(),
        }
    }
}

impl QuartzCrystal {
    /// The half-spaces of the form.
    pub(crate) fn planes(&self) -> Result<Vec<Plane>, ShapeError> {
        let QuartzCrystal {
            radius,
            length,
            termination_deg,
        } = self;
        let (r, l) = (size("radius", *radius)?, size("length", *length)?);
        let rho = crate::shapes::ranges::QUARTZ_TERMINATION
            .check("termination_deg", *termination_deg)?
            .to_radians();
        let apothem = r * (PI / 6.0).cos();
        let mut p = prism_sides(6, apothem);
        for (k, side) in p.clone().iter().enumerate() {
            let u = side.n;
            for (s, base) in [(1.0, 6), (-1.0, 12)] {
                let n = DVec3::new(rho.sin() * u.x, s * rho.cos(), rho.sin() * u.z);
                let edge = u * apothem + DVec3::Y * (s * l / 2.0);
                p.push(Plane::through(n, edge, base + k as u32));
            }
        }
        Ok(p)
    }
}

/// `n` vertical sides at distance `apothem`, the first facing azimuth π/n (so the polygon's
/// vertices sit at azimuths 0, 2π/n, …).
fn prism_sides(n: u32, apothem: f64) -> Vec<Plane> {
    (0..n)
        .map(|k| {
            let phi = PI / n as f64 + k as f64 * 2.0 * PI / n as f64;
            Plane {
                n: DVec3::new(phi.cos(), 0.0, phi.sin()),
                d: apothem,
                facet: k,
            }
        })
        .collect()
}
