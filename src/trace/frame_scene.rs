//! The flat, read-only scene of one frame, extracted from the posed world.
//!
//! Like bevy's render-world extraction or pbrt-v4's scene → aggregate step: world-space
//! triangles in BVH order with their facet normals and surface ids, a table of surfaces,
//! a table of emitters for light sampling, the distinct spectral lines of all emitters, the
//! background or environment map, and the camera. The tracer reads only this, so it runs on
//! every core without locks and the ECS never enters the hot loop.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::Duration;

use glam::{BVec4A, Vec3, Vec3A, Vec4};
use hecs::World;
use obvhs::aabb::Aabb;
use obvhs::bvh2::builder::build_bvh2_from_tris;
use obvhs::bvh2::Bvh2;
use obvhs::ray::{Ray, RayHit};
use obvhs::rt_triangle::RtTriangle;
use obvhs::triangle::Triangle;
use obvhs::BvhBuildParams;

use crate::scene::components::{Camera, Gem, Light, Material, SpawnOrder, Transform};
use crate::scene::sequence::Strength;
use crate::spectral::colour::{cmf, xyz_smooth};
use crate::spectral::dispersion::IndexModel;
use crate::spectral::spectrum::{Smooth, Spectrum};
use crate::scene::environment::Environment;
use crate::trace::fan::{Fan, FanHit};

/// What a ray sees where it hits.
#[derive(Clone, Debug)]
pub enum Surface {
    /// A dielectric: Fresnel reflection and refraction.
    Dielectric {
        /// The index law.
        model: IndexModel,
        /// Whether a white ray splits here.
        disperses: bool,
        /// n for white rays when the law does not disperse.
        n_const: f32,
        /// n at each smooth grid sample, for the spectral Fresnel of a split's reflection.
        n_grid: Box<Smooth>,
        /// Beer–Lambert coefficient per unit length.
        absorption: Option<Box<Smooth>>,
        /// The facet planes when the object is convex: rays inside it find their exit
        /// without the BVH.
        hull: Option<Box<Hull>>,
    },
    /// A mirror.
    Mirror {
        /// Reflectance.
        reflectance: Box<Smooth>,
    },
    /// Lambertian, lit directly.
    Diffuse {
        /// Albedo.
        albedo: Box<Smooth>,
    },
    /// The front of an emitter (its back is black).
    Emitter {
        /// Index into `FrameScene::lights`.
        light: u32,
    },
}

/// Emitted radiance, split the way the tracer estimates it: the smooth part is seen only by
/// white and stratum rays, each line only by its line ray.
#[derive(Clone, Debug, Default)]
pub struct Emission {
    /// Smooth radiance.
    pub smooth: Smooth,
    /// This emission's own lines, in the order of `FrameScene::lines`. Sparse on purpose:
    /// a dense weight per distinct line of the scene made the build and every diffuse hit
    /// cost lights × lines (quadratic in the number of lights with distinct lines).
    pub lines: Vec<Line>,
    /// XYZ of the whole emission (smooth part and lines): what a white ray of grey
    /// throughput 1 sees of it.
    pub xyz: Vec3,
    /// Whether it emits nothing (a black background): every product with it is zero, so
    /// a white ray that sees it need not weigh its spectrum.
    pub dark: bool,
}

/// One spectral line of an emission.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Line {
    /// Index into `FrameScene::lines`.
    pub index: u32,
    /// Wavelength, nm (equal to `FrameScene::lines[index]`).
    pub lambda: f32,
    /// Weight (the integral of the delta).
    pub weight: f32,
}

impl Emission {
    /// The emission of `s` with its lines located in the sorted, deduplicated table `lines`
    /// (which holds every wavelength of `s`'s spikes): O(k log n) for k own lines.
    fn new(s: &Spectrum, lines: &[f32]) -> Emission {
        let mut own: Vec<Line> = Vec::with_capacity(s.spikes().len());
        for spike in s.spikes() {
            let Ok(i) = lines.binary_search_by(|l| l.total_cmp(&spike.lambda)) else {
                continue;
            };
            // Exact equality as `Spectrum::spike_at` matched (a NaN wavelength matches
            // nothing).
            if lines[i] != spike.lambda {
                continue;
            }
            own.push(Line {
                index: i as u32,
                lambda: spike.lambda,
                weight: spike.weight,
            });
        }
        // Stable: of two spikes at one wavelength the first wins, as `spike_at` finds it.
        own.sort_by_key(|l| l.index);
        own.dedup_by_key(|l| l.index);
        let mut xyz = xyz_smooth(&s.smooth);
        for l in &own {
            if l.weight > 0.0 {
                xyz += l.weight * cmf(l.lambda);
            }
        }
        Emission {
            dark: s.smooth.is_zero() && !own.iter().any(|l| l.weight > 0.0),
            smooth: s.smooth,
            lines: own,
            xyz,
        }
    }

    /// The weight of line `index` of `FrameScene::lines`, or zero.
    #[inline]
    pub fn line(&self, index: u32) -> f32 {
        self.lines
            .binary_search_by_key(&index, |l| l.index)
            .map_or(0.0, |k| self.lines[k].weight)
    }
}

/// An emitter for light sampling: its world-space triangles and their area CDF.
#[derive(Clone, Debug)]
pub struct Emitter {
    /// Radiance.
    pub emission: Emission,
    /// World-space triangles (facing the emission).
    pub tris: Vec<[Vec3; 3]>,
    /// Unit normals (the emitting side).
    pub normals: Vec<Vec3>,
    /// Cumulative area fractions, last = 1.
    pub cdf: Vec<f32>,
    /// Total area.
    pub area: f32,
    /// How the emitted radiance depends on direction.
    pub cone: Cone,
    /// The direction of emission of a flat emitter, its local −z turned by its transform
    /// (exact, where the normal of a thin triangle in world coordinates is not: a beam
    /// 10⁻⁵ wide far from the origin would be tilted by degrees).
    pub axis: Vec3,
}

/// The angular profile of an emitter (`cone_deg` of the light).
///
/// A spot of half-angle θ_c emits the radiance `L(θ) = L₀ · s(cos θ)` at angle θ from its
/// normal, with the smoothstep edge `s = t²(3 − 2t)`, `t = (cos θ − cos θ_c)/(cos θ_i −
/// cos θ_c)` clamped to [0, 1] and θ_i = 0.75 θ_c: inside θ_i it is a Lambertian emitter
/// (intensity ∝ cos θ), and its radiance falls smoothly to zero at θ_c and stays zero beyond.
/// `Power(p)` gives `L₀ = p / (A · 2π ∫ s(μ) μ dμ)`, which is p / (πA) at 90°.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Cone {
    /// Lambertian over the hemisphere (90°): today's area light.
    Lambert,
    /// A spot.
    Spot {
        /// cos θ_c: zero radiance at and beyond it.
        cos_outer: f32,
        /// cos θ_i: full radiance at and within it.
        cos_inner: f32,
    },
    /// A collimated beam along [`Emitter::axis`] (0°): its emission is the irradiance
    /// `p / A` across the beam, not a radiance, and no camera ray sees its source.
    Collimated,
}

impl Cone {
    /// The cone of a light with half-angle `deg`.
    pub fn of(deg: f32) -> Cone {
        if deg >= 90.0 {
            Cone::Lambert
        } else if deg <= 0.0 {
            Cone::Collimated
        } else {
            let t = deg.to_radians();
            Cone::Spot {
                cos_outer: t.cos(),
                cos_inner: (0.75 * t).cos(),
            }
        }
    }

    /// The factor `s` of the radiance leaving at `cos θ` from the normal (0 for a beam).
    #[inline]
    pub fn profile(&self, cos: f32) -> f32 {
        match *self {
            Cone::Lambert => 1.0,
            Cone::Spot {
                cos_outer,
                cos_inner,
            } => {
                let t = ((cos - cos_outer) / (cos_inner - cos_outer)).clamp(0.0, 1.0);
                t * t * (3.0 - 2.0 * t)
            }
            Cone::Collimated => 0.0,
        }
    }

    /// `2π ∫ s(μ) μ dμ` over the hemisphere: the power per unit area and unit radiance
    /// (π for a Lambertian emitter), by the midpoint rule in μ = cos θ.
    pub fn projected_solid_angle(&self) -> f32 {
        match self {
            Cone::Lambert => std::f32::consts::PI,
            Cone::Collimated => 1.0,
            Cone::Spot { cos_outer, .. } => {
                let n = 4096;
                let h = (1.0 - cos_outer) / n as f32;
                let sum: f64 = (0..n)
                    .map(|k| {
                        let mu = cos_outer + (k as f32 + 0.5) * h;
                        (self.profile(mu) * mu) as f64
                    })
                    .sum();
                (2.0 * std::f64::consts::PI * sum * h as f64) as f32
            }
        }
    }
}

impl Emitter {
    /// A point on the emitter for uniform numbers (u, v, w): its position and normal.
    /// Uniform in area, so the pdf is 1 / area.
    #[inline]
    pub fn sample(&self, u: f32, v: f32, w: f32) -> (Vec3, Vec3) {
        let i = self
            .cdf
            .partition_point(|&c| c < u)
            .min(self.tris.len() - 1);
        let [a, b, c] = self.tris[i];
        let su = v.sqrt();
        let p = a * (1.0 - su) + b * (su * (1.0 - w)) + c * (su * w);
        (p, self.normals[i])
    }

    /// Whether `q`, a point in the emitter's plane, lies on one of its triangles
    /// (barycentric test with a tolerance of 10⁻⁵ of an edge).
    pub fn contains(&self, q: Vec3) -> bool {
        self.tris.iter().any(|&[a, b, c]| {
            let (e0, e1, v) = (b - a, c - a, q - a);
            let (d00, d01, d11) = (e0.dot(e0), e0.dot(e1), e1.dot(e1));
            let (d20, d21) = (v.dot(e0), v.dot(e1));
            let den = d00 * d11 - d01 * d01;
            if den <= 0.0 {
                return false;
            }
            let y = (d11 * d20 - d01 * d21) / den;
            let z = (d00 * d21 - d01 * d20) / den;
            let tol = -1e-5;
            y >= tol && z >= tol && y + z <= 1.0 - tol
        })
    }
}

/// The camera as the tracer uses it.
#[derive(Clone, Copy, Debug)]
pub struct CameraFrame {
    /// Eye.
    pub origin: Vec3,
    /// Unit view direction.
    pub forward: Vec3,
    /// Unit right.
    pub right: Vec3,
    /// Unit up.
    pub up: Vec3,
    /// tan(vertical fov / 2).
    pub tan_half: f32,
    /// Width / height.
    pub aspect: f32,
    /// Lens radius.
    pub aperture: f32,
    /// Focus distance along the view direction.
    pub focus: f32,
}

/// The facet planes of a convex object in world space, four planes to a SIMD vector.
///
/// A ray inside a convex object can only leave it through one of its facets, and objects do
/// not overlap, so its next hit is the nearest plane it moves toward:
/// `t = min over n·d > 0 of (d_i − n·o) / (n·d)`. For a brilliant that is 23 four-wide steps
/// instead of a BVH traversal, and it cannot hit the facet the ray started from.
#[derive(Clone, Debug, Default)]
pub struct Hull {
    nx: Vec<Vec4>,
    ny: Vec<Vec4>,
    nz: Vec<Vec4>,
    d: Vec<Vec4>,
    /// The planes in file order, as [`Hull::exit_index`] numbers them.
    by_index: Vec<(Vec3, f32)>,
    /// Per plane, the planes that touch its facet polygon (share an edge or a vertex):
    /// `nbr[nbr_start[j]..nbr_start[j + 1]]`. See [`Hull::exit_near`].
    nbr: Vec<u32>,
    nbr_start: Vec<u32>,
    /// The plane of each entry of `nbr`, n_x, n_y, n_z and d each in all four lanes, for
    /// [`Hull::leaves_by4`] (loads, not shuffles).
    nbr_plane: Vec<[Vec4; 4]>,
    /// The same neighbour planes four to a vector, (n_x, n_y, n_z, d) each, padded with
    /// planes no point comes near: `nbr4[nbr4_start[j]..nbr4_start[j + 1]]`.
    nbr4: Vec<[Vec4; 4]>,
    nbr4_start: Vec<u32>,
    /// How far inside its facet an exit point must be for [`Hull::exit_near`] to trust
    /// it: [`MARGIN`] times the hull's extent, far above the rounding of the distances
    /// `exit` compares.
    margin: f32,
}

impl Hull {
    /// The hull of local planes under a transform with uniform scale.
    pub fn new(planes: &[(Vec3, f32)], vertices: &[Vec3], t: &Transform) -> Hull {
        let mut world: Vec<(Vec3, f32)> = planes
            .iter()
            .map(|&(n, d)| {
                let wn = (t.rotation * n).normalize();
                (wn, d * t.scale + wn.dot(t.translation))
            })
            .collect();
        // Padding planes have a zero normal: n·d = 0, so they are never chosen.
        while !world.len().is_multiple_of(4) {
            world.push((Vec3::ZERO, 1.0));
        }
        let mut h = Hull::default();
        // Facet adjacency from the solid's vertices (the mesh is exactly the intersection
        // of the half-spaces, so its vertices are the polytope's).
        let m = t.matrix();
        let verts: Vec<Vec3> = vertices.iter().map(|&v| m.transform_point3(v)).collect();
        let extent = verts
            .iter()
            .chain(world.iter().map(|p| &p.0))
            .fold(0.0f32, |a, v| a.max(v.abs().max_element()))
            .max(world.iter().fold(0.0f32, |a, p| a.max(p.1.abs())));
        let tol = 1e-4 * (1.0 + extent);
        h.margin = MARGIN * (1.0 + extent);
        h.by_index = world
            .iter()
            .copied()
            .filter(|p| p.0 != Vec3::ZERO)
            .collect();
        h.nbr_start.push(0);
        for j in 0..h.by_index.len() {
            h.nbr
                .extend(needed_neighbours(&h.by_index, &verts, j, tol, h.margin));
            h.nbr_start.push(h.nbr.len() as u32);
        }
        h.nbr_plane = h
            .nbr
            .iter()
            .map(|&k| {
                let (n, d) = h.by_index[k as usize];
                [n.x, n.y, n.z, d].map(Vec4::splat)
            })
            .collect();
        h.nbr4_start.push(0);
        for j in 0..h.by_index.len() {
            let list = &h.nbr[h.nbr_start[j] as usize..h.nbr_start[j + 1] as usize];
            for q in list.chunks(4) {
                // Padding: a zero normal at offset f32::MAX, far behind every point.
                let mut c = [[0.0f32; 4]; 4];
                c[3] = [f32::MAX; 4];
                for (l, &k) in q.iter().enumerate() {
                    let (n, d) = h.by_index[k as usize];
                    (c[0][l], c[1][l], c[2][l], c[3][l]) = (n.x, n.y, n.z, d);
                }
                h.nbr4.push(c.map(Vec4::from_array));
            }
            h.nbr4_start.push(h.nbr4.len() as u32);
        }
        for q in world.chunks_exact(4) {
            h.nx.push(Vec4::new(q[0].0.x, q[1].0.x, q[2].0.x, q[3].0.x));
            h.ny.push(Vec4::new(q[0].0.y, q[1].0.y, q[2].0.y, q[3].0.y));
            h.nz.push(Vec4::new(q[0].0.z, q[1].0.z, q[2].0.z, q[3].0.z));
            h.d.push(Vec4::new(q[0].1, q[1].1, q[2].1, q[3].1));
        }
        h
    }

    /// Where a ray from inside leaves: distance and the outward normal of that facet.
    #[inline]
    pub fn exit(&self, o: Vec3, d: Vec3) -> Option<(f32, Vec3)> {
        self.exit_index(o, d)
            .map(|(t, j)| (t, self.by_index[j as usize].0))
    }

    /// [`Hull::exit`] with the facet as a plane index (see [`Hull::plane`]).
    #[inline]
    pub fn exit_index(&self, o: Vec3, d: Vec3) -> Option<(f32, u32)> {
        let ([dx, dy, dz], [ox, oy, oz]) = (splat3(d), splat3(o));
        let inf = Vec4::splat(f32::INFINITY);
        // Two independent accumulators halve the loop-carried select chain.
        let (mut best0, mut best1) = (inf, inf);
        // Chunk index per lane, as floats (exact for any realistic plane count).
        let (mut at0, mut at1) = (Vec4::ZERO, Vec4::ZERO);
        let mut index = Vec4::ZERO;
        for (k, [nx, ny, nz, pd]) in self.groups().enumerate() {
            let den = nx * dx + ny * dy + nz * dz;
            let num = pd - (nx * ox + ny * oy + nz * oz);
            let t = Vec4::select(den.cmpgt(Vec4::ZERO), num / den, inf);
            if k.is_multiple_of(2) {
                let closer = t.cmplt(best0);
                best0 = Vec4::select(closer, t, best0);
                at0 = Vec4::select(closer, index, at0);
            } else {
                let closer = t.cmplt(best1);
                best1 = Vec4::select(closer, t, best1);
                at1 = Vec4::select(closer, index, at1);
            }
            index += Vec4::ONE;
        }
        let closer = best1.cmplt(best0);
        let best = Vec4::select(closer, best1, best0);
        let at = Vec4::select(closer, at1, at0);
        let (t, j) = best_lane(best, at, |a, b| a < b);
        if !t.is_finite() {
            return None;
        }
        Some((t.max(0.0), j as u32))
    }

    /// The planes four at a time: normals' x, y and z, and offsets.
    #[inline]
    fn groups(&self) -> impl Iterator<Item = [Vec4; 4]> + '_ {
        self.nx
            .iter()
            .zip(&self.ny)
            .zip(self.nz.iter().zip(&self.d))
            .map(|((x, y), (z, d))| [*x, *y, *z, *d])
    }

    /// The number of planes [`Hull::exit_index`] numbers.
    #[inline]
    pub fn planes(&self) -> usize {
        self.by_index.len()
    }

    /// The outward normal of plane `j` of [`Hull::exit_index`].
    #[inline]
    pub fn plane(&self, j: u32) -> Vec3 {
        self.by_index[j as usize].0
    }

    /// The fast path of [`Hull::exit_near`] for four rays at once against one facet `j`:
    /// a bit per lane that surely leaves through `j` (`j` faces the ray and the exit point
    /// is behind every neighbouring plane by the margin), and the distances to `j`'s plane.
    /// The arithmetic is `exit_near`'s, operation for operation, so an accepted lane gets
    /// the very distance `exit_near` would return; a lane not accepted needs `exit_near`.
    pub fn leaves_by4(&self, o: [Vec4; 3], d: [Vec4; 3], j: u32) -> (u32, Vec4) {
        let (n, pd) = self.by_index[j as usize];
        let den = Vec4::splat(n.x) * d[0] + Vec4::splat(n.y) * d[1] + Vec4::splat(n.z) * d[2];
        let num = Vec4::splat(pd)
            - (Vec4::splat(n.x) * o[0] + Vec4::splat(n.y) * o[1] + Vec4::splat(n.z) * o[2]);
        let t = num / den;
        let (px, py, pz) = (o[0] + t * d[0], o[1] + t * d[1], o[2] + t * d[2]);
        // The largest signed distance to a neighbouring plane, per lane (two running
        // maxima, so the chain of `max` is half as long).
        let range = self.nbr_start[j as usize] as usize..self.nbr_start[j as usize + 1] as usize;
        let s = |[cx, cy, cz, cd]: &[Vec4; 4]| *cx * px + *cy * py + *cz * pz - *cd;
        // Even neighbours into one maximum, odd into the other.
        let (mut even, mut odd) = (Vec4::splat(f32::MIN), Vec4::splat(f32::MIN));
        let mut pairs = self.nbr_plane[range].chunks_exact(2);
        for pair in &mut pairs {
            even = even.max(s(&pair[0]));
            odd = odd.max(s(&pair[1]));
        }
        if let [last] = pairs.remainder() {
            even = even.max(s(last));
        }
        let worst = even.max(odd);
        // A NaN distance (a degenerate lane) is not sure, nor is a lane so nearly parallel
        // to the plane that `t` could overflow (|num| is bounded by the scene's extent, far
        // below 1e8), as `exit_near` is not sure of an infinite `t`.
        let sure = den.cmpgt(Vec4::splat(1e-30)) & worst.cmple(Vec4::splat(-self.margin));
        (sure.bitmask(), t)
    }

    /// [`Hull::exit_index`] starting from a guess: the facet a neighbouring lane of the
    /// same bundle left through, which is almost always this lane's too.
    ///
    /// The guess is checked with the facet adjacency: its exit point must lie inside every
    /// plane touching its polygon by [`margin`](Hull) (then, the hull being convex, inside
    /// every other plane by as much, so every other plane's distance exceeds this one's by
    /// far more than rounding and `exit` would pick the same facet); if one neighbour is
    /// clearly crossed first the search walks to it. Anything closer to a tie goes to
    /// [`Hull::exit_index`] itself. The distance is computed with `exit`'s operations, so
    /// the result is bit-identical to it.
    #[inline]
    pub fn exit_near(&self, o: Vec3, d: Vec3, guess: u32) -> Option<(f32, u32)> {
        let mut j = guess as usize;
        for _ in 0..4 {
            let (n, pd) = self.by_index[j];
            let den = n.x * d.x + n.y * d.y + n.z * d.z;
            // (A NaN direction goes to the full search too.)
            if den <= 0.0 || den.is_nan() {
                break;
            }
            let num = pd - (n.x * o.x + n.y * o.y + n.z * o.z);
            let t = num / den;
            if !t.is_finite() {
                break;
            }
            let p = o + t * d;
            if self.well_inside(j, p) {
                return Some((t.max(0.0), j as u32));
            }
            let (mut worst, mut at) = (-self.margin, usize::MAX);
            let mut unsure = false;
            for &k in &self.nbr[self.nbr_start[j] as usize..self.nbr_start[j + 1] as usize] {
                let (nk, dk) = self.by_index[k as usize];
                let s = nk.dot(p) - dk;
                // (A NaN point walks on until the full search takes it.)
                if s.is_nan() || s > worst {
                    if s < self.margin {
                        unsure = true;
                    } else {
                        (worst, at) = (s, k as usize);
                    }
                }
            }
            if at == usize::MAX {
                if unsure {
                    break;
                }
                return Some((t.max(0.0), j as u32));
            }
            j = at;
        }
        self.exit_index(o, d)
    }
}

/// What a ray from outside meets of a [`Hull`] ([`Hull::enter`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Entry {
    /// It enters through facet `j`.
    Enters(u32),
    /// It passes the hull by more than the margin.
    Misses,
    /// Too close to call (near an edge, or an origin near the surface or inside).
    Unsure,
}

impl Hull {
    /// What a ray from `o` along `d` meets of the hull, by its planes. The ray enters where
    /// it crosses the last plane it moves in through (`t_in`), if that comes before the
    /// first it moves out through (`t_out`). It surely does when the origin is outside by
    /// [`margin`](Hull) and the entry point is inside the facet's polygon by as much (behind
    /// every plane that bounds it, as in [`Hull::exit_near`]), and the ray meets the facet
    /// steeply enough that it passes every ridge before it farther outside the stone than
    /// the triangle test's rounding at the origin's distance: then no other facet's
    /// triangle can be met first. It surely misses when even the ray's closest approach
    /// stays outside those two planes by the margin and by that rounding.
    #[inline]
    pub fn enter(&self, o: Vec3, d: Vec3) -> Entry {
        let ([dx, dy, dz], [ox, oy, oz]) = (splat3(d), splat3(o));
        let (mut t_in, mut at_in) = (Vec4::splat(f32::NEG_INFINITY), Vec4::ZERO);
        let (mut t_out, mut at_out) = (Vec4::splat(f32::INFINITY), Vec4::ZERO);
        // The origin's largest height above a plane (outside it by how much).
        let mut above = Vec4::splat(f32::NEG_INFINITY);
        let mut index = Vec4::ZERO;
        for [nx, ny, nz, pd] in self.groups() {
            let den = nx * dx + ny * dy + nz * dz;
            let num = pd - (nx * ox + ny * oy + nz * oz);
            let t = num / den;
            let later = den.cmplt(Vec4::ZERO) & t.cmpgt(t_in);
            t_in = Vec4::select(later, t, t_in);
            at_in = Vec4::select(later, index, at_in);
            let sooner = den.cmpgt(Vec4::ZERO) & t.cmplt(t_out);
            t_out = Vec4::select(sooner, t, t_out);
            at_out = Vec4::select(sooner, index, at_out);
            above = above.max(-num);
            index += Vec4::ONE;
        }
        // (Written so that a NaN is unsure too.)
        let outside = above.max_element() > self.margin;
        if !outside {
            return Entry::Unsure;
        }
        let (t, j) = best_lane(t_in, at_in, |a, b| a > b);
        let (t1, k) = best_lane(t_out, at_out, |a, b| a < b);
        if !t.is_finite() || !t1.is_finite() {
            // Parallel to every plane it would enter or leave by: left to the BVH.
            return Entry::Unsure;
        }
        if t >= t1 {
            // Between the two crossings the ray is outside plane `j` or `k`; at its closest
            // it is outside both by (t − t1)·|n_j·d|·(n_k·d) / (|n_j·d| + n_k·d).
            let (a, b) = (-self.by_index[j].0.dot(d), self.by_index[k].0.dot(d));
            let gap = (t - t1) * a * b / (a + b);
            return if gap > self.margin.max(self.triangle_rounding(o)) * d.length() {
                Entry::Misses
            } else {
                Entry::Unsure
            };
        }
        let ahead = t > 0.0;
        if !ahead {
            return Entry::Unsure;
        }
        if !self.well_inside(j, o + t * d) {
            return Entry::Unsure;
        }
        // Skimming a ridge to facet `j` from a neighbour `k`'s side, the ray passes the
        // ridge only (margin)·|n_j·d̂|/|n_k·d̂| ≥ (margin)·|n_j·d̂| outside the stone, where
        // the triangle test of `k` may take it (its rounding grows with the origin's
        // distance): unsure unless that clearance is above the rounding. (An inset that
        // grows instead, so that only rays near a ridge were unsure, let through grazing
        // rays from far off that the BVH's box tests lose: the shortcut must give the
        // BVH's answer, so those go to it. From beyond about 17 times the stone's size,
        // every camera ray does: a cost, not an error.) A NaN is unsure too.
        let grazing = -self.by_index[j].0.dot(d) * self.margin;
        let clear = self.triangle_rounding(o) * d.length();
        if grazing <= clear || grazing.is_nan() || clear.is_nan() {
            return Entry::Unsure;
        }
        Entry::Enters(j as u32)
    }

    /// How far outside a triangle of this hull a ray from `o` may pass and still be
    /// taken by the triangle test, with room to spare: [`TRIANGLE_ROUNDING`] of the
    /// hull's scale and the origin's distance together.
    #[inline]
    fn triangle_rounding(&self, o: Vec3) -> f32 {
        TRIANGLE_ROUNDING * (self.margin / MARGIN + o.abs().max_element())
    }

    /// Whether point `p` (on facet `j`'s plane) is behind every plane that bounds `j`'s
    /// polygon by [`margin`](Hull), four neighbours at a time: the fast path of
    /// [`Hull::exit_near`] and [`Hull::enter`].
    #[inline]
    fn well_inside(&self, j: usize, p: Vec3) -> bool {
        let [px, py, pz] = splat3(p);
        let near = Vec4::splat(-self.margin);
        // Every lane behind by the margin (so a NaN point, which compares false, is not).
        let mut behind = 0b1111;
        for c in &self.nbr4[self.nbr4_start[j] as usize..self.nbr4_start[j + 1] as usize] {
            let s = c[0] * px + c[1] * py + c[2] * pz - c[3];
            behind &= s.cmple(near).bitmask();
        }
        behind == 0b1111
    }
}

/// The planes [`Hull::exit_near`] must test for an exit point on facet `j` of `planes`
/// (outward normal, offset) with polytope vertices `verts`: those of the facets that share
/// an edge with `j`, whose planes bound its polygon, and of those that share only a vertex
/// with it, the ones its polygon shrunk by `margin` comes within `margin` of (on the cuts
/// here, none). A point on `j`'s plane behind every plane returned by `margin` is inside
/// the shrunk polygon, so behind every touching plane by `margin` too, as if each had been
/// tested (a third fewer planes to test on a brilliant).
/// Where the shrunk polygon is not simply the edges moved in (a vertex with other than two
/// edges, a degenerate corner, an edge that vanishes), every touching plane is returned.
fn needed_neighbours(
    planes: &[(Vec3, f32)],
    verts: &[Vec3],
    j: usize,
    tol: f32,
    margin: f32,
) -> Vec<u32> {
    let on = |v: Vec3, (n, d): (Vec3, f32)| (n.dot(v) - d).abs() < tol;
    // The polygon's corners, once each.
    let mut corners: Vec<Vec3> = Vec::new();
    for &v in verts.iter().filter(|&&v| on(v, planes[j])) {
        if corners.iter().all(|c| c.distance(v) >= tol) {
            corners.push(v);
        }
    }
    let shared = |k: usize| corners.iter().filter(|&&c| on(c, planes[k])).count();
    let touching: Vec<usize> = (0..planes.len())
        .filter(|&k| k != j && shared(k) > 0)
        .collect();
    let (edge, vertex): (Vec<usize>, Vec<usize>) = touching.iter().partition(|&&k| shared(k) >= 2);
    let all = || touching.iter().map(|&k| k as u32).collect();
    let f64s = |(n, d): (Vec3, f32)| (n.as_dvec3(), d as f64);
    let (m, (nj, dj)) = (margin as f64, f64s(planes[j]));
    let mut shrunk = Vec::with_capacity(corners.len());
    for &c in &corners {
        let at: Vec<usize> = edge.iter().copied().filter(|&k| on(c, planes[k])).collect();
        let [a, b] = at[..] else {
            return all();
        };
        let ((na, da), (nb, db)) = (f64s(planes[a]), f64s(planes[b]));
        let rows = glam::DMat3::from_cols(nj, na, nb).transpose();
        if rows.determinant().abs() < 1e-6 {
            return all();
        }
        let p = rows.inverse() * glam::DVec3::new(dj, da - m, db - m);
        // Still a corner of the shrunk polygon: behind every edge plane by the margin.
        if edge.iter().any(|&e| {
            let (ne, de) = f64s(planes[e]);
            ne.dot(p) - de > -m * (1.0 - 1e-6)
        }) {
            return all();
        }
        shrunk.push(p);
    }
    let needed = |k: usize| {
        let (nk, dk) = f64s(planes[k]);
        shrunk.iter().any(|p| nk.dot(*p) - dk > -m)
    };
    let mut keep: Vec<usize> = edge;
    keep.extend(vertex.into_iter().filter(|&k| needed(k)));
    keep.sort_unstable();
    keep.into_iter().map(|k| k as u32).collect()
}

/// The exit margin of a [`Hull`] per unit of its extent (1 + the largest coordinate or plane
/// offset): about a hundred times the rounding of f32 distances at that scale. The exit
/// test (`exits_from_any_guess_are_the_full_search`) fails at 1e-7 and passes at 1e-6;
/// 1e-4 sent a fifth of the lanes that part from their bundle to the full search.
const MARGIN: f32 = 1e-5;

/// How far outside a triangle the BVH's triangle test may take a ray, per unit of the
/// distances involved (the origin's from the scene's centre and the triangle's extent): ten
/// times the 1e-7 seen for rays from 3 to 300 units off that skim a stone's ridge.
const TRIANGLE_ROUNDING: f32 = 1e-6;

/// Per-triangle data in BVH order.
#[derive(Clone, Copy, Debug)]
pub struct Prim {
    /// Outward unit normal.
    pub normal: Vec3,
    /// Index into `FrameScene::surfaces`.
    pub surface: u32,
}

/// One frame, flattened for the tracer.
pub struct FrameScene {
    bvh: Option<Bvh2>,
    tris: Vec<RtTriangle>,
    /// Per-triangle normal and surface, in BVH order.
    pub prims: Vec<Prim>,
    /// Surfaces (one per gem, one per light).
    pub surfaces: Vec<Surface>,
    /// Emitters.
    pub lights: Vec<Emitter>,
    /// Distinct line wavelengths of every emitter and the background, nm.
    pub lines: Vec<f32>,
    /// Whether any emitter or the background has a smooth part (else strata are skipped).
    pub has_smooth_emission: bool,
    /// What escaping rays see.
    pub background: Emission,
    /// The environment map, which escaping rays see instead of the background, and which
    /// lights diffuse surfaces.
    pub environment: Option<Arc<Environment>>,
    /// The camera.
    pub camera: CameraFrame,
    /// Bounding spheres (centre, radius) of the dielectrics and mirrors, toward which
    /// caustic photons are emitted.
    pub specular_bounds: Vec<(Vec3, f32)>,
    /// Seconds spent building the BVH.
    pub bvh_seconds: f64,
    /// Per surface: for a convex dielectric, the scene without it (see [`Without`]).
    without: Vec<Option<Without>>,
    /// When the frame has one convex stone, what finds a ray's entry into it by its planes
    /// (see [`FrameScene::intersect_outside`]).
    outside: Option<Outside>,
}

/// The one convex stone of a frame, for rays from outside: its bounding sphere (as
/// [`surface_spheres`] makes them) and, per hull plane, its triangles (indices into
/// [`FrameScene::prims`]).
struct Outside {
    stone: u32,
    sphere: Vec<[Vec4; 4]>,
    facet_start: Vec<u32>,
    facet_tris: Vec<u32>,
}

/// The frame's triangles minus one convex object's, in their own BVH: a ray that has just
/// refracted out of a convex object moves away from it and can only meet something else,
/// so it need not descend through the object's own nodes and triangles (on a one-stone
/// scene most of the BVH). Built only for scenes with few convex objects and triangles.
struct Without {
    bvh: Bvh2,
    tris: Vec<RtTriangle>,
    prims: Vec<Prim>,
    /// The box around them all (the root node's).
    bounds: Aabb,
    /// Bounding spheres of the surfaces left, four to a group (x, y, z, r² as vectors;
    /// padding never hit), when there are at most [`MAX_SPHERES`]: most rays leaving a stone
    /// pass every light, and these tests show it without a traversal.
    spheres: Vec<[Vec4; 4]>,
    /// Whether every triangle left is an emitter's: a ray leaving the object then only
    /// meets a light or the sky, and spawns nothing.
    emitters_only: bool,
    /// When every triangle left belongs to a flat fan (disk lights), the fans, which find
    /// a hit without the traversal (see [`Fan`]); else empty.
    fans: Vec<Fan>,
}

impl Without {
    /// The ray from `o` along `d`, unless the light spheres or the box show that it meets
    /// nothing here: most rays leaving a stone miss everything else, and these tests say so
    /// without a traversal.
    /// Only hits closer than `tmax` are asked for.
    #[inline]
    fn may_meet(&self, o: Vec3, d: Vec3, tmax: f32) -> Option<Ray> {
        if !self.spheres.is_empty() && !may_meet(&self.spheres, o, d) {
            return None;
        }
        let ray = Ray::new(Vec3A::from(o), Vec3A::from(d), 0.0, tmax);
        (self.bounds.intersect_ray(&ray) != f32::INFINITY).then_some(ray)
    }

    /// [`Without::may_meet`]'s early outs for four rays (x, y and z vectors): a bit per lane
    /// that may meet something. Each lane's arithmetic is the scalar test's, operation for
    /// operation (the same spheres in the same order, `Ray::new`'s safe inverse and
    /// `Aabb::intersect_ray`'s slabs with the same minima and maxima), so the answers agree.
    #[inline]
    fn may_meet4(&self, [ox, oy, oz]: [Vec4; 3], [dx, dy, dz]: [Vec4; 3]) -> u32 {
        let mut may = if self.spheres.is_empty() {
            0b1111
        } else {
            let dd = dx * dx + dy * dy + dz * dz;
            let mut any = BVec4A::splat(false);
            for [cx, cy, cz, r2] in &self.spheres {
                for k in 0..4 {
                    let (x, y, z) = (
                        Vec4::splat(cx[k]) - ox,
                        Vec4::splat(cy[k]) - oy,
                        Vec4::splat(cz[k]) - oz,
                    );
                    let b = x * dx + y * dy + z * dz;
                    let oc2 = x * x + y * y + z * z;
                    let r2 = Vec4::splat(r2[k]);
                    let inside = oc2.cmple(r2);
                    let ahead = b.cmpgt(Vec4::ZERO) & passes_within(oc2, b, dd, r2);
                    any |= inside | ahead;
                }
            }
            any.bitmask()
        };
        if may == 0 {
            return 0;
        }
        // Ray::new's safe inverse, then Aabb::intersect_ray.
        let eps = Vec4::splat(f32::EPSILON);
        let inv = |d: Vec4| Vec4::select(d.abs().cmple(eps), d.signum() / eps, Vec4::ONE / d);
        let slab = |lo: f32, hi: f32, o: Vec4, inv: Vec4| {
            let t1 = (Vec4::splat(lo) - o) * inv;
            let t2 = (Vec4::splat(hi) - o) * inv;
            (t1.min(t2), t1.max(t2))
        };
        let (lo, hi) = (self.bounds.min, self.bounds.max);
        let (nx, fx) = slab(lo.x, hi.x, ox, inv(dx));
        let (ny, fy) = slab(lo.y, hi.y, oy, inv(dy));
        let (nz, fz) = slab(lo.z, hi.z, oz, inv(dz));
        let near = nx.max(ny).max(nz);
        let far = fx.min(fy).min(fz);
        may &= (far.cmpge(near) & far.cmpge(Vec4::ZERO)).bitmask();
        may
    }

    /// The closest hit (distance, triangle) closer than `tmax` among the fans, the
    /// traversal's, or `None` when there are no fans or one of them is unsure.
    #[inline]
    fn fans_hit(&self, o: Vec3, d: Vec3, tmax: f32) -> Option<Option<(f32, u32)>> {
        if self.fans.is_empty() {
            return None;
        }
        let mut best: Option<(f32, u32)> = None;
        for f in &self.fans {
            match f.hit(o, d, tmax) {
                FanHit::Miss => {}
                FanHit::Hit(t, id) => {
                    if best.is_none_or(|(b, _)| t < b) {
                        best = Some((t, id));
                    }
                }
                FanHit::Unsure => return None,
            }
        }
        Some(best)
    }
}

/// The [`Outside`] of convex stone `x`: each of its triangles (`tris`, `prims` in BVH
/// order) under the hull plane it lies in; none if a triangle lies in no plane or in two.
/// `sphere` is the stone's bounding sphere.
fn outside_of(
    x: u32,
    surfaces: &[Surface],
    (tris, prims): (&[RtTriangle], &[Prim]),
    sphere: Vec<[Vec4; 4]>,
) -> Option<Outside> {
    let Surface::Dielectric {
        hull: Some(hull), ..
    } = &surfaces[x as usize]
    else {
        return None;
    };
    let planes = &hull.by_index;
    let mut per: Vec<Vec<u32>> = vec![Vec::new(); planes.len()];
    for (i, (t, p)) in tris.iter().zip(prims).enumerate() {
        if p.surface != x {
            continue;
        }
        let (v0, e1, e2) = (Vec3::from(t.v0), Vec3::from(t.e1), Vec3::from(t.e2));
        let v = [v0, v0 - e1, v0 + e2];
        let scale = 1.0 + v.iter().fold(0.0f32, |m, v| m.max(v.abs().max_element()));
        let on: Vec<usize> = (0..planes.len())
            .filter(|&j| {
                let (n, d) = planes[j];
                n.dot(p.normal) > 0.999 && v.iter().all(|c| (n.dot(*c) - d).abs() < 1e-4 * scale)
            })
            .collect();
        let [j] = on[..] else {
            return None;
        };
        per[j].push(i as u32);
    }
    if sphere.is_empty() || per.iter().all(Vec::is_empty) {
        return None;
    }
    let mut facet_start = vec![0u32];
    let mut facet_tris = Vec::new();
    for list in per {
        facet_tris.extend(list);
        facet_start.push(facet_tris.len() as u32);
    }
    Some(Outside {
        stone: x,
        sphere,
        facet_start,
        facet_tris,
    })
}

/// The fans of `tris` (BVH order) by surface, if every surface's triangles are one.
fn fans_of(tris: &[Triangle], prims: &[Prim], extent: f32) -> Vec<Fan> {
    let mut ids: Vec<u32> = prims.iter().map(|p| p.surface).collect();
    ids.sort_unstable();
    ids.dedup();
    let fans: Option<Vec<Fan>> = ids
        .iter()
        .map(|&s| {
            let (of, at): (Vec<Triangle>, Vec<u32>) = (0..tris.len())
                .filter(|&i| prims[i].surface == s)
                .map(|i| (tris[i], i as u32))
                .unzip();
            Fan::new(&of, &at, extent)
        })
        .collect();
    fans.unwrap_or_default()
}

/// Of four per-lane best distances `t` over plane groups, with the group each came from
/// (`at`, as floats), the best by `better` (the first lane on ties) and its plane index
/// (4 × group + lane).
#[inline(always)]
fn best_lane(t: Vec4, at: Vec4, better: fn(f32, f32) -> bool) -> (f32, usize) {
    let (b, a) = (t.to_array(), at.to_array());
    let lane = (1..4).fold(0, |k, l| if better(b[l], b[k]) { l } else { k });
    (b[lane], 4 * a[lane] as usize + lane)
}

/// `v`'s coordinates, each in all four lanes.
#[inline(always)]
fn splat3(v: Vec3) -> [Vec4; 3] {
    [Vec4::splat(v.x), Vec4::splat(v.y), Vec4::splat(v.z)]
}

/// At most this many surfaces get bounding spheres in a [`Without`].
const MAX_SPHERES: usize = 16;

/// Bounding spheres (centre, squared radius with a margin) of the surfaces of `tris`, four
/// to a group; none when there are more than [`MAX_SPHERES`] surfaces.
fn surface_spheres(tris: &[Triangle], surface: &[u32]) -> Vec<[Vec4; 4]> {
    let mut ids: Vec<u32> = surface.to_vec();
    ids.sort_unstable();
    ids.dedup();
    if ids.len() > MAX_SPHERES {
        return Vec::new();
    }
    let spheres: Vec<(Vec3, f32)> = ids
        .iter()
        .map(|&id| {
            let (c, r) = bounding_sphere(
                tris.iter()
                    .zip(surface)
                    .filter(move |(_, &s)| s == id)
                    .flat_map(|(t, _)| [t.v0, t.v1, t.v2])
                    .map(Vec3::from),
            );
            // A margin far above rounding: the test must never miss a surface.
            let r = r * 1.001 + 1e-4 * (1.0 + c.abs().max_element());
            (c, r * r)
        })
        .collect();
    spheres
        .chunks(4)
        .map(|q| {
            // Padding: a sphere of r² = −∞ that nothing is inside or near, however far.
            let at = |k: usize| q.get(k).copied().unwrap_or((Vec3::ZERO, f32::NEG_INFINITY));
            [
                Vec4::new(at(0).0.x, at(1).0.x, at(2).0.x, at(3).0.x),
                Vec4::new(at(0).0.y, at(1).0.y, at(2).0.y, at(3).0.y),
                Vec4::new(at(0).0.z, at(1).0.z, at(2).0.z, at(3).0.z),
                Vec4::new(at(0).1, at(1).1, at(2).1, at(3).1),
            ]
        })
        .collect()
}

/// A sphere around `points` (centre, radius): the centre of their box, the distance to the
/// farthest.
fn bounding_sphere(points: impl Iterator<Item = Vec3> + Clone) -> (Vec3, f32) {
    let (lo, hi) = points
        .clone()
        .fold((Vec3::MAX, Vec3::MIN), |(lo, hi), v| (lo.min(v), hi.max(v)));
    let c = 0.5 * (lo + hi);
    (c, points.map(|v| v.distance(c)).fold(0.0f32, f32::max))
}

/// The rounding [`passes_within`] allows for, relative to the squared distance of the
/// sphere's centre from the ray's origin: `oc²·|d|² − b²` cancels two terms of that size,
/// each within a few f32 ulps (1e-7) of its value, so a ray from far off could otherwise
/// be judged to pass a small light it meets (a camera 40 units from a spot of radius 0.05
/// missed 4 rays in 20 in a test of its rim).
const LINE_ROUNDING: f32 = 1e-5;

/// Whether a ray passes within `√r2` of a sphere's centre, from the centre's offset from
/// the origin (`oc2 = |c − o|²`, `b = (c − o)·d`, `dd = |d|²`): `oc²·|d|² − b² ≤ r²·|d|²`
/// with [`LINE_ROUNDING`] of `oc²` added to `r²`, so that it holds whenever the exact test
/// does, however far off the origin.
#[inline(always)]
fn passes_within(oc2: Vec4, b: Vec4, dd: Vec4, r2: Vec4) -> BVec4A {
    (oc2 * dd - b * b).cmple((r2 + Vec4::splat(LINE_ROUNDING) * oc2) * dd)
}

/// Whether the ray from `o` along `d` may meet any of the spheres.
#[inline]
fn may_meet(spheres: &[[Vec4; 4]], o: Vec3, d: Vec3) -> bool {
    let dd = Vec4::splat(d.length_squared());
    spheres.iter().any(|[cx, cy, cz, r2]| {
        let (x, y, z) = (
            *cx - Vec4::splat(o.x),
            *cy - Vec4::splat(o.y),
            *cz - Vec4::splat(o.z),
        );
        let b = x * d.x + y * d.y + z * d.z;
        let oc2 = x * x + y * y + z * z;
        // Inside a sphere, or ahead of the ray and passing within its radius (the squared
        // distance of the centre from the line is oc² − b²/|d|²).
        let inside = oc2.cmple(*r2);
        let ahead = b.cmpgt(Vec4::ZERO) & passes_within(oc2, b, dd, *r2);
        (inside | ahead).any()
    })
}

/// At most this many convex objects get a [`Without`] BVH each.
const MAX_WITHOUT: usize = 4;
/// Nor any when the frame has more triangles than this (the builds would cost more).
const MAX_WITHOUT_TRIANGLES: usize = 1 << 16;

impl FrameScene {
    /// Closest hit: distance and triangle index.
    #[inline(always)]
    pub fn intersect(&self, o: Vec3, d: Vec3) -> Option<(f32, usize)> {
        let bvh = self.bvh.as_ref()?;
        let ray = Ray::new(Vec3A::from(o), Vec3A::from(d), 0.0, f32::INFINITY);
        let mut hit = RayHit::none();
        let tris = &self.tris;
        if bvh.ray_traverse(ray, &mut hit, |r, id| tris[id].intersect(r)) {
            Some((hit.t, hit.primitive_id as usize))
        } else {
            None
        }
    }

    /// [`FrameScene::intersect`] as distance, outward normal and surface.
    #[inline]
    pub fn hit(&self, o: Vec3, d: Vec3) -> Option<(f32, Vec3, u32)> {
        let (t, id) = self.intersect(o, d)?;
        let p = self.prims[id];
        Some((t, p.normal, p.surface))
    }

    /// [`FrameScene::hit`] for a ray from outside
    /// every convex stone. With one convex stone in the frame, the stone's part is found
    /// from its planes ([`Hull::enter`]) and the triangles of the facet entered, the rest
    /// in the scene without it ([`FrameScene::intersect_leaving`]): the BVH's answer (the
    /// same triangle tests), with a camera ray's traversal of the whole BVH saved. Rays too
    /// close to an edge or the origin's own surface to call traverse the BVH. The one
    /// difference left: a ray through an edge that two triangles of one surface both take
    /// gets the nearer here and the one the traversal meets first from the BVH, an ulp or
    /// two apart (one ray in 150 000 aimed at edges in the tests).
    #[inline]
    pub fn intersect_outside(&self, o: Vec3, d: Vec3) -> Option<(f32, Vec3, u32)> {
        let whole = || self.hit(o, d);
        let Some(x) = &self.outside else {
            return whole();
        };
        let rest = |tmax| self.intersect_leaving_within(x.stone, o, d, tmax);
        if !may_meet(&x.sphere, o, d) {
            return rest(f32::INFINITY);
        }
        let Some(hull) = self.hull(x.stone) else {
            return whole();
        };
        let j = match hull.enter(o, d) {
            Entry::Enters(j) => j,
            Entry::Misses => return rest(f32::INFINITY),
            Entry::Unsure => return whole(),
        };
        let ray = Ray::new(Vec3A::from(o), Vec3A::from(d), 0.0, f32::INFINITY);
        let (mut t, mut at) = (f32::INFINITY, usize::MAX);
        let range = x.facet_start[j as usize] as usize..x.facet_start[j as usize + 1] as usize;
        for &id in &x.facet_tris[range] {
            let tk = self.tris[id as usize].intersect(&ray);
            if tk < t {
                (t, at) = (tk, id as usize);
            }
        }
        if at == usize::MAX {
            // Through a crack between the facet's triangles: as the BVH sees it.
            return whole();
        }
        // Anything else only if it is closer.
        rest(t).or_else(|| {
            let p = self.prims[at];
            Some((t, p.normal, p.surface))
        })
    }

    /// [`FrameScene::intersect`] for a ray that has just left convex object `left`
    /// (refracted out of it, or reflected off its outside): the same closest hit (moving
    /// off a convex object, the ray cannot meet it again), found without
    /// `left`'s triangles when a BVH without them exists. Distance, normal and surface.
    #[inline]
    pub fn intersect_leaving(&self, left: u32, o: Vec3, d: Vec3) -> Option<(f32, Vec3, u32)> {
        self.intersect_leaving_within(left, o, d, f32::INFINITY)
    }

    /// [`FrameScene::intersect_leaving`] for hits closer than `tmax` only (one at `tmax`
    /// is not reported, as the traversal would not take it over a hit there).
    #[inline]
    fn intersect_leaving_within(
        &self,
        left: u32,
        o: Vec3,
        d: Vec3,
        tmax: f32,
    ) -> Option<(f32, Vec3, u32)> {
        let Some(Some(w)) = self.without.get(left as usize) else {
            return self.hit(o, d).filter(|h| h.0 < tmax);
        };
        let ray = w.may_meet(o, d, tmax)?;
        if let Some(hit) = w.fans_hit(o, d, tmax) {
            return hit.map(|(t, id)| {
                let p = w.prims[id as usize];
                (t, p.normal, p.surface)
            });
        }
        let mut hit = RayHit::none();
        let tris = &w.tris;
        if w.bvh
            .ray_traverse(ray, &mut hit, |r, id| tris[id].intersect(r))
        {
            let p = w.prims[hit.primitive_id as usize];
            Some((hit.t, p.normal, p.surface))
        } else {
            None
        }
    }

    /// Which of four rays that have just refracted out of convex object `left` (origins and
    /// directions as x, y and z vectors) surely meet nothing: a bit per lane, from the
    /// early outs of [`FrameScene::intersect_leaving`] (light spheres, then the box) without
    /// its traversal, each lane's answer theirs, operation for operation. A clear bit says
    /// only "maybe".
    #[inline]
    pub fn misses_all_leaving4(&self, left: u32, o: [Vec4; 3], d: [Vec4; 3]) -> u32 {
        let Some(Some(w)) = self.without.get(left as usize) else {
            return 0;
        };
        w.may_meet4(o, d) ^ 0b1111
    }

    /// Whether a ray that has just refracted out of convex object `left` ends at its next
    /// hit: it can meet only emitters or leave the scene, so it spawns no rays and draws
    /// no samples, and it may be traced at once rather than queued.
    #[inline]
    pub fn leaving_ends(&self, left: u32) -> bool {
        matches!(self.without.get(left as usize), Some(Some(w)) if w.emitters_only)
    }

    /// Whether anything lies between `o` and `o + d · tmax`.
    #[inline]
    pub fn occluded(&self, o: Vec3, d: Vec3, tmax: f32) -> bool {
        let Some(bvh) = self.bvh.as_ref() else {
            return false;
        };
        let ray = Ray::new(Vec3A::from(o), Vec3A::from(d), 0.0, tmax);
        let tris = &self.tris;
        !bvh.ray_traverse_miss(ray, |r, id| tris[id].intersect(r))
    }

    /// The hull of surface `s` if it is a convex dielectric.
    #[inline]
    pub fn hull(&self, s: u32) -> Option<&Hull> {
        match self.surfaces.get(s as usize)? {
            Surface::Dielectric { hull, .. } => hull.as_deref(),
            _ => None,
        }
    }

    /// The frame lit by an environment map as well (smooth radiance: strata are traced).
    pub fn with_environment(mut self, environment: Option<Arc<Environment>>) -> FrameScene {
        self.has_smooth_emission |= environment.is_some();
        self.environment = environment;
        self
    }

    /// Number of triangles.
    pub fn triangle_count(&self) -> usize {
        self.tris.len()
    }
}

/// BVH build settings. A gem is a few hundred triangles, so the build costs tens of
/// microseconds and the BVH is rebuilt every frame. On the brilliant a BVH2 with up to 3
/// triangles per leaf traced closest hits 17 % faster than obvhs's CWBVH (152 vs 184 ns per
/// ray, BENCHMARKS.md), so the flat frame scene uses the BVH2.
fn bvh_params() -> BvhBuildParams {
    BvhBuildParams {
        max_prims_per_leaf: 3,
        ..BvhBuildParams::medium_build()
    }
}

/// The posed entities with component `T`, in the order of the sequence file whatever the
/// ECS storage order.
fn in_spawn_order<T: hecs::Component + Clone>(world: &World) -> Vec<(Transform, T)> {
    let mut v: Vec<(SpawnOrder, Transform, T)> = world
        .query::<(&SpawnOrder, &Transform, &T)>()
        .iter()
        .map(|(o, t, c)| (*o, *t, c.clone()))
        .collect();
    v.sort_by_key(|e| e.0);
    v.into_iter().map(|(_, t, c)| (t, c)).collect()
}

/// Builds the frame scene from the posed world.
pub fn extract(world: &World, background: &Spectrum, aspect: f32) -> FrameScene {
    extract_cancellable(world, background, aspect, &crate::cancel::NEVER)
        .expect("a flag that is never raised does not cancel")
}

/// [`extract`], abandoned (`None`) once `stop` is non-zero: polled between lights and
/// between gems, so tens of thousands of them do not delay a signal. The BVH build of one
/// huge mesh cannot be polled (obvhs has no hook), nor can a single mesh's transform; those
/// are bounded by the mesh size the validation allows.
pub fn extract_cancellable(
    world: &World,
    background: &Spectrum,
    aspect: f32,
    stop: &AtomicUsize,
) -> Option<FrameScene> {
    let cancelled = || stop.load(Ordering::Relaxed) != 0;
    let mut tris: Vec<Triangle> = Vec::new();
    let mut prims: Vec<Prim> = Vec::new();
    let mut surfaces: Vec<Surface> = Vec::new();

    // Distinct line wavelengths, in a fixed order.
    let mut lines: Vec<f32> = background.spikes().iter().map(|s| s.lambda).collect();
    let lights_in: Vec<(Transform, Light)> = in_spawn_order(world);
    for (_, l) in &lights_in {
        lines.extend(l.spectrum.spikes().iter().map(|s| s.lambda));
    }
    lines.sort_by(f32::total_cmp);
    lines.dedup();

    let push_mesh = |tris: &mut Vec<Triangle>,
                     prims: &mut Vec<Prim>,
                     t: &Transform,
                     m: &crate::shapes::Mesh,
                     surface: u32| {
        let mat = t.matrix();
        let mut out = Vec::with_capacity(m.triangles.len());
        for i in 0..m.triangles.len() {
            let [a, b, c] = m.corners(i).map(|p| mat.transform_point3(p));
            let n = (b - a).cross(c - a);
            if n.length_squared() == 0.0 {
                continue;
            }
            tris.push(Triangle {
                v0: a.into(),
                v1: b.into(),
                v2: c.into(),
            });
            prims.push(Prim {
                normal: n.normalize(),
                surface,
            });
            out.push([a, b, c]);
        }
        out
    };

    let mut lights = Vec::new();
    let mut has_smooth_emission = !background.smooth.is_zero();
    for (t, l) in &lights_in {
        if cancelled() {
            return None;
        }
        let surface = surfaces.len() as u32;
        surfaces.push(Surface::Emitter {
            light: lights.len() as u32,
        });
        let wt = push_mesh(&mut tris, &mut prims, t, &l.mesh, surface);
        let areas: Vec<f32> = wt
            .iter()
            .map(|[a, b, c]| 0.5 * (*b - *a).cross(*c - *a).length())
            .collect();
        let area: f32 = areas.iter().sum();
        let mut acc = 0.0;
        let cdf = areas
            .iter()
            .map(|a| {
                acc += a / area;
                acc
            })
            .collect();
        let cone = Cone::of(l.cone_deg);
        let radiance = match (l.strength, cone) {
            (Strength::Radiance(r), _) => r,
            (Strength::Power(p), Cone::Lambert) => p / (std::f32::consts::PI * area),
            // A beam's emission is its irradiance across the beam.
            (Strength::Power(p), Cone::Collimated) => p / area,
            (Strength::Power(p), c) => p / (c.projected_solid_angle() * area),
        };
        let spectrum = l.spectrum.scale(radiance);
        has_smooth_emission |= !spectrum.smooth.is_zero();
        lights.push(Emitter {
            emission: Emission::new(&spectrum, &lines),
            normals: wt
                .iter()
                .map(|[a, b, c]| (*b - *a).cross(*c - *a).normalize())
                .collect(),
            tris: wt,
            cdf,
            area,
            cone,
            axis: (t.rotation * Vec3::NEG_Z).normalize(),
        });
    }

    let gems: Vec<(Transform, Gem)> = in_spawn_order(world);
    let mut specular_bounds = Vec::new();
    for (t, g) in &gems {
        if cancelled() {
            return None;
        }
        let surface = surfaces.len() as u32;
        surfaces.push(match &g.material {
            Material::Dielectric(d) => Surface::Dielectric {
                hull: (!g.mesh.planes.is_empty())
                    .then(|| Box::new(Hull::new(&g.mesh.planes, &g.mesh.positions, t))),
                disperses: d.model.disperses(),
                n_const: d.model.n(587.6) as f32,
                n_grid: Box::new(Smooth::from_fn(|l| d.model.n(l as f64) as f32)),
                absorption: d.absorption.map(Box::new),
                model: d.model.clone(),
            },
            Material::Mirror { reflectance } => Surface::Mirror {
                reflectance: Box::new(*reflectance),
            },
            Material::Diffuse { albedo } => Surface::Diffuse {
                albedo: Box::new(*albedo),
            },
        });
        let wt = push_mesh(&mut tris, &mut prims, t, &g.mesh, surface);
        if !matches!(g.material, Material::Diffuse { .. }) && !wt.is_empty() {
            let (c, r) = bounding_sphere(wt.iter().flatten().copied());
            specular_bounds.push((c, r * (1.0 + 1e-4) + 1e-6));
        }
    }

    if cancelled() {
        return None;
    }
    let start = std::time::Instant::now();
    let prims_in = prims.clone();
    let (bvh, rt, prims) = if tris.is_empty() {
        (None, Vec::new(), Vec::new())
    } else {
        let bvh = build_bvh2_from_tris(&tris, bvh_params(), &mut Duration::default());
        let rt: Vec<RtTriangle> = bvh
            .primitive_indices
            .iter()
            .map(|&i| RtTriangle::from(&tris[i as usize]))
            .collect();
        let p: Vec<Prim> = bvh
            .primitive_indices
            .iter()
            .map(|&i| prims[i as usize])
            .collect();
        (Some(bvh), rt, p)
    };
    let convex: Vec<u32> = (0..surfaces.len() as u32)
        .filter(|&i| {
            matches!(
                &surfaces[i as usize],
                Surface::Dielectric { hull: Some(_), .. }
            )
        })
        .collect();
    let mut without: Vec<Option<Without>> = (0..surfaces.len()).map(|_| None).collect();
    if convex.len() <= MAX_WITHOUT && tris.len() <= MAX_WITHOUT_TRIANGLES {
        // The largest coordinate of the scene (for the fans' rounding, to which a ray's
        // origin adds its own).
        let extent = tris
            .iter()
            .flat_map(|t| [t.v0, t.v1, t.v2])
            .fold(0.0f32, |m, v| m.max(v.abs().max_element()));
        for &x in &convex {
            let keep: Vec<usize> = (0..tris.len())
                .filter(|&i| prims_in[i].surface != x)
                .collect();
            if keep.is_empty() {
                continue;
            }
            let sub: Vec<Triangle> = keep.iter().map(|&i| tris[i]).collect();
            let b = build_bvh2_from_tris(&sub, bvh_params(), &mut Duration::default());
            let emitters_only = keep.iter().all(|&i| {
                matches!(
                    surfaces[prims_in[i].surface as usize],
                    Surface::Emitter { .. }
                )
            });
            let surface: Vec<u32> = keep.iter().map(|&i| prims_in[i].surface).collect();
            let in_order: Vec<Triangle> = b
                .primitive_indices
                .iter()
                .map(|&i| sub[i as usize])
                .collect();
            let prims: Vec<Prim> = b
                .primitive_indices
                .iter()
                .map(|&i| prims_in[keep[i as usize]])
                .collect();
            without[x as usize] = Some(Without {
                fans: fans_of(&in_order, &prims, extent),
                emitters_only,
                bounds: b.nodes[0].aabb,
                spheres: surface_spheres(&sub, &surface),
                tris: in_order.iter().map(RtTriangle::from).collect(),
                prims,
                bvh: b,
            });
        }
    }
    let outside = match convex[..] {
        [x] if without[x as usize].is_some() => {
            let (stone, ids): (Vec<Triangle>, Vec<u32>) = tris
                .iter()
                .zip(&prims_in)
                .filter(|(_, p)| p.surface == x)
                .map(|(t, p)| (*t, p.surface))
                .unzip();
            outside_of(x, &surfaces, (&rt, &prims), surface_spheres(&stone, &ids))
        }
        _ => None,
    };
    let bvh_seconds = start.elapsed().as_secs_f64();

    let cam = world
        .query::<&Camera>()
        .iter()
        .next()
        .copied()
        .expect("a resolved world has a camera");
    let forward = (cam.target - cam.position).normalize();
    let right = forward.cross(cam.up).normalize();
    let up = right.cross(forward);

    Some(FrameScene {
        bvh,
        tris: rt,
        prims,
        surfaces,
        lights,
        background: Emission::new(background, &lines),
        environment: None,
        lines,
        has_smooth_emission,
        camera: CameraFrame {
            origin: cam.position,
            forward,
            right,
            up,
            tan_half: (cam.fov_deg.to_radians() / 2.0).tan(),
            aspect,
            aperture: cam.aperture,
            focus: cam
                .focus_distance
                .unwrap_or(cam.position.distance(cam.target)),
        },
        specular_bounds,
        bvh_seconds,
        without,
        outside,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The four-lane early outs give each lane the scalar test's answer: for rays leaving a
    /// brilliant under a rectangle and a disk light in every direction, and from anywhere
    /// around the lights; and under one flat, unturned rectangle, whose box is far thinner
    /// than its sphere (rays that pass the sphere and miss the box).
    #[test]
    fn the_four_lane_early_outs_are_the_scalar_ones() {
        let lit = r#"lights: [(shape: Rect(width: 0.25, height: 0.25), emission: (spectrum: D65, strength: Radiance(60.0)),
                      transform: (translation: (0.621, 1.7, 2.318)), target: (0.0, 0.0, 0.0)),
                     (shape: Disk(radius: 1.6), emission: (spectrum: F11, strength: Radiance(1.0)),
                      transform: (translation: (0.0, 3.0, 0.0)), target: (0.0, 0.0, 0.0))]"#;
        let flat = r#"lights: [(shape: Rect(width: 2.0, height: 2.0), emission: (spectrum: D65, strength: Radiance(1.0)),
                      transform: (translation: (0.0, 0.0, 1.5)))]"#;
        for lights in [lit, flat] {
            let text = format!(
                r#"(name: "b", camera: (position: (0.0, 2.6, 1.75), target: (0.0, 0.0, 0.0)), {lights},
                    gems: [(shape: Brilliant(), material: Dielectric(index: Preset("diamond")))])"#
            );
            let spec = crate::scene::sequence::parse(&text, "<test>").unwrap();
            let scene =
                crate::scene::resolve::resolve(spec, "<test>", std::path::Path::new(".")).unwrap();
            let fs = extract(&scene.world, &scene.background, 1.0);
            let stone = fs.surfaces.len() as u32 - 1;
            let w = fs.without[stone as usize]
                .as_ref()
                .expect("a scene without the stone");
            let (mut may, mut boxed, mut all) = (0, 0, 0);
            for i in 0..40_000u32 {
                let u = |k: u32| crate::trace::sampler::radical_inverse2(i * 4 + k);
                let v = |k: u32| ((i * 4 + k) as f32 * 0.618_034).fract();
                let ray = |k: u32| {
                    let (z, phi) = (1.0 - 2.0 * u(k), std::f32::consts::TAU * v(k));
                    let r = (1.0 - z * z).max(0.0).sqrt();
                    let d = Vec3::new(r * phi.cos(), z, r * phi.sin());
                    if i % 2 == 0 {
                        (d * 0.4, d.lerp(Vec3::Y, 0.3 * v(k + 1)).normalize())
                    } else {
                        let o = Vec3::new(u(k + 1), v(k + 2), u(k + 3)) * 8.0 - Vec3::splat(4.0);
                        (o, d)
                    }
                };
                let rays: [(Vec3, Vec3); 4] = std::array::from_fn(|k| ray(k as u32));
                let v4 = |f: fn(Vec3) -> f32, at: fn(&(Vec3, Vec3)) -> Vec3| {
                    Vec4::from_array(rays.map(|r| f(at(&r))))
                };
                let o = [
                    v4(|p| p.x, |r| r.0),
                    v4(|p| p.y, |r| r.0),
                    v4(|p| p.z, |r| r.0),
                ];
                let d = [
                    v4(|p| p.x, |r| r.1),
                    v4(|p| p.y, |r| r.1),
                    v4(|p| p.z, |r| r.1),
                ];
                let four = w.may_meet4(o, d);
                assert_eq!(fs.misses_all_leaving4(stone, o, d), four ^ 0b1111);
                for (k, (o, d)) in rays.iter().enumerate() {
                    let one = w.may_meet(*o, *d, f32::INFINITY).is_some();
                    assert_eq!(
                        four & (1 << k) != 0,
                        one,
                        "ray {i}, lane {k}: {o} along {d}"
                    );
                    may += u32::from(one);
                    boxed += u32::from(!one && may_meet(&w.spheres, *o, *d));
                    all += 1;
                }
            }
            assert!(
                may > 1000 && may < all / 2,
                "{may} of {all} may meet a light"
            );
            if lights == flat {
                assert!(boxed > 1000, "{boxed} pass the sphere and miss the box");
            }
        }
    }

    /// The exit search from a guess (one lane, and four lanes against one facet) is the
    /// plain search over every plane, bit for bit, on cuts with many facets meeting at
    /// their corners, for rays aimed anywhere and at points just inside each corner.
    #[test]
    fn exits_from_any_guess_are_the_full_search() {
        use crate::shapes::{gem_mesh, Shape};
        let shapes = [
            Shape::Brilliant(Default::default()),
            Shape::Emerald(Default::default()),
            Shape::Oval(Default::default()),
            Shape::Pear(Default::default()),
            Shape::Marquise(Default::default()),
            Shape::Cushion(Default::default()),
            Shape::Princess(Default::default()),
            Shape::Octahedron { radius: 1.0 },
        ];
        let t = Transform {
            translation: Vec3::new(0.3, -0.2, 0.1),
            rotation: glam::Quat::from_euler(glam::EulerRot::YXZ, 0.4, 0.3, -0.2),
            scale: 1.3,
        };
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let mut u = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 40) as f32 / (1u64 << 24) as f32
        };
        for shape in shapes {
            let m = gem_mesh(&shape).unwrap();
            let hull = Hull::new(&m.planes, &m.positions, &t);
            let verts: Vec<Vec3> = m
                .positions
                .iter()
                .map(|&v| t.matrix().transform_point3(v))
                .collect();
            let centre = verts.iter().sum::<Vec3>() / verts.len() as f32;
            let planes = hull.planes() as u32;
            let (mut sure, mut rays) = (0, 0);
            for k in 0..20000 {
                // From inside (a point between the centre and a vertex), toward a random
                // direction or just inside a corner.
                let v = verts[k % verts.len()];
                let o = centre + 0.9 * u() * (v - centre);
                let aim = verts[(k * 7 + 3) % verts.len()];
                let edge = aim.lerp(verts[(k * 11 + 5) % verts.len()], u());
                let d4: [Vec3; 4] = std::array::from_fn(|q| {
                    // Offsets from 1e-6 to 1e-3 of the size: inside and outside the margin.
                    let near = 10f32.powf(-6.0 + 3.0 * u()) * (q as f32 + u());
                    let d = match k % 4 {
                        0 | 2 => Vec3::new(u() - 0.5, u() - 0.5, u() - 0.5),
                        1 => aim + (centre - aim) * near - o,
                        // Toward a point between two vertices (on an edge or across a
                        // facet), just inside.
                        _ => edge + (centre - edge) * near - o,
                    };
                    d.normalize()
                });
                let want: [Option<(f32, u32)>; 4] = d4.map(|d| hull.exit_index(o, d));
                for (q, &d) in d4.iter().enumerate() {
                    for guess in [0, (k as u32 * 13) % planes, want[q].map_or(0, |w| w.1)] {
                        assert_eq!(hull.exit_near(o, d, guess), want[q], "{shape:?} {o} {d}");
                    }
                }
                let lanes = |f: fn(Vec3) -> f32| Vec4::from_array(d4.map(f));
                let dv = [lanes(|d| d.x), lanes(|d| d.y), lanes(|d| d.z)];
                let ov = [Vec4::splat(o.x), Vec4::splat(o.y), Vec4::splat(o.z)];
                for j in 0..planes {
                    let (mask, tv) = hull.leaves_by4(ov, dv, j);
                    for q in 0..4 {
                        if mask & (1 << q) != 0 {
                            sure += 1;
                            assert_eq!(Some((tv[q].max(0.0), j)), want[q], "{shape:?} {o}");
                        }
                    }
                }
                rays += 4;
            }
            // The four-lane test is not vacuous: it takes most random rays (half the rays
            // here; the other half aim just inside corners and edges, where it may decline).
            assert!(sure > rays / 4, "{shape:?}: {sure} of {rays}");
            // Degenerate directions (a NaN from upstream, a zero vector) get the full
            // search's answer from every guess too.
            for d in [
                Vec3::NAN,
                Vec3::new(f32::NAN, 0.3, 0.1),
                Vec3::ZERO,
                Vec3::new(0.0, 0.0, f32::INFINITY),
                Vec3::new(1e-30, 0.0, 0.0),
            ] {
                for guess in 0..planes {
                    assert_eq!(
                        hull.exit_near(centre, d, guess),
                        hull.exit_index(centre, d),
                        "{d}"
                    );
                }
            }
        }
    }

    /// A facet's plane that shares only a corner with it is still tested where the facets
    /// are nearly coplanar (a flat four-sided roof, whose opposite faces meet only at the
    /// apex: there the apex is a degenerate corner and every touching plane is kept), and
    /// not where they meet at a steep angle.
    #[test]
    fn corner_neighbours_are_tested_where_they_come_close() {
        use crate::shapes::{convex_from_planes, Plane};
        let roof = |slope: f64| {
            let n = |x: f64, y: f64, z: f64| glam::DVec3::new(x, y, z).normalize();
            let mut p = vec![Plane {
                n: n(0.0, 0.0, -1.0),
                d: 0.0,
                facet: 0,
            }];
            for (i, (x, y)) in [(1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0)]
                .iter()
                .enumerate()
            {
                let n = n(slope * x, slope * y, 1.0);
                p.push(Plane {
                    n,
                    d: n.z * slope,
                    facet: i as u32 + 1,
                });
            }
            let m = convex_from_planes(&p).unwrap();
            let planes: Vec<(Vec3, f32)> = p.iter().map(|p| (p.n.as_vec3(), p.d as f32)).collect();
            // Roof face +x against its opposite face −x (index 2).
            needed_neighbours(&planes, &m.positions, 1, 1e-4, 1e-4).contains(&2)
        };
        assert!(roof(1e-3), "a nearly flat roof's opposite face is tested");
        assert!(!roof(1.0), "a steep roof's opposite face is not");
    }

    /// The sphere test before an escape's traversal may only skip rays that meet nothing:
    /// every ray that hits one of a few scattered quads passes it, and most that miss fail it.
    #[test]
    fn the_light_spheres_never_skip_a_hit() {
        let mut tris = Vec::new();
        let mut surface = Vec::new();
        for k in 0..6u32 {
            let a = k as f32 * 1.047;
            let c = Vec3A::new(2.4 * a.cos(), 1.7, 2.4 * a.sin());
            let (u, v) = (Vec3A::new(-a.sin(), 0.0, a.cos()) * 0.125, Vec3A::Y * 0.125);
            let q = [c - u - v, c + u - v, c + u + v, c - u + v];
            tris.push(Triangle {
                v0: q[0],
                v1: q[1],
                v2: q[2],
            });
            tris.push(Triangle {
                v0: q[0],
                v1: q[2],
                v2: q[3],
            });
            surface.extend([k, k]);
        }
        let spheres = surface_spheres(&tris, &surface);
        assert_eq!(spheres.len(), 2);
        let rt: Vec<RtTriangle> = tris.iter().map(RtTriangle::from).collect();
        let (mut hits, mut culled) = (0, 0);
        for i in 0..100_000u32 {
            let u1 = crate::trace::sampler::radical_inverse2(i);
            let u2 = (i as f32 * 0.618_034).fract();
            let (z, phi) = (1.0 - 2.0 * u1, std::f32::consts::TAU * u2);
            let r = (1.0 - z * z).max(0.0).sqrt();
            let d = Vec3::new(r * phi.cos(), z, r * phi.sin());
            let o = Vec3::new(0.1, 0.05, -0.07);
            let ray = Ray::new(Vec3A::from(o), Vec3A::from(d), 0.0, f32::INFINITY);
            let hit = rt.iter().any(|t| t.intersect(&ray) < f32::INFINITY);
            let may = may_meet(&spheres, o, d);
            assert!(may || !hit, "a hit was skipped: {d}");
            hits += hit as u32;
            culled += !may as u32;
        }
        assert!(hits > 100, "{hits}");
        assert!(culled > 90_000, "{culled}");
    }
}
