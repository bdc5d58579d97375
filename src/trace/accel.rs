//! Ray queries on the frame scene: closest hits and occlusion through the BVH, and the
//! shortcuts that give the BVH's answer for less — the scene without the stone a ray has
//! just left, bounding spheres and fans of the lights, and a ray's entry into the frame's
//! one convex stone from its planes.

use glam::{Vec3, Vec3A, Vec4};
use obvhs::aabb::Aabb;
use obvhs::bvh2::Bvh2;
use obvhs::ray::{Ray, RayHit};
use obvhs::rt_triangle::RtTriangle;
use obvhs::triangle::Triangle;

use crate::trace::fan::{Fan, FanHit};
use crate::trace::frame_scene::{FrameScene, Prim, Surface};
use crate::trace::hull::Entry;
use crate::wide::{F, M};

/// The one convex stone of a frame, for rays from outside: its bounding sphere (as
/// [`surface_spheres`] makes them) and, per hull plane, its triangles (indices into
/// [`FrameScene::prims`]).
pub(crate) struct Outside {
    pub(crate) stone: u32,
    pub(crate) sphere: Vec<[Vec4; 4]>,
    pub(crate) facet_start: Vec<u32>,
    pub(crate) facet_tris: Vec<u32>,
}

/// The frame's triangles minus one convex object's, in their own BVH: a ray that has just
/// refracted out of a convex object moves away from it and can only meet something else,
/// so it need not descend through the object's own nodes and triangles (on a one-stone
/// scene most of the BVH). Built only for scenes with few convex objects and triangles.
pub(crate) struct Without {
    pub(crate) bvh: Bvh2,
    pub(crate) tris: Vec<RtTriangle>,
    pub(crate) prims: Vec<Prim>,
    /// The box around them all (the root node's).
    pub(crate) bounds: Aabb,
    /// Bounding spheres of the surfaces left, four to a group (x, y, z, r² as vectors;
    /// padding never hit), when there are at most [`MAX_SPHERES`]: most rays leaving a stone
    /// pass every light, and these tests show it without a traversal.
    pub(crate) spheres: Vec<[Vec4; 4]>,
    /// Whether every triangle left is an emitter's: a ray leaving the object then only
    /// meets a light or the sky, and spawns nothing.
    pub(crate) emitters_only: bool,
    /// When every triangle left belongs to a flat fan (disk lights), the fans, which find
    /// a hit without the traversal (see [`Fan`]); else empty.
    pub(crate) fans: Vec<Fan>,
}

impl Without {
    /// The ray from `o` along `d`, unless the light spheres or the box show that it meets
    /// nothing here: most rays leaving a stone miss everything else, and these tests say so
    /// without a traversal.
    /// Only hits closer than `tmax` are asked for.
    #[inline]
    pub(crate) fn may_meet(&self, o: Vec3, d: Vec3, tmax: f32) -> Option<Ray> {
        if !self.spheres.is_empty() && !may_meet(&self.spheres, o, d) {
            return None;
        }
        let ray = Ray::new(Vec3A::from(o), Vec3A::from(d), 0.0, tmax);
        (self.bounds.intersect_ray(&ray) != f32::INFINITY).then_some(ray)
    }

    /// [`Without::may_meet`]'s early outs for W rays (x, y and z vectors): a bit per lane
    /// that may meet something. Each lane's arithmetic is the scalar test's, operation for
    /// operation (the same spheres in the same order, `Ray::new`'s safe inverse and
    /// `Aabb::intersect_ray`'s slabs with the same minima and maxima), so the answers agree.
    #[inline(always)]
    pub(crate) fn may_meet_w<const W: usize>(
        &self,
        [ox, oy, oz]: [F<W>; 3],
        [dx, dy, dz]: [F<W>; 3],
    ) -> u32 {
        let s = F::<W>::splat;
        let all = M::<W>::all().bits();
        let mut may = if self.spheres.is_empty() {
            all
        } else {
            let dd = dx * dx + dy * dy + dz * dz;
            let mut any = M::none();
            for [cx, cy, cz, r2] in &self.spheres {
                for k in 0..4 {
                    let (x, y, z) = (s(cx[k]) - ox, s(cy[k]) - oy, s(cz[k]) - oz);
                    let b = x * dx + y * dy + z * dz;
                    let oc2 = x * x + y * y + z * z;
                    let r2 = s(r2[k]);
                    let inside = oc2.le(r2);
                    let ahead = b.gt(s(0.0)) & passes_within(oc2, b, dd, r2);
                    any = any | inside | ahead;
                }
            }
            any.bits()
        };
        if may == 0 {
            return 0;
        }
        // Ray::new's safe inverse, then Aabb::intersect_ray.
        let eps = s(f32::EPSILON);
        let inv = |d: F<W>| F::select(d.abs().le(eps), d.signum() / eps, s(1.0) / d);
        let slab = |lo: f32, hi: f32, o: F<W>, inv: F<W>| {
            let t1 = (s(lo) - o) * inv;
            let t2 = (s(hi) - o) * inv;
            (t1.min(t2), t1.max(t2))
        };
        let (lo, hi) = (self.bounds.min, self.bounds.max);
        let (nx, fx) = slab(lo.x, hi.x, ox, inv(dx));
        let (ny, fy) = slab(lo.y, hi.y, oy, inv(dy));
        let (nz, fz) = slab(lo.z, hi.z, oz, inv(dz));
        let near = nx.max(ny).max(nz);
        let far = fx.min(fy).min(fz);
        may &= (far.ge(near) & far.ge(s(0.0))).bits();
        may
    }

    /// The closest hit (distance, triangle) closer than `tmax` among the fans, the
    /// traversal's, or `None` when there are no fans or one of them is unsure.
    #[inline]
    pub(crate) fn fans_hit(&self, o: Vec3, d: Vec3, tmax: f32) -> Option<Option<(f32, u32)>> {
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
pub(crate) fn outside_of(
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
pub(crate) fn fans_of(tris: &[Triangle], prims: &[Prim], extent: f32) -> Vec<Fan> {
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

/// At most this many surfaces get bounding spheres in a [`Without`].
pub(crate) const MAX_SPHERES: usize = 16;

/// Bounding spheres (centre, squared radius with a margin) of the surfaces of `tris`, four
/// to a group; none when there are more than [`MAX_SPHERES`] surfaces.
pub(crate) fn surface_spheres(tris: &[Triangle], surface: &[u32]) -> Vec<[Vec4; 4]> {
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
pub(crate) fn bounding_sphere(points: impl Iterator<Item = Vec3> + Clone) -> (Vec3, f32) {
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
pub(crate) const LINE_ROUNDING: f32 = 1e-5;

/// Whether a ray passes within `√r2` of a sphere's centre, from the centre's offset from
/// the origin (`oc2 = |c − o|²`, `b = (c − o)·d`, `dd = |d|²`): `oc²·|d|² − b² ≤ r²·|d|²`
/// with [`LINE_ROUNDING`] of `oc²` added to `r²`, so that it holds whenever the exact test
/// does, however far off the origin.
#[inline(always)]
pub(crate) fn passes_within<const W: usize>(oc2: F<W>, b: F<W>, dd: F<W>, r2: F<W>) -> M<W> {
    (oc2 * dd - b * b).le((r2 + F::splat(LINE_ROUNDING) * oc2) * dd)
}

/// Whether the ray from `o` along `d` may meet any of the spheres.
#[inline]
pub(crate) fn may_meet(spheres: &[[Vec4; 4]], o: Vec3, d: Vec3) -> bool {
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
        let f = F::<4>::from;
        let ahead =
            b.cmpgt(Vec4::ZERO).bitmask() & passes_within(f(oc2), f(b), f(dd), f(*r2)).bits();
        inside.any() || ahead != 0
    })
}

/// At most this many convex objects get a [`Without`] BVH each.
pub(crate) const MAX_WITHOUT: usize = 4;
/// Nor any when the frame has more triangles than this (the builds would cost more).
pub(crate) const MAX_WITHOUT_TRIANGLES: usize = 1 << 16;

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
    /// from its planes ([`Hull::enter`](crate::trace::hull::Hull::enter)) and the triangles of the facet entered, the rest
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
    pub(crate) fn intersect_leaving_within(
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

    /// Which of W rays that have just refracted out of convex object `left` (origins and
    /// directions as x, y and z vectors) surely meet nothing: a bit per lane, from the
    /// early outs of [`FrameScene::intersect_leaving`] (light spheres, then the box) without
    /// its traversal, each lane's answer theirs, operation for operation. A clear bit says
    /// only "maybe".
    #[inline(always)]
    pub fn misses_all_leaving<const W: usize>(&self, left: u32, o: [F<W>; 3], d: [F<W>; 3]) -> u32 {
        let Some(Some(w)) = self.without.get(left as usize) else {
            return 0;
        };
        w.may_meet_w(o, d) ^ M::<W>::all().bits()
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
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::trace::extract::extract;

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
                    F::<4>::from_array(rays.map(|r| f(at(&r))))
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
                let four = w.may_meet_w(o, d);
                assert_eq!(fs.misses_all_leaving(stone, o, d), four ^ 0b1111);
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
