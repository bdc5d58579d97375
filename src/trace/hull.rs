//! The convex hull of a stone as planes, and the exits of rays inside it.
//!
//! A ray inside a convex object can only leave through one of its facets, so its next hit
//! is the nearest plane it moves toward: a few four-wide steps instead of a BVH traversal.
//! From a guess learned per facet and direction (`Guesses`), checked against the planes
//! that bound the guessed facet, most exits cost one plane and its neighbours; the answer is
//! always the full search's, bit for bit.

use glam::{Vec3, Vec4};

use crate::scene::components::Transform;
use crate::wide::F;

/// The facet planes of a convex object in world space, four planes to a SIMD vector.
///
/// A ray inside a convex object can only leave it through one of its facets, and objects do
/// not overlap, so its next hit is the nearest plane it moves toward:
/// `t = min over n·d > 0 of (d_i − n·o) / (n·d)`. For a brilliant that is 23 four-wide steps
/// instead of a BVH traversal, and it cannot hit the facet the ray started from.
#[derive(Clone, Debug, Default)]
pub struct Hull {
    pub(crate) nx: Vec<Vec4>,
    pub(crate) ny: Vec<Vec4>,
    pub(crate) nz: Vec<Vec4>,
    pub(crate) d: Vec<Vec4>,
    /// The planes in file order, as [`Hull::exit_index`] numbers them.
    pub(crate) by_index: Vec<(Vec3, f32)>,
    /// Per plane, the planes that touch its facet polygon (share an edge or a vertex):
    /// `nbr[nbr_start[j]..nbr_start[j + 1]]`. See [`Hull::exit_near`].
    pub(crate) nbr: Vec<u32>,
    pub(crate) nbr_start: Vec<u32>,
    /// The plane of each entry of `nbr`, (n_x, n_y, n_z, d), for [`Hull::leaves_by`].
    pub(crate) nbr_plane: Vec<[f32; 4]>,
    /// The same neighbour planes four to a vector, (n_x, n_y, n_z, d) each, padded with
    /// planes no point comes near: `nbr4[nbr4_start[j]..nbr4_start[j + 1]]`.
    pub(crate) nbr4: Vec<[Vec4; 4]>,
    pub(crate) nbr4_start: Vec<u32>,
    /// How far inside its facet an exit point must be for [`Hull::exit_near`] to trust
    /// it: [`MARGIN`] times the hull's extent, far above the rounding of the distances
    /// `exit` compares.
    pub(crate) margin: f32,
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
                [n.x, n.y, n.z, d]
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
    pub(crate) fn groups(&self) -> impl Iterator<Item = [Vec4; 4]> + '_ {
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

    /// The fast path of [`Hull::exit_near`] for W rays at once against one facet `j`: a
    /// bit per lane that surely leaves through `j` (`j` faces the ray and the exit point is
    /// behind every neighbouring plane by the margin), and the distances to `j`'s plane.
    /// The arithmetic is `exit_near`'s, operation for operation, so an accepted lane gets
    /// the very distance `exit_near` would return; a lane not accepted needs `exit_near`.
    #[inline(always)]
    pub fn leaves_by<const W: usize>(&self, o: [F<W>; 3], d: [F<W>; 3], j: u32) -> (u32, F<W>) {
        let s = F::<W>::splat;
        let (n, pd) = self.by_index[j as usize];
        let den = s(n.x) * d[0] + s(n.y) * d[1] + s(n.z) * d[2];
        let num = s(pd) - (s(n.x) * o[0] + s(n.y) * o[1] + s(n.z) * o[2]);
        let t = num / den;
        let (px, py, pz) = (o[0] + t * d[0], o[1] + t * d[1], o[2] + t * d[2]);
        // The largest signed distance to a neighbouring plane, per lane (two running
        // maxima, so the chain of `max` is half as long).
        let range = self.nbr_start[j as usize] as usize..self.nbr_start[j as usize + 1] as usize;
        let dist = |&[cx, cy, cz, cd]: &[f32; 4]| s(cx) * px + s(cy) * py + s(cz) * pz - s(cd);
        // Even neighbours into one maximum, odd into the other.
        let (mut even, mut odd) = (s(f32::MIN), s(f32::MIN));
        let mut pairs = self.nbr_plane[range].chunks_exact(2);
        for pair in &mut pairs {
            even = even.max(dist(&pair[0]));
            odd = odd.max(dist(&pair[1]));
        }
        if let [last] = pairs.remainder() {
            even = even.max(dist(last));
        }
        let worst = even.max(odd);
        // A NaN distance (a degenerate lane) is not sure, nor is a lane so nearly parallel
        // to the plane that `t` could overflow (|num| is bounded by the scene's extent, far
        // below 1e8), as `exit_near` is not sure of an infinite `t`.
        let sure = den.gt(s(1e-30)) & worst.le(s(-self.margin));
        (sure.bits(), t)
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
    pub(crate) fn triangle_rounding(&self, o: Vec3) -> f32 {
        TRIANGLE_ROUNDING * (self.margin / MARGIN + o.abs().max_element())
    }

    /// Whether point `p` (on facet `j`'s plane) is behind every plane that bounds `j`'s
    /// polygon by [`margin`](Hull), four neighbours at a time: the fast path of
    /// [`Hull::exit_near`] and [`Hull::enter`].
    #[inline]
    pub(crate) fn well_inside(&self, j: usize, p: Vec3) -> bool {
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
pub(crate) fn needed_neighbours(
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
pub(crate) const MARGIN: f32 = 1e-5;

/// How far outside a triangle the BVH's triangle test may take a ray, per unit of the
/// distances involved (the origin's from the scene's centre and the triangle's extent): ten
/// times the 1e-7 seen for rays from 3 to 300 units off that skim a stone's ridge.
pub(crate) const TRIANGLE_ROUNDING: f32 = 1e-6;

/// Of four per-lane best distances `t` over plane groups, with the group each came from
/// (`at`, as floats), the best by `better` (the first lane on ties) and its plane index
/// (4 × group + lane).
#[inline(always)]
pub(crate) fn best_lane(t: Vec4, at: Vec4, better: fn(f32, f32) -> bool) -> (f32, usize) {
    let (b, a) = (t.to_array(), at.to_array());
    let lane = (1..4).fold(0, |k, l| if better(b[l], b[k]) { l } else { k });
    (b[lane], 4 * a[lane] as usize + lane)
}

/// `v`'s coordinates, each in all four lanes.
#[inline(always)]
pub(crate) fn splat3(v: Vec3) -> [Vec4; 3] {
    [Vec4::splat(v.x), Vec4::splat(v.y), Vec4::splat(v.z)]
}

/// The bin of unit direction `d` for the exit guesses: the cube face it points through
/// (6), and on that face a 4 × 4 grid (edges at −1/2, 0 and 1/2 of the face's half-width),
/// 96 bins found by comparisons alone (no division: the bin is on every guess's path).
#[inline]
pub(crate) fn direction_bin(d: Vec3) -> usize {
    let a = d.abs();
    let (face, u, v, m) = if a.x >= a.y && a.x >= a.z {
        (usize::from(d.x < 0.0), d.y, d.z, a.x)
    } else if a.y >= a.z {
        (2 + usize::from(d.y < 0.0), d.x, d.z, a.y)
    } else {
        (4 + usize::from(d.z < 0.0), d.x, d.y, a.z)
    };
    let h = 0.5 * m;
    let cell = |u: f32| usize::from(u >= -h) + usize::from(u >= 0.0) + usize::from(u >= h);
    (face * 4 + cell(u)) * 4 + cell(v)
}

/// Per stone, facet a lane last reflected off (or its entry) and direction bin
/// ([`direction_bin`]): the facet such a lane last left by, the guess for the next one.
/// Only a starting point for [`Hull::exit_near`], whose answer does not depend on it, so
/// this per-thread memory cannot change a pixel. A fixed direct-mapped table keyed by a
/// hash: bounded whatever the number of stones and facets, never reset when bundles
/// alternate between stones; a collision only costs a worse guess.
///
/// [`Hull::exit_near`]: crate::trace::frame_scene::Hull::exit_near
#[derive(Default)]
pub(crate) struct Guesses {
    /// (tag, facet) per slot; allocated on first use.
    pub(crate) slots: Vec<(u32, u32)>,
}

/// Slots of [`Guesses`] (64 KiB per thread).
pub(crate) const GUESS_SLOTS: usize = 1 << 13;

impl Guesses {
    /// The slot and tag of (stone, facet left, direction bin).
    #[inline]
    pub(crate) fn key(stone: u32, from: u32, bin: usize) -> (usize, u32) {
        let k = ((stone as u64) << 40) | ((from as u64) << 8) | bin as u64;
        let h = k.wrapping_mul(0x9E37_79B9_7F4A_7C15);
        ((h >> 51) as usize, (h >> 19) as u32)
    }

    /// The guess for a stone of `planes` planes: a facet index below `planes` (a tag that
    /// matched another stone's entry must not index past this one's planes).
    #[inline]
    pub(crate) fn get(&mut self, (slot, tag): (usize, u32), planes: usize) -> u32 {
        if self.slots.is_empty() {
            self.slots = vec![(0, 0); GUESS_SLOTS];
        }
        let (t, f) = self.slots[slot];
        if t == tag && (f as usize) < planes {
            f
        } else {
            0
        }
    }

    #[inline]
    pub(crate) fn set(&mut self, (slot, tag): (usize, u32), facet: u32) {
        self.slots[slot] = (tag, facet);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
                let lanes = |f: fn(Vec3) -> f32| F::from_array(d4.map(f));
                let dv = [lanes(|d| d.x), lanes(|d| d.y), lanes(|d| d.z)];
                let ov = [F::splat(o.x), F::splat(o.y), F::splat(o.z)];
                for j in 0..planes {
                    let (mask, tv) = hull.leaves_by::<4>(ov, dv, j);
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
}
