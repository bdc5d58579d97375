//! Caustics: the composite spectral model combined with particle tracing (the future work
//! of Sun et al.), so dispersed light shows on diffuse surfaces — the prism's rainbow on
//! the wall, the diamond's fire on the table.
//!
//! **Photons.** Each pass emits `photons` particles from the lights toward the dielectrics
//! and mirrors: a light is chosen uniformly (probability 1/L), a point on it uniformly in
//! area (pdf 1/A), and a direction uniformly in the cone subtended by one specular object's
//! bounding sphere, the object chosen uniformly; the direction's pdf is the one-sample
//! mixture `p(ω) = (1/K) Σ_k p_k(ω)`, `p_k = 1 / (2π(1 − cos α_k))` inside cone k. So a
//! photon carries the flux `Φ = L_e(λ) s(cos θ) cos θ · A · L / (p(ω) · N)`; light paths of
//! the form light → specular⁺ → diffuse must first meet a specular object, so restricting
//! the directions loses none of them. A collimated beam's photons leave along its axis
//! from uniform points, each with `Φ = E(λ) · A · L / N` (E the beam's irradiance), those
//! whose line misses every sphere not traced; a beam wider than the spheres' cross-sections
//! instead samples a point in one sphere's cross-section disk (kept if on the emitter), with
//! the mixture area pdf `p(q) = (1/K) Σ_k [q in disk k] / (π r_k²)`, `Φ = E L / (p N)`.
//!
//! **Split once.** A photon is traced with the eye's rules: a white photon carries its
//! light's composite spectrum (smooth part and lines) times a smooth throughput; on first
//! meeting a dispersive dielectric it splits into N stratum photons over 380–780 nm (one
//! jitter per photon, each a band of Δλ = 400/N nm, weight `Φ(λ_k) Δλ`) and one line
//! photon per line of its light (weight the line's `Φ`); each child is refracted at its own
//! n(λ). Fresnel branches are chosen by Russian roulette (reflect with probability F), so
//! a photon's power stays constant; monochromatic photons never split again.
//!
//! **Stored.** A photon that reaches a diffuse surface after at least one specular
//! interaction is stored there and ends (the direct light is the shadow rays' job, so it is
//! not counted twice). It stores the XYZ of its power times the surface's albedo: for a
//! white photon `∫ ρ T Φ · cmf` (and its lines), for a monochromatic one `w ρ(λ) cmf(λ)`.
//!
//! **Estimate.** A camera ray's diffuse hit x gathers, per pass i, the photons within r_i
//! on the same side: `L = (1/P) Σ_i Σ_p XYZ_p / (π · π r_i²)` (Lambertian: `L = ρE/π`, and
//! a uniform disk kernel of area π r_i²). The radius shrinks with the pass as in
//! progressive photon mapping (Hachisuka and Jensen; the global sequence of Knaus and
//! Zwicker): `r_{i+1}² = r_i² (i + 1 + α)/(i + 2)` with α = 2/3, so bias and variance both
//! vanish as passes grow.
//!
//! **Deterministic.** Photon i of pass k draws from the hash of (seed, k, i) only; passes
//! are traced in fixed chunks on rayon and concatenated in index order, and the grid is a
//! stable counting sort, so a frame is bit-identical whatever the thread count.

use std::f32::consts::PI;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use glam::Vec3;
use rayon::prelude::*;

use crate::scene::sequence::{CausticSettings, TracerSettings};
use crate::spectral::colour::{cmf, xyz_smooth_product};
use crate::spectral::optics::reflect;
use crate::spectral::spectrum::STRATA_NM;
use crate::spectral::spectrum::{sample_wavelength, Smooth, N_SAMPLES};
use crate::trace::frame_scene::{Cone, FrameScene, Surface};
use crate::trace::interface::{absorbed, absorbed_smooth, interface, relative_index};
use crate::trace::sampler::{mix64, Sampler};
use crate::trace::wavelengths::{Mono, Wavelengths};

/// Photons per parallel work item: fixed, so the work split never depends on the threads.
const CHUNK: u32 = 4096;

/// The radius exponent α of progressive photon mapping.
const ALPHA: f32 = 2.0 / 3.0;

/// A stored photon.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Photon {
    /// Where it landed.
    pub p: Vec3,
    /// The surface normal on the side it arrived from.
    pub n: Vec3,
    /// XYZ of its power times the albedo there.
    pub xyz: Vec3,
    /// The pass that traced it.
    pub pass: u32,
    /// What it carries: [`WHITE`], or the stratum (0 to N − 1) or line (N + the index of its
    /// wavelength in the frame's lines) a split made it.
    pub band: u32,
}

/// [`Photon::band`] of a photon that never split (a smooth spectrum).
pub const WHITE: u32 = u32::MAX;

/// What the photon passes counted.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PhotonStats {
    /// Photons emitted.
    pub photons: u64,
    /// White photons that split.
    pub splits: u64,
    /// Photons stored.
    pub stored: u64,
    /// Wall-clock seconds of the passes and the grid build.
    pub seconds: f64,
}

/// The stored photons of all passes in a uniform hash grid of cell 2 r₀.
pub struct PhotonMap {
    photons: Vec<Photon>,
    /// Bucket b holds `photons[starts[b]..starts[b + 1]]`.
    starts: Vec<u32>,
    cell: f32,
    mask: u64,
    /// r_i² per pass.
    radii2: Vec<f32>,
}

/// What a monochromatic photon stands for.
#[derive(Clone, Copy)]
enum Kind {
    /// White: a smooth throughput on its light's composite spectrum.
    White,
    /// Monochromatic at this wavelength, in this [`Photon::band`].
    Mono(f32, u32),
}

/// A photon in flight.
#[derive(Clone, Copy)]
struct Flight {
    o: Vec3,
    d: Vec3,
    depth: u32,
    /// Whether it met a specular surface yet.
    specular: bool,
    kind: Kind,
    /// The weight of a monochromatic photon (its power at λ); unused for white photons.
    weight: f32,
}

impl PhotonMap {
    /// The stored photons, in pass and index order within each grid bucket.
    pub fn photons(&self) -> &[Photon] {
        &self.photons
    }

    /// Number of passes.
    pub fn passes(&self) -> usize {
        self.radii2.len()
    }

    #[inline]
    fn bucket(&self, c: [i32; 3]) -> usize {
        let h = mix64(
            (c[0] as u32 as u64) ^ ((c[1] as u32 as u64) << 21) ^ ((c[2] as u32 as u64) << 42),
        );
        (h & self.mask) as usize
    }

    #[inline]
    fn cell_of(&self, p: Vec3) -> [i32; 3] {
        let c = (p / self.cell).floor();
        [c.x as i32, c.y as i32, c.z as i32]
    }

    /// The caustic radiance (XYZ) leaving a Lambertian point `x` with normal `n` (on the
    /// side the viewer is): the mean over passes of the disk-kernel estimates.
    pub fn radiance(&self, x: Vec3, n: Vec3) -> Vec3 {
        let [all] = self.gather(x, n, |_| Some(0));
        all
    }

    /// What a monochromatic ray of [`Photon::band`] `band` sees of the caustic at `x`: the
    /// radiance (XYZ) of the photons of its own band, which a split made at its wavelengths,
    /// and of the white photons, which carry a smooth spectrum.
    pub fn radiance_of_band(&self, x: Vec3, n: Vec3, band: u32) -> (Vec3, Vec3) {
        let [own, white] = self.gather(x, n, |b| match b {
            WHITE => Some(1),
            b if b == band => Some(0),
            _ => None,
        });
        (own, white)
    }

    /// The disk-kernel estimates of `K` sums at once, a photon going to the sum
    /// `which(band)` names (or none).
    #[inline]
    fn gather<const K: usize>(
        &self,
        x: Vec3,
        n: Vec3,
        which: impl Fn(u32) -> Option<usize>,
    ) -> [Vec3; K] {
        let r0 = 0.5 * self.cell;
        let lo = self.cell_of(x - Vec3::splat(r0));
        let hi = self.cell_of(x + Vec3::splat(r0));
        // At most 2 cells per axis (cell = 2 r₀, r₀ ≥ r_i); a bucket shared by two cells
        // is visited once.
        let mut buckets = [usize::MAX; 8];
        let mut k = 0;
        for cx in lo[0]..=hi[0] {
            for cy in lo[1]..=hi[1] {
                for cz in lo[2]..=hi[2] {
                    if k < 8 {
                        buckets[k] = self.bucket([cx, cy, cz]);
                        k += 1;
                    }
                }
            }
        }
        let buckets = &mut buckets[..k];
        buckets.sort_unstable();
        let mut sums: [sums::Sums; K] = std::array::from_fn(|_| sums::Sums::new(self.radii2.len()));
        let mut last = usize::MAX;
        for &b in buckets.iter() {
            if b == last {
                continue;
            }
            last = b;
            let (s, e) = (self.starts[b] as usize, self.starts[b + 1] as usize);
            for ph in &self.photons[s..e] {
                let d2 = ph.p.distance_squared(x);
                if d2 <= self.radii2[ph.pass as usize] && ph.n.dot(n) > 0.5 {
                    if let Some(i) = which(ph.band) {
                        sums[i][ph.pass as usize] += ph.xyz;
                    }
                }
            }
        }
        sums.map(|sum| {
            let mut l = Vec3::ZERO;
            for (s, r2) in sum.iter().zip(&self.radii2) {
                l += *s / (PI * PI * r2);
            }
            l / self.radii2.len() as f32
        })
    }
}

/// Per-pass sums of a gather, without a heap allocation for the usual few passes.
mod sums {
    use glam::Vec3;

    /// Up to 16 passes inline, more on the heap.
    pub enum Sums {
        Inline([Vec3; 16], usize),
        Heap(Vec<Vec3>),
    }

    impl Sums {
        pub fn new(n: usize) -> Sums {
            if n <= 16 {
                Sums::Inline([Vec3::ZERO; 16], n)
            } else {
                Sums::Heap(vec![Vec3::ZERO; n])
            }
        }

        pub fn iter(&self) -> std::slice::Iter<'_, Vec3> {
            match self {
                Sums::Inline(a, n) => a[..*n].iter(),
                Sums::Heap(v) => v.iter(),
            }
        }
    }

    impl std::ops::Index<usize> for Sums {
        type Output = Vec3;
        fn index(&self, i: usize) -> &Vec3 {
            match self {
                Sums::Inline(a, _) => &a[i],
                Sums::Heap(v) => &v[i],
            }
        }
    }

    impl std::ops::IndexMut<usize> for Sums {
        fn index_mut(&mut self, i: usize) -> &mut Vec3 {
            match self {
                Sums::Inline(a, _) => &mut a[i],
                Sums::Heap(v) => &mut v[i],
            }
        }
    }
}

/// The mean of a smooth throughput over 380–780 nm: how a white camera ray's (possibly
/// coloured) throughput scales the caustic it sees (exact for a constant throughput: a
/// direct view, constant-index glass, a grey mirror).
pub fn mean_visible(tp: &Smooth) -> f32 {
    let (mut s, mut n) = (0.0, 0);
    for i in 0..N_SAMPLES {
        let l = sample_wavelength(i);
        if (STRATA_NM.0..=STRATA_NM.1).contains(&l) {
            s += tp.0[i];
            n += 1;
        }
    }
    s / n as f32
}

/// Pass radii: `r_{i+1}² = r_i² (i + 1 + α)/(i + 2)`.
pub fn pass_radii2(radius: f32, passes: u32) -> Vec<f32> {
    let mut r2 = radius * radius;
    (0..passes)
        .map(|i| {
            let out = r2;
            r2 *= (i as f32 + 1.0 + ALPHA) / (i as f32 + 2.0);
            out
        })
        .collect()
}

/// Traces every photon pass of a frame and builds the map; `None` if `stop` is raised.
/// `on_pass(done, passes)` is called after each pass.
pub fn build(
    fs: &FrameScene,
    settings: &TracerSettings,
    caustics: &CausticSettings,
    stop: &AtomicUsize,
    on_pass: &(dyn Fn(u32, u32) + Sync),
) -> Option<(PhotonMap, PhotonStats)> {
    let start = Instant::now();
    let mut stats = PhotonStats::default();
    let mut photons: Vec<Photon> = Vec::new();
    let tracer = PhotonTracer {
        fs,
        settings,
        n: caustics.photons,
        wavelengths: Wavelengths::of(settings),
        stop,
    };
    for pass in 0..caustics.passes {
        let chunks = caustics.photons.div_ceil(CHUNK);
        let out: Vec<(Vec<Photon>, u64)> = (0..chunks)
            .into_par_iter()
            .map(|c| {
                let mut stored = Vec::new();
                let mut splits = 0u64;
                let mut stack = Vec::new();
                let end = ((c + 1) * CHUNK).min(caustics.photons);
                for i in c * CHUNK..end {
                    if stop.load(Ordering::Relaxed) != 0 {
                        return None;
                    }
                    splits += tracer.photon(pass, i, &mut stack, &mut stored);
                }
                Some((stored, splits))
            })
            .collect::<Option<Vec<_>>>()?;
        for (s, k) in out {
            stats.splits += k;
            photons.extend(s);
        }
        stats.photons += caustics.photons as u64;
        on_pass(pass + 1, caustics.passes);
    }
    stats.stored = photons.len() as u64;
    let map = grid(photons, caustics);
    stats.seconds = start.elapsed().as_secs_f64();
    Some((map, stats))
}

/// The hash grid: a stable counting sort of the photons by bucket.
fn grid(photons: Vec<Photon>, caustics: &CausticSettings) -> PhotonMap {
    let size = photons.len().max(1).next_power_of_two();
    let mut map = PhotonMap {
        photons: Vec::new(),
        starts: vec![0; size + 1],
        cell: 2.0 * caustics.radius,
        mask: size as u64 - 1,
        radii2: pass_radii2(caustics.radius, caustics.passes),
    };
    let keys: Vec<usize> = photons
        .iter()
        .map(|p| map.bucket(map.cell_of(p.p)))
        .collect();
    for &k in &keys {
        map.starts[k + 1] += 1;
    }
    for b in 0..size {
        map.starts[b + 1] += map.starts[b];
    }
    let mut next: Vec<u32> = map.starts[..size].to_vec();
    let mut sorted = vec![
        Photon {
            p: Vec3::ZERO,
            n: Vec3::ZERO,
            xyz: Vec3::ZERO,
            pass: 0,
            band: WHITE,
        };
        photons.len()
    ];
    for (p, &k) in photons.into_iter().zip(&keys) {
        sorted[next[k] as usize] = p;
        next[k] += 1;
    }
    map.photons = sorted;
    map
}

/// How far a spawned photon starts from the surface it leaves (as the eye's rays).
#[inline]
fn offset(p: Vec3) -> f32 {
    1e-5 * (1.0 + p.abs().max_element())
}

/// A uniform direction in the cone of half-angle α about `axis`, `one_minus_cos` = 1 − cos α.
fn sample_cone(axis: Vec3, one_minus_cos: f32, u: f32, v: f32) -> Vec3 {
    let cos = 1.0 - u * one_minus_cos;
    let sin = (1.0 - cos * cos).max(0.0).sqrt();
    let phi = 2.0 * PI * v;
    let (t, b) = axis.any_orthonormal_pair();
    (axis * cos + (t * phi.cos() + b * phi.sin()) * sin).normalize()
}

/// 1 − cos α of the cone a sphere subtends from `q`, or `None` if `q` is inside it.
#[inline]
fn cone_of(q: Vec3, c: Vec3, r: f32) -> Option<(Vec3, f32)> {
    let to = c - q;
    let d2 = to.length_squared();
    if d2 <= r * r {
        return None;
    }
    let s2 = r * r / d2;
    // 1 − √(1 − s²) = s² / (1 + √(1 − s²)), without cancellation for small spheres.
    Some((to / d2.sqrt(), s2 / (1.0 + (1.0 - s2).sqrt())))
}

/// Whether the line from `o` along `d` passes through the sphere (c, r) ahead of `o`.
#[inline]
fn hits_sphere(o: Vec3, d: Vec3, c: Vec3, r: f32) -> bool {
    let to = c - o;
    let t = to.dot(d);
    let d2 = to.length_squared() - t * t;
    d2 <= r * r && (t > 0.0 || to.length_squared() <= r * r)
}

struct PhotonTracer<'a> {
    fs: &'a FrameScene,
    settings: &'a TracerSettings,
    /// Photons per pass.
    n: u32,
    /// Whether and where a white photon splits: the eye's rule.
    wavelengths: Wavelengths,
    stop: &'a AtomicUsize,
}

impl PhotonTracer<'_> {
    /// Emits and traces photon `i` of `pass`, storing what lands; returns its splits.
    fn photon(&self, pass: u32, i: u32, stack: &mut Vec<Flight>, out: &mut Vec<Photon>) -> u64 {
        let fs = self.fs;
        if fs.lights.is_empty() || fs.specular_bounds.is_empty() {
            return 0;
        }
        let mut rng = Sampler::photon(self.settings.seed, pass, i);
        let nl = fs.lights.len();
        let j = ((rng.next_photon() * nl as f32) as usize).min(nl - 1);
        let e = &fs.lights[j];
        let (mut q, n_l) = e.sample(rng.next_photon(), rng.next_photon(), rng.next_photon());
        let per = e.area * nl as f32 / self.n as f32;
        let (d, factor) = match e.cone {
            Cone::Collimated => {
                let d = e.axis;
                let discs: f32 = fs.specular_bounds.iter().map(|b| PI * b.1 * b.1).sum();
                if discs < e.area {
                    // A beam wider than its targets: a point uniform in the cross-section
                    // disk of one sphere (chosen uniformly), kept if it lies on the emitter;
                    // its area pdf is the mixture (1/K) Σ_k [in disk k] / (π r_k²).
                    let k_n = fs.specular_bounds.len();
                    let k = ((rng.next_photon() * k_n as f32) as usize).min(k_n - 1);
                    let (p0, a) = (e.tris[0][0], d);
                    let project = |c: Vec3| c - (c - p0).dot(a) * a;
                    let (c, r) = fs.specular_bounds[k];
                    let (t, b) = a.any_orthonormal_pair();
                    let (rad, phi) = (r * rng.next_photon().sqrt(), 2.0 * PI * rng.next_photon());
                    let qd = project(c) + rad * (phi.cos() * t + phi.sin() * b);
                    if !e.contains(qd) {
                        return 0;
                    }
                    let pdf: f32 = fs
                        .specular_bounds
                        .iter()
                        .filter(|&&(c, r)| project(c).distance_squared(qd) <= r * r)
                        .map(|&(_, r)| 1.0 / (PI * r * r))
                        .sum::<f32>()
                        / k_n as f32;
                    q = qd;
                    (d, nl as f32 / (pdf * self.n as f32))
                } else {
                    if !fs
                        .specular_bounds
                        .iter()
                        .any(|&(c, r)| hits_sphere(q, d, c, r))
                    {
                        return 0;
                    }
                    (d, per)
                }
            }
            cone => {
                let k_n = fs.specular_bounds.len();
                let k = ((rng.next_photon() * k_n as f32) as usize).min(k_n - 1);
                let (c, r) = fs.specular_bounds[k];
                let (u, v) = (rng.next_photon(), rng.next_photon());
                let d = match cone_of(q, c, r) {
                    Some((axis, omc)) => sample_cone(axis, omc, u, v),
                    None => sample_cone(Vec3::Z, 2.0, u, v),
                };
                // The mixture pdf over every sphere whose cone holds d.
                let pdf: f32 = fs
                    .specular_bounds
                    .iter()
                    .map(|&(c, r)| match cone_of(q, c, r) {
                        Some((axis, omc)) if axis.dot(d) >= 1.0 - omc => 1.0 / (2.0 * PI * omc),
                        Some(_) => 0.0,
                        None => 1.0 / (4.0 * PI),
                    })
                    .sum::<f32>()
                    / k_n as f32;
                let cos_l = n_l.dot(d);
                if cos_l <= 0.0 || pdf <= 0.0 {
                    return 0;
                }
                let s = cone.profile(cos_l);
                if s <= 0.0 {
                    return 0;
                }
                (d, per * s * cos_l / pdf)
            }
        };
        let jitter = rng.next_photon();
        let mut tp = Smooth::constant(1.0);
        let mut splits = 0;
        stack.clear();
        let mut white = Some(Flight {
            o: q + n_l * offset(q),
            d,
            depth: 0,
            specular: false,
            kind: Kind::White,
            weight: 0.0,
        });
        // The white photon first (it may split), then its children in order.
        loop {
            if self.stop.load(Ordering::Relaxed) != 0 {
                return splits;
            }
            let f = match white.take() {
                Some(f) => f,
                None => match stack.pop() {
                    Some(f) => f,
                    None => break,
                },
            };
            if f.depth > self.settings.max_depth {
                continue;
            }
            let Some((t, normal, surface)) = self.next_hit(f.o, f.d) else {
                continue;
            };
            let p = f.o + t * f.d;
            let entering = f.d.dot(normal) < 0.0;
            let ns = if entering { normal } else { -normal };
            let refl = reflect(f.d, ns);
            let leave = |d: Vec3| p + if d.dot(ns) > 0.0 { ns } else { -ns } * offset(p);
            match &fs.surfaces[surface as usize] {
                Surface::Emitter { .. } => {}
                Surface::Diffuse { albedo } => {
                    if !f.specular {
                        continue;
                    }
                    let xyz = match f.kind {
                        Kind::White => {
                            let t = tp.mul(albedo);
                            let mut v = xyz_smooth_product(&t, &e.emission.smooth);
                            for l in &e.emission.lines {
                                v += (l.weight * t.eval(l.lambda)) * cmf(l.lambda);
                            }
                            v * factor
                        }
                        Kind::Mono(l, _) => (f.weight * albedo.eval(l)) * cmf(l),
                    };
                    if xyz.is_finite() && xyz != Vec3::ZERO {
                        let band = match f.kind {
                            Kind::White => WHITE,
                            Kind::Mono(_, band) => band,
                        };
                        out.push(Photon {
                            p,
                            n: ns,
                            xyz,
                            pass,
                            band,
                        });
                    }
                }
                Surface::Mirror { reflectance } => {
                    let mut g = Flight {
                        o: leave(refl),
                        d: refl,
                        depth: f.depth + 1,
                        specular: true,
                        ..f
                    };
                    match f.kind {
                        Kind::White => {
                            tp.mul_assign(reflectance);
                            white = Some(g);
                        }
                        Kind::Mono(l, _) => {
                            g.weight *= reflectance.eval(l);
                            stack.push(g);
                        }
                    }
                }
                Surface::Dielectric {
                    model,
                    disperses,
                    n_const,
                    absorption,
                    ..
                } => {
                    if let Kind::White = f.kind {
                        if !entering {
                            if let Some(a) = absorption {
                                absorbed_smooth(&mut tp, a, t);
                            }
                        }
                        let wl = &self.wavelengths;
                        if wl.splits(*disperses) {
                            // Split: strata, then the light's own lines; each child then
                            // meets this same surface at its own index.
                            splits += 1;
                            let mut children = Vec::new();
                            if !e.emission.smooth.is_zero() {
                                for (l, kind) in wl.strata(jitter) {
                                    let w = factor * wl.band * e.emission.smooth.eval(l);
                                    children.push((l, w * tp.eval(l), wl.band_of(l, kind)));
                                }
                            }
                            for line in &e.emission.lines {
                                let w = factor * line.weight * tp.eval(line.lambda);
                                let band = wl.band_of(line.lambda, Mono::Line(line.index));
                                children.push((line.lambda, w, band));
                            }
                            // Pushed in reverse so they are traced in wavelength order.
                            for &(l, w, band) in children.iter().rev() {
                                if w <= 0.0 {
                                    continue;
                                }
                                let ior = model.n(l as f64) as f32;
                                let g = Flight {
                                    kind: Kind::Mono(l, band),
                                    weight: w,
                                    ..f
                                };
                                if let Some(h) = self.fresnel(&g, p, ns, entering, ior, &mut rng) {
                                    stack.push(h);
                                }
                            }
                            continue;
                        }
                        if let Some(h) = self.fresnel(&f, p, ns, entering, *n_const, &mut rng) {
                            white = Some(h);
                        }
                    } else if let Kind::Mono(l, _) = f.kind {
                        let mut g = f;
                        if !entering {
                            if let Some(a) = absorption {
                                g.weight = absorbed(g.weight, a.eval(l), t);
                            }
                        }
                        let ior = model.n(l as f64) as f32;
                        if let Some(h) = self.fresnel(&g, p, ns, entering, ior, &mut rng) {
                            stack.push(h);
                        }
                    }
                }
            }
        }
        splits
    }

    /// A photon's Fresnel choice at a dielectric: reflected with probability F (all of it
    /// on total internal reflection), refracted otherwise; its power is unchanged.
    fn fresnel(
        &self,
        f: &Flight,
        p: Vec3,
        ns: Vec3,
        entering: bool,
        ior: f32,
        rng: &mut Sampler,
    ) -> Option<Flight> {
        let ev = interface(f.d, ns, relative_index(ior, entering), 1.0);
        let d = match ev.refracted {
            None => ev.reflected,
            // Reflected with probability F: the reflection's weight, the event's being 1.
            Some((dt, _)) => {
                if rng.next_photon() < ev.reflected_weight {
                    ev.reflected
                } else {
                    dt
                }
            }
        };
        let side = if d.dot(ns) > 0.0 { ns } else { -ns };
        Some(Flight {
            o: p + side * offset(p),
            d,
            depth: f.depth + 1,
            specular: true,
            ..*f
        })
    }

    /// The next surface along a photon: distance, outward normal, surface id (the BVH;
    /// photons are few against camera rays, so the convex-hull shortcut is not needed).
    #[inline]
    fn next_hit(&self, o: Vec3, d: Vec3) -> Option<(f32, Vec3, u32)> {
        self.fs.hit(o, d)
    }
}
