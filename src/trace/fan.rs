//! Flat fans of triangles (a disk light's 48 slices around its centre) found by angle.
//!
//! A BVH over a fan is a poor fit: every slice's box contains the centre, so a ray that
//! hits near the middle — where light leaving a stone set above a disk light goes — visits
//! most of the boxes and tests about eight triangles (the backlit brilliant's escapes,
//! 14 % of its frame). A fan knows better: the point where a ray crosses its plane says,
//! by its angle about the centre, which one or two slices can contain it. Those candidates
//! then get the very triangle test the BVH would have run, so the hit (distance and
//! triangle) is the BVH's, bit for bit; wherever rounding could put the crossing point in
//! another bin (near the centre, grazing rays, a ray starting on the plane) the query says
//! [`FanHit::Unsure`] and the caller traverses the BVH as before.

use glam::{Vec3, Vec3A};
use obvhs::ray::Ray;
use obvhs::rt_triangle::RtTriangle;
use obvhs::triangle::Triangle;

/// Fewer slices than this are left to the BVH (a rectangle's two triangles cost little).
const MIN_SLICES: usize = 8;
/// More than this are left to the BVH too (bounds the bin table).
const MAX_SLICES: usize = 4096;
/// Angular bins per slice.
const BINS_PER_SLICE: usize = 4;
/// Relative rounding allowed for in the crossing point, per unit of the scene's extent
/// (about a hundred f32 ulps: far above the error of a few products and sums).
const ROUNDING: f32 = 1e-5;
/// Rays closer than this (cosine) to the fan's plane are left to the BVH.
const MIN_COS: f32 = 0.02;
/// A bound on [`atan2`]'s error in f32 with room to spare, radians: the polynomial's own is
/// 1e-5, rounding adds about 1e-6, and the test holds it to half of this.
const ATAN_ERROR: f32 = 3e-5;

/// What a ray meets of a fan.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FanHit {
    /// Nothing.
    Miss,
    /// Its closest triangle: distance and the triangle's index in the caller's list.
    Hit(f32, u32),
    /// Too close to call: ask the BVH.
    Unsure,
}

/// Coplanar triangles sharing one vertex, binned by angle about it.
#[derive(Clone)]
pub struct Fan {
    centre: Vec3,
    /// Unit normal of the plane (area-weighted mean of the slices').
    normal: Vec3,
    offset: f32,
    /// In-plane basis.
    e1: Vec3,
    e2: Vec3,
    /// Largest in-plane distance of a vertex from the centre.
    radius: f32,
    /// Largest distance of a vertex from the plane.
    flatness: f32,
    /// `ROUNDING` × the extent of the scene about the fan (a ray's origin adds its own).
    rounding: f32,
    /// Half the angular margin each slice's bins were widened by, radians.
    margin: f32,
    /// Bins per radian.
    bins_per_rad: f32,
    /// Per bin, its candidates' range in `candidates`.
    bin_start: Vec<u32>,
    /// Indices into `tris`, per bin in ascending order.
    candidates: Vec<u32>,
    /// The slices, as the caller's list holds them (the same test, the same bits).
    tris: Vec<RtTriangle>,
    /// The caller's index of each of `tris`.
    ids: Vec<u32>,
}

impl Fan {
    /// The fan of triangles `tris` (the caller's indices `ids`), if they are one: at least
    /// [`MIN_SLICES`] of them, all sharing a vertex, flat to 1e-4 of their radius, each
    /// spanning less than a half turn about the shared vertex. `extent` is the scene's
    /// largest coordinate; a ray's own origin adds to the rounding allowed for per call.
    pub fn new(tris: &[Triangle], ids: &[u32], extent: f32) -> Option<Fan> {
        if tris.len() < MIN_SLICES || tris.len() > MAX_SLICES || tris.len() != ids.len() {
            return None;
        }
        let corners = |t: &Triangle| [Vec3::from(t.v0), Vec3::from(t.v1), Vec3::from(t.v2)];
        let centre = corners(&tris[0])
            .into_iter()
            .find(|c| tris.iter().all(|t| corners(t).contains(c)))?;
        let sum: Vec3 = tris
            .iter()
            .map(|t| {
                let [a, b, c] = corners(t);
                (b - a).cross(c - a)
            })
            .sum();
        let normal = sum.try_normalize()?;
        let offset = normal.dot(centre);
        let all = || tris.iter().flat_map(corners);
        let flatness = all()
            .map(|p| (normal.dot(p) - offset).abs())
            .fold(0.0f32, f32::max);
        let radius = all().map(|p| p.distance(centre)).fold(0.0f32, f32::max);
        // (Written so that a NaN fails too.)
        let flat = radius > 0.0 && flatness <= 1e-4 * radius;
        if !flat {
            return None;
        }
        let e1 = normal.any_orthonormal_vector();
        let e2 = normal.cross(e1);
        let angle = |p: Vec3| {
            let q = (p - centre).as_dvec3();
            q.dot(e2.as_dvec3()).atan2(q.dot(e1.as_dvec3()))
        };
        let tau = std::f64::consts::TAU;
        let bins = BINS_PER_SLICE * tris.len();
        let width = tau / bins as f64;
        // Each slice's arc widened by half a bin either side.
        let margin = 0.5 * width;
        let mut per_bin: Vec<Vec<u32>> = vec![Vec::new(); bins];
        for (k, t) in tris.iter().enumerate() {
            let rim: Vec<Vec3> = corners(t).into_iter().filter(|p| *p != centre).collect();
            let [a, b] = rim[..] else {
                return None;
            };
            let (alpha, beta) = (angle(a), angle(b));
            let span = (beta - alpha).rem_euclid(tau);
            let (from, span) = if span <= std::f64::consts::PI {
                (alpha, span)
            } else {
                (beta, tau - span)
            };
            if span >= std::f64::consts::PI * 0.9 {
                return None;
            }
            let first = ((from - margin + std::f64::consts::PI) / width).floor() as i64;
            let last = ((from + span + margin + std::f64::consts::PI) / width).floor() as i64;
            for bin in first..=last {
                per_bin[bin.rem_euclid(bins as i64) as usize].push(k as u32);
            }
        }
        let mut bin_start = Vec::with_capacity(bins + 1);
        let mut candidates = Vec::new();
        bin_start.push(0);
        for b in &mut per_bin {
            b.sort_unstable();
            b.dedup();
            candidates.extend_from_slice(b);
            bin_start.push(candidates.len() as u32);
        }
        let scale = 1.0 + extent + centre.abs().max_element() + radius;
        Some(Fan {
            centre,
            normal,
            offset,
            e1,
            e2,
            radius,
            flatness,
            rounding: ROUNDING * scale,
            margin: (0.5 * margin) as f32,
            bins_per_rad: (1.0 / width) as f32,
            bin_start,
            candidates,
            tris: tris.iter().map(RtTriangle::from).collect(),
            ids: ids.to_vec(),
        })
    }

    /// The closest triangle the ray from `o` along `d` meets closer than `tmax`, found as
    /// `Bvh2::ray_traverse` with the triangle test `RtTriangle::intersect` would find it
    /// (the same candidates tested in the same way), or [`FanHit::Unsure`]. Where two
    /// slices both take the ray (through their shared spoke) this keeps the nearer, the
    /// traversal the one it meets first: their distances are an ulp or so apart.
    #[inline]
    pub fn hit(&self, o: Vec3, d: Vec3, tmax: f32) -> FanHit {
        let den = self.normal.dot(d);
        let len = d.length();
        let steep = den.abs() > MIN_COS * len;
        if !steep {
            return FanHit::Unsure;
        }
        let height = self.normal.dot(o) - self.offset;
        // The rounding grows with the origin's distance too (a camera far off).
        let rounding = self.rounding + ROUNDING * o.abs().max_element();
        let slack = self.flatness + rounding;
        if height.abs() <= slack {
            return FanHit::Unsure;
        }
        let t = -height / den;
        // Moving away from a plane every slice lies within `slack` of, or crossing it
        // (to within that and the rounding of `t`) beyond `tmax`.
        if t < 0.0 || t - (slack / den.abs() + 1e-6 * t) > tmax {
            return FanHit::Miss;
        }
        let q = o + t * d - self.centre;
        let (u, v) = (q.dot(self.e1), q.dot(self.e2));
        let r = (u * u + v * v).sqrt();
        // How far the crossing point may be from where any slice's plane is crossed.
        let error = slack * len / den.abs() + rounding;
        if r - error > self.radius {
            return FanHit::Miss;
        }
        if error + ATAN_ERROR * r > self.margin * r {
            return FanHit::Unsure;
        }
        let a = atan2(v, u) + std::f32::consts::PI;
        let bins = self.bin_start.len() - 1;
        let bin = ((a * self.bins_per_rad) as usize).min(bins - 1);
        let ray = Ray::new(Vec3A::from(o), Vec3A::from(d), 0.0, f32::INFINITY);
        let (mut best, mut at) = (tmax, u32::MAX);
        let range = self.bin_start[bin] as usize..self.bin_start[bin + 1] as usize;
        for &k in &self.candidates[range] {
            let t = self.tris[k as usize].intersect(&ray);
            if t < best {
                (best, at) = (t, k);
            }
        }
        match self.ids.get(at as usize) {
            Some(&id) => FanHit::Hit(best, id),
            None => FanHit::Miss,
        }
    }
}

/// atan2(y, x) in (−π, π], to within 1e-5 rad (the polynomial of Abramowitz and Stegun
/// 4.4.49 on [0, 1], extended by symmetry): plain arithmetic, the same on every machine.
#[inline]
fn atan2(y: f32, x: f32) -> f32 {
    let (ax, ay) = (x.abs(), y.abs());
    let (lo, hi) = (ax.min(ay), ax.max(ay));
    if hi == 0.0 {
        return 0.0;
    }
    let z = lo / hi;
    let z2 = z * z;
    let mut a = z
        * (0.999_866
            + z2 * (-0.330_299_5 + z2 * (0.180_141 + z2 * (-0.085_133 + z2 * 0.020_835_1))));
    if ay > ax {
        a = std::f32::consts::FRAC_PI_2 - a;
    }
    if x < 0.0 {
        a = std::f32::consts::PI - a;
    }
    if y < 0.0 {
        -a
    } else {
        a
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::{Mat4, Quat};

    /// A disk of 48 slices as `emitter_mesh` builds it, turned and moved.
    fn disk(radius: f32, m: Mat4) -> Vec<Triangle> {
        let p = |k: u32| {
            let a = (k % 48) as f32 / 48.0 * std::f32::consts::TAU;
            m.transform_point3(Vec3::new(radius * a.cos(), radius * a.sin(), 0.0))
        };
        let c = m.transform_point3(Vec3::ZERO);
        (0..48)
            .map(|k| Triangle {
                v0: c.into(),
                v1: p(k + 1).into(),
                v2: p(k).into(),
            })
            .collect()
    }

    /// The BVH's answer: the closest of all triangles by the same test (first on ties).
    fn brute(tris: &[RtTriangle], o: Vec3, d: Vec3) -> Option<(f32, u32)> {
        let ray = Ray::new(Vec3A::from(o), Vec3A::from(d), 0.0, f32::INFINITY);
        let mut best = None;
        for (k, t) in tris.iter().enumerate() {
            let t = t.intersect(&ray);
            if t < best.map_or(f32::INFINITY, |(b, _)| b) {
                best = Some((t, k as u32));
            }
        }
        best
    }

    /// Rays from a stone-sized region toward the disk (at random, and aimed within 1e-6 to
    /// 1e-2 of its centre, its spokes and its rim), and grazing ones: every sure answer is
    /// the brute-force closest hit, bit for bit, and away from the centre almost every
    /// answer is sure.
    #[test]
    fn a_fan_finds_the_closest_hit_of_all_its_slices() {
        let m = Mat4::from_rotation_translation(
            Quat::from_rotation_x(1.3) * Quat::from_rotation_z(0.4),
            Vec3::new(0.2, -1.5, 0.1),
        );
        let ids: Vec<u32> = (0..48).map(|k| 100 + k).collect();
        let tris = disk(3.0, m);
        let fan = Fan::new(&tris, &ids, 3.0).expect("a disk is a fan");
        let rt: Vec<RtTriangle> = tris.iter().map(RtTriangle::from).collect();
        // Unsure answers away from the centre (where they are expected within 1e-2).
        let (mut unsure, mut hits, mut n) = (0u32, 0u32, 0u32);
        // Uniform numbers from the project's counter-based sampler.
        let mut rng = crate::trace::sampler::Sampler::photon(7, 0, 0);
        let mut u = || rng.next_photon();
        for i in 0..200_000u32 {
            let o = Vec3::new(u() - 0.5, u() - 0.5, u() - 0.5) * 0.8;
            let target = match i % 5 {
                0 => Vec3::new(u() * 8.0 - 4.0, u() * 8.0 - 4.0, 0.0),
                // Near the centre.
                1 => Vec3::new(u() - 0.5, u() - 0.5, 0.0) * 10f32.powf(-6.0 + 4.0 * u()),
                // Near a spoke or the rim.
                k => {
                    let a = (i / 5 % 48) as f32 / 48.0 * std::f32::consts::TAU
                        + (u() - 0.5) * 10f32.powf(-6.0 + 4.0 * u());
                    let r = if k == 2 {
                        3.0 * u()
                    } else {
                        3.0 * (1.0 + (u() - 0.5) * 10f32.powf(-6.0 + 4.0 * u()))
                    };
                    Vec3::new(r * a.cos(), r * a.sin(), 0.0)
                }
            };
            let mut d = (m.transform_point3(target) - o).normalize();
            if i % 97 == 0 {
                // Grazing, or away from the disk.
                d = (d + m.transform_vector3(Vec3::Z) * (u() - 0.5) * 0.1).normalize();
            }
            n += 1;
            let want = brute(&rt, o, d);
            match fan.hit(o, d, f32::INFINITY) {
                FanHit::Unsure => unsure += u32::from(i % 5 != 1),
                FanHit::Miss => assert_eq!(want, None, "ray {i}"),
                FanHit::Hit(t, id) => {
                    let (wt, wk) = want.unwrap_or_else(|| panic!("ray {i}: a hit the slices miss"));
                    assert_eq!(t.to_bits(), wt.to_bits(), "ray {i}");
                    assert_eq!(id, 100 + wk, "ray {i}");
                    hits += 1;
                    // Asked for hits closer than a limit: not one at or beyond it.
                    assert_ne!(fan.hit(o, d, t), FanHit::Hit(t, id), "ray {i}");
                    assert!(matches!(
                        fan.hit(o, d, t * 0.999),
                        FanHit::Miss | FanHit::Unsure
                    ));
                    assert_eq!(fan.hit(o, d, t * 1.001), FanHit::Hit(t, id), "ray {i}");
                }
            }
        }
        assert!(hits > n / 3, "{hits} of {n}");
        assert!(unsure < n / 100, "{unsure} of {n} unsure");
        eprintln!("{hits} hits, {unsure} unsure of {n}");
    }

    /// What makes a sure answer right whatever the rounding: each bin lists every slice
    /// that holds an angle within the query's allowance (`margin`) of the bin.
    #[test]
    fn every_bin_lists_the_slices_within_the_allowance_of_it() {
        // The disk turned about its axis in steps of a twentieth of a bin: spokes anywhere
        // between bin edges.
        for turn in 0..20 {
            let twist = Quat::from_rotation_z(turn as f32 / 20.0 * std::f32::consts::TAU / 192.0);
            let m = Mat4::from_rotation_translation(Quat::from_rotation_x(0.7) * twist, Vec3::Y);
            bins_hold_their_slices(&disk(2.0, m));
        }
    }

    fn bins_hold_their_slices(tris: &[Triangle]) {
        let ids: Vec<u32> = (0..48).collect();
        let fan = Fan::new(tris, &ids, 2.0).expect("a disk is a fan");
        let pi = std::f64::consts::PI;
        // The slice holding angle θ (from −π), by the exact angles of its spokes.
        let at = |p: Vec3A| {
            let q = (Vec3::from(p) - fan.centre).as_dvec3();
            q.dot(fan.e2.as_dvec3()).atan2(q.dot(fan.e1.as_dvec3())) + pi
        };
        let arcs: Vec<(f64, f64)> = tris.iter().map(|t| (at(t.v2), at(t.v1))).collect();
        let tau = 2.0 * pi;
        let holds = |k: usize, theta: f64| {
            let (mut a, mut b) = arcs[k];
            if (b - a).rem_euclid(tau) > pi {
                (a, b) = (b, a);
            }
            (theta - a).rem_euclid(tau) <= (b - a).rem_euclid(tau)
        };
        let bins = fan.bin_start.len() - 1;
        let width = 1.0 / fan.bins_per_rad as f64;
        let allowance = fan.margin as f64;
        for b in 0..bins {
            let list = &fan.candidates[fan.bin_start[b] as usize..fan.bin_start[b + 1] as usize];
            for s in 0..=64 {
                let theta =
                    b as f64 * width - allowance + (width + 2.0 * allowance) * s as f64 / 64.0;
                for k in (0..48).filter(|&k| holds(k, theta.rem_euclid(tau))) {
                    assert!(
                        list.contains(&(k as u32)),
                        "bin {b} lacks slice {k} at {theta}"
                    );
                }
            }
        }
    }

    #[test]
    fn only_flat_fans_of_enough_slices_are_fans() {
        let tris = disk(1.0, Mat4::IDENTITY);
        let ids: Vec<u32> = (0..48).collect();
        assert!(Fan::new(&tris, &ids, 1.0).is_some());
        // A rectangle's two triangles are left to the BVH.
        assert!(Fan::new(&tris[..2], &ids[..2], 1.0).is_none());
        // A cone (not flat).
        let mut cone = tris.clone();
        for t in &mut cone {
            t.v0.z = 0.5;
        }
        assert!(Fan::new(&cone, &ids, 1.0).is_none());
        // Slices that do not all share a vertex.
        let mut apart = tris.clone();
        apart[7].v0.x += 0.01;
        assert!(Fan::new(&apart, &ids, 1.0).is_none());
    }

    #[test]
    fn atan2_is_within_its_stated_error() {
        for i in 0..100_000 {
            let phi = std::f32::consts::PI * (2.0 * (i as f32 + 0.5) / 100_000.0 - 1.0);
            let (y, x) = (phi.sin() * 2.5, phi.cos() * 2.5);
            let e = (atan2(y, x) - y.atan2(x)).abs();
            assert!(e < 0.5 * ATAN_ERROR, "{phi}: {e}");
        }
    }
}
