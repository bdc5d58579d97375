//! The dispersive Whitted tracer (Sun et al. §4, Figs. 4 and 5).
//!
//! One camera sample starts one white ray whose throughput is a smooth spectrum (kept as one
//! number while it is grey: until a colour or a split's per-wavelength Fresnel scales it). Rays are
//! kept on two explicit stacks rather than in recursion: white rays, and the monochromatic
//! rays that splits create. At a dielectric both Fresnel branches are followed (total
//! internal reflection takes the whole weight); mirrors reflect; diffuse surfaces are lit
//! directly by the area lights with stratified shadow rays and by the environment map (if
//! any) with luminance-sampled shadow rays; emitters and the background or environment are
//! seen directly or through specular chains. A ray leaving the scene sees the environment's
//! texel as the spectrum `Σ c_k B_k` of [`crate::scene::environment`]: a white ray the XYZ of its
//! throughput times it, a stratum ray its value at λ times the band, a line ray nothing.
//!
//! **Split once.** A white ray that meets a dispersive dielectric splits: its reflection
//! stays one white ray, weighted by the exact Fresnel reflectance at every grid wavelength;
//! its refraction becomes N stratum rays over 380–780 nm (the paper's fixed centres in
//! `Uniform` mode, one jitter per pixel sample shared by all strata in `Stratified` mode),
//! each refracted with n(λ_k) and standing for a band of Δλ = 400 nm / N, plus one line ray
//! per distinct spike wavelength of the scene's emitters. A monochromatic ray never splits
//! again. Smooth emission is estimated only by white and stratum rays, lines only by line
//! rays, so nothing is counted twice and a sodium lamp seen through a diamond shows exactly
//! its two lines.
//!
//! The result of a sample is the XYZ of the composite spectrum it returns, accumulated as it
//! is found: a smooth product integrated against the CMFs for white rays, `w · cmf(λ)` for
//! each monochromatic contribution. No allocation happens per ray: the stacks live in a
//! per-thread [`Scratch`], and the mono rays of one split sit next to each other on their
//! stack, ready to be traced as a wavelength bundle.
//!
//! **Caustics.** With `tracer.caustics` on, a white ray's diffuse hit also adds the radiance
//! of the frame's caustic photons near it ([`crate::trace::caustics`]): light that reached the
//! surface through specular objects, which shadow rays cannot find. A monochromatic ray's
//! does too (a caustic seen through a stone): the photons of its own stratum or line, and
//! the white photons through their colour. Lights may be spots
//! (their radiance weighted by the cone's profile, seen and in shadow rays) or collimated
//! beams, whose direct light is one exact shadow ray back along the beam.
//!
//! **Cancellation.** A stop flag is polled with a relaxed atomic load (a plain load on
//! x86-64 and aarch64) per popped ray, per light of a diffuse hit, per shadow sample and per
//! stratum of a split, so no setting (sample counts, thousands of lights, deep trees) keeps
//! a signal waiting. A sample cut short returns garbage; the frame loop sees the flag after
//! the sample and drops the whole frame, so a frame that completes never saw a cut.

use std::f32::consts::PI;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use glam::{BVec4A, Vec3, Vec4};

use crate::cancel::NEVER;
use crate::scene::sequence::{TracerSettings, WavelengthMode};
use crate::spectral::colour::{cmf, xyz_smooth_product, xyz_to_linear_srgb};
use crate::spectral::dispersion::IndexModel;
use crate::spectral::optics::{fresnel_dielectric, fresnel_dielectric4, reflect, refract};
use crate::spectral::spectrum::Smooth;
use crate::trace::counters::Counters;
use crate::trace::caustics::{mean_visible, stratum, PhotonMap};
use crate::scene::environment::{basis, Environment};
use crate::trace::frame_scene::{Cone, Emission, Emitter, FrameScene, Hull, Surface};
use crate::spectral::spectrum::STRATA_NM;
use crate::trace::sampler::{Purpose, Sampler};

/// A white (polychromatic) ray and its throughput.
#[derive(Clone, Copy)]
struct WhiteRay {
    o: Vec3,
    d: Vec3,
    depth: u32,
    /// The convex object the ray travels inside, or [`OUTSIDE`].
    inside: u32,
    throughput: Tp,
    /// Inside a convex object, the facet the ray was reflected off ([`ENTERED`] if it came
    /// in through one): the key of its exit guess ([`Guesses`]).
    facet: u32,
    /// The convex object the ray has just left (refracted out of, or reflected off the
    /// outside of), or [`OUTSIDE`]: its next hit is found without that object
    /// ([`FrameScene::intersect_leaving`]).
    left: u32,
}

/// A white ray's throughput: one number until something spectral (a mirror's or an
/// absorber's colour, a split's per-wavelength Fresnel) scales it, then a smooth spectrum
/// kept in the sample's [`Scratch`]. Grey rays skip the 95-sample products (a constant-index
/// stone's Fresnel and total internal reflections) and see an emitter or the sky through
/// precomputed XYZ.
#[derive(Clone, Copy)]
enum Tp {
    Grey(f32),
    /// Index into `Scratch::spectra`.
    Spectral(u32),
}

/// What a monochromatic ray estimates.
#[derive(Clone, Copy, PartialEq)]
enum Mono {
    /// A stratum ray: the smooth part over a band of this width (nm).
    Band(f32),
    /// A line ray: the emitters' line with this index in `FrameScene::lines`.
    Line(u32),
}

/// A monochromatic ray.
#[derive(Clone, Copy)]
struct MonoRay {
    o: Vec3,
    d: Vec3,
    depth: u32,
    /// The convex object the ray travels inside, or [`OUTSIDE`].
    inside: u32,
    lambda: f32,
    kind: Mono,
    throughput: f32,
    /// The convex object this ray has just refracted out of, when a bundle made it (so
    /// its next hit can skip that object), else [`OUTSIDE`].
    left: u32,
}

/// `inside` of a ray in the air (or in an object without a hull, found by the BVH).
const OUTSIDE: u32 = u32::MAX;

/// How far a spawned ray starts from the surface it leaves: well above the rounding error of
/// a hit point's coordinates (2⁻²³ of their magnitude) yet small against any facet, so a
/// ray neither re-hits the facet it leaves nor skips a measurable path through the stone.
#[inline]
fn offset(p: Vec3) -> f32 {
    1e-5 * (1.0 + p.abs().max_element())
}

/// A ray's next surface: distance, the surface's outward normal, and its surface id.
#[inline]
fn next_hit(s: &FrameScene, o: Vec3, d: Vec3, inside: u32) -> Option<(f32, Vec3, u32)> {
    if inside != OUTSIDE {
        if let Some(h) = s.hull(inside) {
            return h.exit(o, d).map(|(t, n)| (t, n, inside));
        }
    }
    s.hit(o, d)
}

/// The bin of unit direction `d` for the exit guesses: the cube face it points through
/// (6), and on that face a 4 × 4 grid (edges at −1/2, 0 and 1/2 of the face's half-width),
/// 96 bins found by comparisons alone (no division: the bin is on every guess's path).
#[inline]
fn direction_bin(d: Vec3) -> usize {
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
struct Guesses {
    /// (tag, facet) per slot; allocated on first use.
    slots: Vec<(u32, u32)>,
}

/// Slots of [`Guesses`] (64 KiB per thread).
const GUESS_SLOTS: usize = 1 << 13;

impl Guesses {
    /// The slot and tag of (stone, facet left, direction bin).
    #[inline]
    fn key(stone: u32, from: u32, bin: usize) -> (usize, u32) {
        let k = ((stone as u64) << 40) | ((from as u64) << 8) | bin as u64;
        let h = k.wrapping_mul(0x9E37_79B9_7F4A_7C15);
        ((h >> 51) as usize, (h >> 19) as u32)
    }

    /// The guess for a stone of `planes` planes: a facet index below `planes` (a tag that
    /// matched another stone's entry must not index past this one's planes).
    #[inline]
    fn get(&mut self, (slot, tag): (usize, u32), planes: usize) -> u32 {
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
    fn set(&mut self, (slot, tag): (usize, u32), facet: u32) {
        self.slots[slot] = (tag, facet);
    }
}

/// Per-thread ray stacks, reused across samples.
#[derive(Default)]
pub struct Scratch {
    white: Vec<WhiteRay>,
    /// The spectral throughputs of this sample's white rays (never changed once stored:
    /// both children of a total internal reflection share one).
    spectra: Vec<Smooth>,
    mono: Vec<MonoRay>,
    /// Wavelength bundles waiting to be traced, in creation order.
    bundles: Vec<Bundle>,
    /// The lanes of every waiting bundle, bundle after bundle.
    lanes: Lanes,
    /// The refracted rays that left the stone while a bundle was traced, with their lane
    /// and depth (to queue them in the per-ray order).
    escaped: Vec<(u32, u32, MonoRay)>,
    /// Exit guesses ([`Guesses`]).
    guesses: Guesses,
    /// Counting-sort space for the escapes of a bundle.
    run_end: Vec<u32>,
    slot: Vec<u32>,
}

/// The monochromatic rays of one split that entered a convex stone, traced together.
///
/// Inside a convex stone a ray's only next surface is the stone itself, and of each hit's
/// two branches the reflection stays inside and the refraction leaves. So each lane's tree
/// inside the stone is a chain, all lanes of a bundle are at the same depth at every step,
/// and a step takes the lanes four at a time: the facet the lane before them left by is
/// tested for all four at once ([`Hull::leaves_by4`]), a lane it does not take searches
/// from a learned guess ([`Hull::exit_near`]), then Snell and Fresnel run on the four
/// together, each with its own facet. Lanes that refract out leave the bundle: traced at
/// once when only lights and sky lie beyond, else queued for the per-ray path in its order
/// (they may meet anything); lanes that die (depth, weight) are dropped. Lanes hitting
/// different facets need no splitting.
///
/// [`Hull::leaves_by4`]: crate::trace::frame_scene::Hull::leaves_by4
/// [`Hull::exit_near`]: crate::trace::frame_scene::Hull::exit_near
#[derive(Clone, Copy)]
struct Bundle {
    /// The stone (a convex dielectric's surface id).
    inside: u32,
    /// The origin all lanes share (the split point pushed inside).
    origin: Vec3,
    /// Depth of every lane.
    depth: u32,
    /// First lane in `Scratch::lanes`.
    start: usize,
    /// The mono stack's length when the bundle was made: it is traced when the stack is
    /// back to this length, which is when the per-ray path would have reached its rays.
    mono_len: usize,
}

/// One lane of a bundle: what changes from step to step.
#[derive(Clone, Copy)]
struct Lane {
    o: Vec3,
    d: Vec3,
    weight: f32,
    /// The lane's position in its split (the order the per-ray path pushed them), and the
    /// index of its [`LaneConst`] from the bundle's first lane.
    id: u32,
    /// The facet the lane last reflected off, or [`ENTERED`] on its first step: with its
    /// direction, what its exit guess is learned from.
    facet: u32,
}

/// One lane of a bundle: what it keeps from its split.
#[derive(Clone, Copy)]
struct LaneConst {
    lambda: f32,
    kind: Mono,
    /// n(λ) of the stone, computed once at the split.
    ior: f32,
    /// What the lane sees of the sky per unit throughput, before `cmf`:
    /// [`Tracer::mono_escape`]'s `seen` for a map without its texel, i.e. the band times the
    /// three bases at λ (zero for a line), or the background's emission.
    sky: Sky,
    /// cmf(λ).
    cmf: Vec3,
}

/// A lane's view of the sky, by what the scene has.
#[derive(Clone, Copy)]
enum Sky {
    /// Environment map: the band and B_k(λ), to be weighted by the texel's RGB.
    Map(f32, Vec3),
    /// No map: what a line ray sees of a map, or the background's emission.
    Fixed(f32),
}

impl Sky {
    /// What a monochromatic ray of `lambda` and `kind` sees of `scene`'s sky: a stratum ray
    /// the band times the map's spectrum at λ, a line ray nothing of a (smooth) map, and
    /// without a map the background's smooth part over the band, or its line.
    fn of(scene: &FrameScene, lambda: f32, kind: Mono) -> Sky {
        match (&scene.environment, kind) {
            (Some(_), Mono::Band(b)) => {
                let bases = &basis().spectra;
                let at = Vec3::new(
                    bases[0].eval(lambda),
                    bases[1].eval(lambda),
                    bases[2].eval(lambda),
                );
                Sky::Map(b, at)
            }
            (Some(_), Mono::Line(_)) => Sky::Fixed(0.0),
            (None, Mono::Band(b)) => Sky::Fixed(b * scene.background.smooth.eval(lambda)),
            (None, Mono::Line(i)) => Sky::Fixed(scene.background.line(i)),
        }
    }

    /// The radiance seen along `d` (per unit throughput, before cmf): the map's texel RGB
    /// weighted by B_k(λ), so `Σ c_k B_k(λ)` as [`Basis::eval`] computes it.
    ///
    /// [`Basis::eval`]: crate::scene::environment::Basis::eval
    #[inline]
    fn seen(self, env: Option<&Environment>, d: Vec3) -> f32 {
        match (self, env) {
            (Sky::Map(..), Some(env)) => self.of_texel(env.rgb(d)),
            (Sky::Fixed(v), _) => v,
            (Sky::Map(..), None) => unreachable!("a map lane in a scene without one"),
        }
    }

    /// [`Sky::seen`] of a direction that sees map texel `t` (RGB).
    #[inline]
    fn of_texel(self, t: Vec3) -> f32 {
        match self {
            Sky::Map(b, at) => b * (t.x * at.x + t.y * at.y + t.z * at.z),
            Sky::Fixed(v) => v,
        }
    }
}

/// The lanes of the waiting bundles, bundle after bundle. A bundle's lanes are compacted
/// as they die; their constants stay where the split put them (`consts[start + id]`).
#[derive(Default)]
struct Lanes {
    lane: Vec<Lane>,
    consts: Vec<LaneConst>,
}

/// One field of four lanes as a vector.
#[inline(always)]
fn gather(l: [&Lane; 4], f: impl Fn(&Lane) -> f32) -> Vec4 {
    Vec4::new(f(l[0]), f(l[1]), f(l[2]), f(l[3]))
}

/// `Lane::facet` of a lane that has just entered its stone.
const ENTERED: u32 = u32::MAX;

impl Lanes {
    fn len(&self) -> usize {
        self.lane.len()
    }

    fn truncate(&mut self, n: usize) {
        self.lane.truncate(n);
        self.consts.truncate(n);
    }

    fn push(&mut self, o: Vec3, d: Vec3, c: LaneConst, weight: f32, id: u32) {
        self.lane.push(Lane {
            o,
            d,
            weight,
            id,
            facet: ENTERED,
        });
        self.consts.push(c);
    }

    /// Origins and directions of the `g ≤ 4` lanes from `k`, as x, y and z vectors (the last
    /// lane repeated to fill four); the origin is `shared` when the lanes still share it.
    #[inline]
    fn load4(&self, k: usize, g: usize, shared: Option<Vec3>) -> ([Vec4; 3], [Vec4; 3]) {
        let l = &self.lane[k..k + g];
        let four = [&l[0], &l[1.min(g - 1)], &l[2.min(g - 1)], &l[g - 1]];
        let o = match shared {
            Some(o) => [Vec4::splat(o.x), Vec4::splat(o.y), Vec4::splat(o.z)],
            None => [
                gather(four, |l| l.o.x),
                gather(four, |l| l.o.y),
                gather(four, |l| l.o.z),
            ],
        };
        let d = [
            gather(four, |l| l.d.x),
            gather(four, |l| l.d.y),
            gather(four, |l| l.d.z),
        ];
        (o, d)
    }

    /// Moves lane `from` to `to` (`to ≤ from`) with its new ray: compaction in place,
    /// order kept.
    #[inline]
    fn keep(&mut self, from: usize, to: usize, o: Vec3, d: Vec3, weight: f32, facet: u32) {
        let id = self.lane[from].id;
        self.lane[to] = Lane {
            o,
            d,
            weight,
            id,
            facet,
        };
    }
}

/// What every lane of one bundle step shares.
struct Step<'h> {
    /// The stone.
    inside: u32,
    /// First lane in `Scratch::lanes`.
    start: usize,
    hull: &'h Hull,
    absorption: Option<&'h Smooth>,
    /// The origin of every lane, on the first step.
    shared: Option<Vec3>,
    /// Depth of every lane.
    depth: u32,
    /// Whether rays leaving the stone can only meet lights or the sky.
    ends: bool,
}

/// The result of one camera sample.
#[derive(Clone, Copy, Debug, Default)]
pub struct SampleValue {
    /// CIE XYZ.
    pub xyz: Vec3,
    /// Split events in this sample's tree.
    pub splits: u32,
    /// Whether the camera ray hit anything.
    pub hit: bool,
    /// Distance along the camera ray to its hit (when `hit`).
    pub depth: f32,
    /// Surface index of the camera ray's hit (when `hit`): lights, then gems, in file order.
    pub surface: u32,
}

/// The state of one camera sample's ray tree.
struct Walk<'w> {
    sampler: &'w mut Sampler,
    scratch: &'w mut Scratch,
    n: &'w mut Counters,
    out: SampleValue,
    /// Stratum jitter shared by every split of this sample.
    jitter: f32,
}

/// Traces camera samples through one frame scene.
pub struct Tracer<'a> {
    scene: &'a FrameScene,
    settings: &'a TracerSettings,
    band: f32,
    stop: &'a AtomicUsize,
    /// The frame's caustic photons, gathered at white rays' diffuse hits.
    caustics: Option<&'a PhotonMap>,
}

impl<'a> Tracer<'a> {
    /// A tracer for `scene` with `settings`, never cancelled.
    pub fn new(scene: &'a FrameScene, settings: &'a TracerSettings) -> Tracer<'a> {
        Tracer::cancellable(scene, settings, &NEVER)
    }

    /// A tracer that abandons the sample in hand once `stop` is non-zero. `stop` must only
    /// ever go from zero to non-zero (a signal number), so that a caller that finds it zero
    /// after a sample knows the sample ran to the end.
    pub fn cancellable(
        scene: &'a FrameScene,
        settings: &'a TracerSettings,
        stop: &'a AtomicUsize,
    ) -> Tracer<'a> {
        Tracer {
            scene,
            settings,
            band: (STRATA_NM.1 - STRATA_NM.0) / settings.wavelengths as f32,
            stop,
            caustics: None,
        }
    }

    /// The tracer gathering `map`'s caustic photons at diffuse hits.
    pub fn with_caustics(mut self, map: Option<&'a PhotonMap>) -> Tracer<'a> {
        self.caustics = map;
        self
    }

    /// Whether the render is being stopped: one relaxed load, cheap enough per ray.
    #[inline(always)]
    pub fn cancelled(&self) -> bool {
        self.stop.load(Ordering::Relaxed) != 0
    }

    /// The camera ray through image position (`x`, `y`) in pixels, top-left origin.
    pub fn camera_ray(
        &self,
        x: f32,
        y: f32,
        width: u32,
        height: u32,
        sampler: &Sampler,
    ) -> (Vec3, Vec3) {
        let c = &self.scene.camera;
        let sx = (2.0 * x / width as f32 - 1.0) * c.tan_half * c.aspect;
        let sy = (1.0 - 2.0 * y / height as f32) * c.tan_half;
        let d = (c.forward + sx * c.right + sy * c.up).normalize();
        if c.aperture <= 0.0 {
            return (c.origin, d);
        }
        // Thin lens: every ray through the pixel meets at the focus plane.
        let focus = c.origin + d * (c.focus / d.dot(c.forward));
        let r = c.aperture * sampler.get(Purpose::Lens, 0).sqrt();
        let a = 2.0 * PI * sampler.get(Purpose::Lens, 1);
        let o = c.origin + r * (a.cos() * c.right + a.sin() * c.up);
        (o, (focus - o).normalize())
    }

    /// Traces one camera sample from `o` along `d`.
    pub fn trace(
        &self,
        o: Vec3,
        d: Vec3,
        sampler: &mut Sampler,
        scratch: &mut Scratch,
        n: &mut Counters,
    ) -> SampleValue {
        n.camera_rays += 1;
        scratch.white.clear();
        scratch.spectra.clear();
        scratch.mono.clear();
        scratch.bundles.clear();
        scratch.lanes.truncate(0);
        let jitter = match self.settings.wavelength_mode {
            WavelengthMode::Uniform => 0.5,
            WavelengthMode::Stratified => sampler.get(Purpose::Wavelength, 0),
        };
        let mut w = Walk {
            sampler,
            scratch,
            n,
            out: SampleValue::default(),
            jitter,
        };
        // The camera ray itself, then the white and the monochromatic stacks.
        self.white_ray(
            WhiteRay {
                o,
                d,
                depth: 0,
                inside: OUTSIDE,
                throughput: Tp::Grey(1.0),
                facet: ENTERED,
                left: OUTSIDE,
            },
            &mut w,
            true,
        );
        while let Some(r) = w.scratch.white.pop() {
            if self.cancelled() {
                break;
            }
            self.white_ray(r, &mut w, false);
        }
        if !w.scratch.mono.is_empty() || !w.scratch.bundles.is_empty() {
            let mono_start = Instant::now();
            loop {
                if self.cancelled() {
                    break;
                }
                // A bundle is traced when the per-ray path would have reached its rays: once
                // every ray queued after it is done.
                if let Some(b) = w.scratch.bundles.last().copied() {
                    if b.mono_len == w.scratch.mono.len() {
                        w.scratch.bundles.pop();
                        self.trace_bundle(b, &mut w);
                        continue;
                    }
                }
                let Some(r) = w.scratch.mono.pop() else {
                    break;
                };
                self.mono_ray(r, &mut w);
            }
            w.n.split_ns += mono_start.elapsed().as_nanos() as u64;
        }
        let mut out = w.out;
        if !out.xyz.is_finite() {
            w.n.nan_samples += 1;
            out.xyz = Vec3::ZERO;
        }
        out
    }

    /// A white throughput as a spectrum.
    #[inline]
    fn spectrum(&self, tp: Tp, w: &Walk) -> Smooth {
        match tp {
            Tp::Grey(k) => Smooth::constant(k),
            Tp::Spectral(i) => w.scratch.spectra[i as usize],
        }
    }

    /// Stores a spectral throughput for this sample's white rays.
    #[inline]
    fn spectral(&self, s: Smooth, w: &mut Walk) -> Tp {
        w.scratch.spectra.push(s);
        Tp::Spectral(w.scratch.spectra.len() as u32 - 1)
    }

    /// `tp` scaled by `f`.
    #[inline]
    fn scaled(&self, tp: Tp, f: f32, w: &mut Walk) -> Tp {
        match tp {
            Tp::Grey(k) => Tp::Grey(k * f),
            Tp::Spectral(i) => {
                let s = w.scratch.spectra[i as usize].scale(f);
                self.spectral(s, w)
            }
        }
    }

    /// XYZ of throughput `tp` times emission `e`.
    #[inline]
    fn white_seen(&self, e: &Emission, tp: Tp, w: &Walk) -> Vec3 {
        match tp {
            Tp::Grey(k) => k * e.xyz,
            Tp::Spectral(i) => white_emission(e, &w.scratch.spectra[i as usize]),
        }
    }

    fn white_ray(&self, r: WhiteRay, w: &mut Walk, camera: bool) {
        let s = self.scene;
        w.n.rays += 1;
        let Some((t, normal, surface, facet)) = self.white_hit(&r, w) else {
            w.out.xyz += match (&s.environment, r.throughput) {
                // XYZ(T · Σ c_k B_k) = M(T) c (linear in the texel's RGB).
                (Some(env), Tp::Grey(k)) => k * (basis().white * env.rgb(r.d)),
                (Some(env), Tp::Spectral(i)) => {
                    basis().xyz_matrix(&w.scratch.spectra[i as usize]) * env.rgb(r.d)
                }
                (None, tp) => self.white_seen(&s.background, tp, w),
            };
            return;
        };
        if camera {
            w.out.hit = true;
            w.out.depth = t;
            w.out.surface = surface;
        }
        let p = r.o + t * r.d;
        let entering = r.d.dot(normal) < 0.0;
        // The normal on the side the ray arrives from.
        let ns = if entering { normal } else { -normal };
        match &s.surfaces[surface as usize] {
            Surface::Emitter { light } => {
                if entering {
                    let e = &s.lights[*light as usize];
                    // A spot's radiance falls off with angle; a beam's source is unseen.
                    let seen = e.cone.profile(-r.d.dot(normal));
                    w.out.xyz += seen * self.white_seen(&e.emission, r.throughput, w);
                }
            }
            Surface::Mirror { reflectance } => {
                let tp = self.spectrum(r.throughput, w).mul(reflectance);
                let tp = self.spectral(tp, w);
                self.push_white(
                    w,
                    Bounce {
                        inside: OUTSIDE,
                        p,
                        ns,
                        d: reflect(r.d, ns),
                        depth: r.depth,
                    },
                    tp,
                );
            }
            Surface::Diffuse { albedo } => {
                let full = self.spectrum(r.throughput, w);
                let tp = full.mul(albedo);
                for (j, e) in s.lights.iter().enumerate() {
                    if self.cancelled() {
                        break;
                    }
                    let g = self.direct(p, ns, j, w);
                    if g > 0.0 {
                        w.out.xyz += g * white_emission(&e.emission, &tp);
                    }
                }
                if let Some(env) = &s.environment {
                    let c = self.environment_direct(env, p, ns, w);
                    if c != Vec3::ZERO {
                        w.out.xyz += basis().xyz_matrix(&tp) * c;
                    }
                }
                // Light that came through specular objects, from the photons (the map's
                // XYZ already holds the albedo).
                if let Some(map) = self.caustics {
                    w.out.xyz += mean_visible(&full) * map.radiance(p, ns);
                }
            }
            Surface::Dielectric {
                model,
                disperses,
                n_const,
                n_grid,
                absorption,
                hull,
            } => {
                let media = Media::at(surface, hull.is_some(), entering);
                let mut tp = r.throughput;
                if !entering {
                    if let Some(a) = absorption {
                        let mut full = self.spectrum(tp, w);
                        for (v, k) in full.0.iter_mut().zip(a.0.iter()) {
                            *v *= (-k * t).exp();
                        }
                        tp = self.spectral(full, w);
                    }
                }
                let cos_i = -r.d.dot(ns);
                let refl = Bounce {
                    inside: media.reflected,
                    p,
                    ns,
                    d: reflect(r.d, ns),
                    depth: r.depth,
                };
                // Without dispersion (`tracer.dispersion: false`) the material keeps its
                // constant index n_D and a white ray goes through it like glass.
                if *disperses && self.settings.dispersion {
                    let hit = SplitAt {
                        media,
                        p,
                        d: r.d,
                        ns,
                        cos_i,
                        entering,
                        depth: r.depth,
                    };
                    let full = self.spectrum(tp, w);
                    self.split(&hit, &full, model, n_grid, w);
                    return;
                }
                let eta = if entering { 1.0 / n_const } else { *n_const };
                // What the children keep for their next hit: inside a convex stone, the
                // facet reflected off; outside it, the stone (a ray moving off a convex
                // stone, reflected or refracted, cannot meet it again).
                let stone = if hull.is_some() { surface } else { OUTSIDE };
                let (off, out) = if entering {
                    ((ENTERED, stone), (ENTERED, OUTSIDE))
                } else {
                    ((facet, OUTSIDE), (ENTERED, stone))
                };
                match refract(r.d, ns, eta) {
                    None => {
                        w.n.tir += 1;
                        self.push_white_from(w, refl, tp, off);
                    }
                    Some((dt, _)) => {
                        let f = fresnel_dielectric(cos_i, eta);
                        let reflected = self.scaled(tp, f, w);
                        self.push_white_from(w, refl, reflected, off);
                        let b = Bounce {
                            d: dt,
                            inside: media.refracted,
                            ..refl
                        };
                        let refracted = self.scaled(tp, 1.0 - f, w);
                        self.push_white_from(w, b, refracted, out);
                    }
                }
            }
        }
    }

    /// Splits a white ray at a dispersive surface.
    fn split(&self, h: &SplitAt, tp: &Smooth, model: &IndexModel, n_grid: &Smooth, w: &mut Walk) {
        w.n.splits += 1;
        w.out.splits += 1;
        // Reflection: one white ray with the exact Fresnel reflectance per wavelength.
        let mut refl = *tp;
        for (v, &ni) in refl.0.iter_mut().zip(n_grid.0.iter()) {
            *v *= fresnel_dielectric(h.cos_i, if h.entering { 1.0 / ni } else { ni });
        }
        let refl = self.spectral(refl, w);
        // Reflected off the outside of a convex stone, the ray cannot meet it again.
        let left = if h.entering {
            h.media.refracted
        } else {
            OUTSIDE
        };
        self.push_white_from(
            w,
            Bounce {
                inside: h.media.reflected,
                p: h.p,
                ns: h.ns,
                d: reflect(h.d, h.ns),
                depth: h.depth,
            },
            refl,
            (ENTERED, left),
        );
        // Refraction: stratum rays, then one line ray per distinct line.
        let s = self.scene;
        if h.depth + 1 > self.settings.max_depth {
            w.n.cut_depth += 1;
            return;
        }
        // The strata entering a convex stone go into one bundle (unless the per-ray path
        // is asked for); any other refraction queues them one by one.
        let bundled = !self.settings.per_ray
            && h.media.refracted != OUTSIDE
            && s.hull(h.media.refracted).is_some();
        let origin = h.p - h.ns * offset(h.p);
        if bundled {
            let b = Bundle {
                inside: h.media.refracted,
                origin,
                depth: h.depth + 1,
                start: w.scratch.lanes.len(),
                mono_len: w.scratch.mono.len(),
            };
            w.scratch.bundles.push(b);
        }
        let mut lane_id = 0u32;
        let mut spawn = |lambda: f32, kind: Mono, w: &mut Walk| {
            let ior = model.n(lambda as f64) as f32;
            let eta = if h.entering { 1.0 / ior } else { ior };
            let Some((dt, _)) = refract(h.d, h.ns, eta) else {
                w.n.tir += 1;
                return;
            };
            let weight = tp.eval(lambda) * (1.0 - fresnel_dielectric(h.cos_i, eta));
            w.n.mono_rays += 1;
            if let Mono::Line(_) = kind {
                w.n.line_rays += 1;
            }
            if weight < self.settings.min_throughput {
                w.n.cut_weight += 1;
                return;
            }
            if bundled {
                let sky = Sky::of(s, lambda, kind);
                let c = LaneConst {
                    lambda,
                    kind,
                    ior,
                    sky,
                    cmf: cmf(lambda),
                };
                w.scratch.lanes.push(origin, dt, c, weight, lane_id);
                lane_id += 1;
                return;
            }
            w.scratch.mono.push(MonoRay {
                o: origin,
                d: dt,
                depth: h.depth + 1,
                inside: h.media.refracted,
                lambda,
                kind,
                throughput: weight,
                left: OUTSIDE,
            });
        };
        if s.has_smooth_emission {
            for k in 0..self.settings.wavelengths {
                if self.cancelled() {
                    break;
                }
                let lambda = STRATA_NM.0 + (k as f32 + w.jitter) * self.band;
                spawn(lambda, Mono::Band(self.band), w);
            }
        }
        for (i, &l) in s.lines.iter().enumerate() {
            if self.cancelled() {
                break;
            }
            spawn(l, Mono::Line(i as u32), w);
        }
        if bundled {
            if lane_id == 0 {
                w.scratch.bundles.pop();
            } else {
                w.n.bundles += 1;
            }
        }
    }

    /// Traces a wavelength bundle until every lane has left the stone or died: the rays
    /// that refract out are queued on the mono stack in the order the per-ray path would
    /// have traced them (lane by lane, last lane first, each lane's escapes in bounce
    /// order), so diffuse hits beyond draw the same light samples. Every lane-step does what
    /// [`Tracer::mono_ray`] does for a ray inside a convex stone, with the same arithmetic.
    fn trace_bundle(&self, b: Bundle, w: &mut Walk) {
        let s = self.scene;
        let Surface::Dielectric {
            absorption,
            hull: Some(hull),
            ..
        } = &s.surfaces[b.inside as usize]
        else {
            unreachable!("bundles are made only inside convex dielectrics");
        };
        let start = b.start;
        let ends = s.leaving_ends(b.inside);
        let planes = hull.planes();
        let mut shared = Some(b.origin);
        let mut depth = b.depth;
        w.scratch.escaped.clear();
        loop {
            let n = w.scratch.lanes.len() - start;
            if n == 0 || self.cancelled() {
                break;
            }
            w.n.rays += n as u64;
            w.n.mono_casts += n as u64;
            w.n.bundle_lanes += n as u64;
            let st = Step {
                inside: b.inside,
                start,
                hull,
                absorption: absorption.as_deref(),
                shared,
                depth,
                ends,
            };
            // Four lanes at a time against the facet of the lane before them, which the
            // neighbouring wavelengths almost always share (the first group: the facet that
            // rays leaving the first lane's last facet in about its direction last left
            // by); a lane that facet does not take searches from that learned guess.
            let learned_slot =
                |lane: &Lane| Guesses::key(b.inside, lane.facet, direction_bin(lane.d));
            let first = learned_slot(&w.scratch.lanes.lane[start]);
            let mut guess = w.scratch.guesses.get(first, planes);
            let mut kept = start;
            for i in (0..n).step_by(4) {
                let g = (n - i).min(4);
                let k0 = start + i;
                let sc = &mut *w.scratch;
                if g <= 2 {
                    // One or two lanes: the scalar search from the facet of the lane before
                    // (four neighbours to a step) and the scalar step cost less than a
                    // four-lane step with lanes of nothing; three lanes take the four-lane
                    // one.
                    for k in k0..k0 + g {
                        let lane = w.scratch.lanes.lane[k];
                        let o = shared.unwrap_or(lane.o);
                        let exit = hull.exit_near(o, lane.d, guess);
                        let (t, j) = exit.unwrap_or((f32::INFINITY, 0));
                        if t.is_finite() {
                            guess = j;
                        }
                        self.bundle_lane(&st, k, (t, j), &mut kept, w);
                    }
                    continue;
                }
                let (o4, d4) = sc.lanes.load4(k0, g, shared);
                let mut tried = guess;
                let (sure, t4) = hull.leaves_by4(o4, d4, tried);
                let mut t = t4.max(Vec4::ZERO).to_array();
                let mut facet = [tried; 4];
                // Lanes `tried` does not take: the first searches from its learned guess,
                // then the four lanes are tried again against the facet it found (lanes
                // that have drifted apart share it in pairs or threes).
                let mut pending = ((1u32 << g) - 1) & !sure;
                while pending != 0 {
                    let q = pending.trailing_zeros() as usize;
                    pending &= pending - 1;
                    let lane = sc.lanes.lane[k0 + q];
                    let at = learned_slot(&lane);
                    let o = shared.unwrap_or(lane.o);
                    (t[q], facet[q]) = match hull.exit_near(o, lane.d, sc.guesses.get(at, planes)) {
                        Some((t, j)) => {
                            sc.guesses.set(at, j);
                            (t, j)
                        }
                        None => (f32::INFINITY, 0),
                    };
                    if pending != 0 && t[q].is_finite() && facet[q] != tried {
                        tried = facet[q];
                        let (again, t4) = hull.leaves_by4(o4, d4, tried);
                        let t4 = t4.max(Vec4::ZERO).to_array();
                        let mut taken = again & pending;
                        pending &= !taken;
                        while taken != 0 {
                            let r = taken.trailing_zeros() as usize;
                            taken &= taken - 1;
                            (t[r], facet[r]) = (t4[r], tried);
                        }
                    }
                }
                for q in g..4 {
                    (t[q], facet[q]) = (t[g - 1], facet[g - 1]);
                }
                if let Some(q) = (0..g).rev().find(|&q| t[q].is_finite()) {
                    guess = facet[q];
                }
                if st.absorption.is_none() && t[..g].iter().all(|t| t.is_finite()) {
                    self.bundle_lanes4(&st, k0, g, (o4, d4), (t, facet), &mut kept, w);
                } else {
                    for q in 0..g {
                        self.bundle_lane(&st, k0 + q, (t[q], facet[q]), &mut kept, w);
                    }
                }
            }
            w.scratch.lanes.lane.truncate(kept);
            shared = None;
            depth += 1;
        }
        w.scratch.lanes.truncate(start);
        // Popped last-pushed first: so pushed by lane, and within a lane deepest first. The
        // escapes were recorded a step at a time (depth ascending), so a counting sort by
        // lane, filling each lane's run from its end, gives that order in linear time (a
        // comparison sort of them took a third of the bundle time at N = 27).
        let sc = &mut *w.scratch;
        let lanes = sc
            .escaped
            .iter()
            .map(|e| e.0 as usize + 1)
            .max()
            .unwrap_or(0);
        sc.run_end.clear();
        sc.run_end.resize(lanes + 1, 0);
        for e in &sc.escaped {
            sc.run_end[e.0 as usize + 1] += 1;
        }
        for l in 0..lanes {
            sc.run_end[l + 1] += sc.run_end[l];
        }
        // `run_end[l + 1]` is now the end of lane l's run; fill runs backwards.
        sc.slot.clear();
        sc.slot.resize(sc.escaped.len(), 0);
        for (i, e) in sc.escaped.iter().enumerate() {
            let end = &mut sc.run_end[e.0 as usize + 1];
            *end -= 1;
            sc.slot[*end as usize] = i as u32;
        }
        sc.mono
            .extend(sc.slot.iter().map(|&i| sc.escaped[i as usize].2));
        sc.escaped.clear();
    }

    /// One lane's step of a bundle: what [`Tracer::mono_ray`] does for a ray inside a
    /// convex stone, from the exit found for lane `i`. The reflection stays in the bundle
    /// (compacted to `kept`), the refraction leaves it.
    fn bundle_lane(
        &self,
        st: &Step,
        k: usize,
        (t, facet): (f32, u32),
        kept: &mut usize,
        w: &mut Walk,
    ) {
        let l = &w.scratch.lanes;
        let lane = l.lane[k];
        let c = l.consts[st.start + lane.id as usize];
        let r = MonoRay {
            o: st.shared.unwrap_or(lane.o),
            d: lane.d,
            depth: st.depth,
            inside: st.inside,
            lambda: c.lambda,
            kind: c.kind,
            throughput: lane.weight,
            left: OUTSIDE,
        };
        let (ior, id) = (c.ior, lane.id);
        if !t.is_finite() {
            self.mono_escape(&r, (c.sky, c.cmf), w);
            return;
        }
        let normal = st.hull.plane(facet);
        let p = r.o + t * r.d;
        let entering = r.d.dot(normal) < 0.0;
        let ns = if entering { normal } else { -normal };
        let media = Media::at(st.inside, true, entering);
        let refl = Bounce {
            inside: media.reflected,
            p,
            ns,
            d: reflect(r.d, ns),
            depth: r.depth,
        };
        let mut weight = r.throughput;
        if !entering {
            if let Some(a) = st.absorption {
                weight *= (-a.eval(r.lambda) * t).exp();
            }
        }
        let eta = if entering { 1.0 / ior } else { ior };
        // The children, reflection first as `mono_ray` queues them.
        let mut children = [(refl, weight), (refl, 0.0)];
        let count = match refract(r.d, ns, eta) {
            None => {
                w.n.tir += 1;
                1
            }
            Some((dt, _)) => {
                let f = fresnel_dielectric(-r.d.dot(ns), eta);
                children[0].1 = weight * f;
                children[1] = (
                    Bounce {
                        d: dt,
                        inside: media.refracted,
                        ..refl
                    },
                    weight * (1.0 - f),
                );
                2
            }
        };
        for &(c, cw) in &children[..count] {
            if !self.admit(w, c.depth, cw) {
                continue;
            }
            if c.inside == st.inside {
                // Stays in the stone: at most one child per lane, so `kept ≤ k`.
                w.scratch.lanes.keep(k, *kept, c.origin(), c.d, cw, facet);
                *kept += 1;
            } else {
                let out = MonoRay {
                    o: c.origin(),
                    d: c.d,
                    inside: c.inside,
                    depth: st.depth + 1,
                    throughput: cw,
                    left: st.inside,
                    ..r
                };
                self.leave_bundle(st, id, out, w);
            }
        }
    }

    /// [`Tracer::bundle_lane`] for the `g ≤ 4` lanes from `k0`, with finite exit distances,
    /// in a stone without absorption: the geometry, Snell and Fresnel four lanes at a time,
    /// with the scalar path's arithmetic operation for operation (so the same bits), then
    /// the children queued lane by lane in order.
    #[allow(clippy::too_many_arguments)]
    fn bundle_lanes4(
        &self,
        st: &Step,
        k0: usize,
        g: usize,
        ([ox, oy, oz], [dx, dy, dz]): ([Vec4; 3], [Vec4; 3]),
        (t, facet): ([f32; 4], [u32; 4]),
        kept: &mut usize,
        w: &mut Walk,
    ) {
        let l = &w.scratch.lanes;
        let t = Vec4::from_array(t);
        let (mx, my, mz) = if facet.iter().all(|&f| f == facet[0]) {
            // One facet for all four (the common case): its normal in every lane.
            let n = st.hull.plane(facet[0]);
            (Vec4::splat(n.x), Vec4::splat(n.y), Vec4::splat(n.z))
        } else {
            let normal = facet.map(|f| st.hull.plane(f));
            (
                Vec4::from_array(normal.map(|n| n.x)),
                Vec4::from_array(normal.map(|n| n.y)),
                Vec4::from_array(normal.map(|n| n.z)),
            )
        };
        let dn = dx * mx + dy * my + dz * mz;
        if dn.cmplt(Vec4::ZERO).any() {
            // Entering from inside (not met in a convex stone): the scalar path decides.
            for q in 0..g {
                self.bundle_lane(st, k0 + q, (t[q], facet[q]), kept, w);
            }
            return;
        }
        // Leaving: the normal on the ray's side is the inward one.
        let (nx, ny, nz) = (-mx, -my, -mz);
        let (px, py, pz) = (ox + t * dx, oy + t * dy, oz + t * dz);
        // reflect(d, ns)
        let dd = dx * nx + dy * ny + dz * nz;
        let two_dd = Vec4::splat(2.0) * dd;
        let (rx, ry, rz) = (dx - two_dd * nx, dy - two_dd * ny, dz - two_dd * nz);
        let four = std::array::from_fn(|q| &l.lane[k0 + q.min(g - 1)]);
        let weight = gather(four, |l| l.weight);
        let ior = |q: usize| l.consts[st.start + four[q].id as usize].ior;
        let eta = Vec4::new(ior(0), ior(1), ior(2), ior(3));
        let one = Vec4::ONE;
        // refract(d, ns, eta)
        let cos_i = -dd;
        let sin2_t = eta * eta * (one - cos_i * cos_i).max(Vec4::ZERO);
        let tir_mask = sin2_t.cmpge(one);
        let tir = tir_mask.bitmask();
        let cos_t = (one - sin2_t).sqrt();
        let kk = eta * cos_i - cos_t;
        let (tx, ty, tz) = (eta * dx + kk * nx, eta * dy + kk * ny, eta * dz + kk * nz);
        let f = fresnel_dielectric4(cos_i, eta);
        // Bounce::origin for both children.
        let eps = Vec4::splat(1e-5) * (one + px.abs().max(py.abs()).max(pz.abs()));
        let side = |ddot: Vec4| {
            let up = ddot.cmpgt(Vec4::ZERO);
            (
                Vec4::select(up, nx, -nx) * eps,
                Vec4::select(up, ny, -ny) * eps,
                Vec4::select(up, nz, -nz) * eps,
            )
        };
        let (ex, ey, ez) = side(rx * nx + ry * ny + rz * nz);
        let refl_o = [px + ex, py + ey, pz + ez].map(|v| v.to_array());
        let refl_d = [rx, ry, rz].map(|v| v.to_array());
        let (ex, ey, ez) = side(tx * nx + ty * ny + tz * nz);
        let refr_o4 = [px + ex, py + ey, pz + ez];
        let refr_o = refr_o4.map(|v| v.to_array());
        let refr_d = [tx, ty, tz].map(|v| v.to_array());
        let refl_w4 = Vec4::select(tir_mask, weight, weight * f);
        let refr_w4 = weight * (one - f);
        // The cut-offs of `admit` as masks, counted the same way: the reflection of every
        // lane, the refraction of every lane that is not totally reflected.
        let lanes = (1u32 << g) - 1;
        let tir = tir & lanes;
        let refracts = lanes & !tir;
        w.n.tir += tir.count_ones() as u64;
        let (keep, leave) = if st.depth + 1 > self.settings.max_depth {
            w.n.cut_depth += (lanes.count_ones() + refracts.count_ones()) as u64;
            (0, 0)
        } else {
            let min = Vec4::splat(self.settings.min_throughput);
            let refl_cut = refl_w4.cmplt(min).bitmask() & lanes;
            let refr_cut = refr_w4.cmplt(min).bitmask() & refracts;
            w.n.cut_weight += (refl_cut.count_ones() + refr_cut.count_ones()) as u64;
            (lanes & !refl_cut, refracts & !refr_cut)
        };
        let lane = |v: &[[f32; 4]; 3], q: usize| Vec3::new(v[0][q], v[1][q], v[2][q]);
        let (refl_w, refr_w) = (refl_w4.to_array(), refr_w4.to_array());
        // Into a lights-only scene, the lanes that surely miss every light see the sky: its
        // texels found four lanes at a time (the lanes that do not leave look along the
        // first leaving lane, so every lookup is of a real direction).
        let (env, mut sky_texel) = (self.scene.environment.as_deref(), None);
        if st.ends && leave != 0 {
            if let Some(env) = env {
                let q0 = leave.trailing_zeros() as usize;
                let leaving = BVec4A::from_array(std::array::from_fn(|q| leave & (1 << q) != 0));
                let pick = |v: Vec4| Vec4::select(leaving, v, Vec4::splat(v[q0]));
                sky_texel = Some(env.index4([pick(tx), pick(ty), pick(tz)]));
            }
        }
        // Into a lights-only scene, the lanes the early outs show meet nothing, four at once.
        let missing = if st.ends && leave != 0 {
            self.scene
                .misses_all_leaving4(st.inside, refr_o4, [tx, ty, tz])
        } else {
            0
        };
        // Lanes that leave first (their ids and constants are read before any slot is
        // reused), then the kept ones compacted in order.
        let mut m = leave;
        while m != 0 {
            let q = m.trailing_zeros() as usize;
            m &= m - 1;
            let l = &w.scratch.lanes;
            let id = l.lane[k0 + q].id;
            let c = l.consts[st.start + id as usize];
            let (o, d) = (lane(&refr_o, q), lane(&refr_d, q));
            if missing & (1 << q) != 0 {
                // What `mono_ray` does for a ray that meets nothing, with the same arithmetic.
                w.n.rays += 1;
                w.n.mono_casts += 1;
                let seen = match (env, sky_texel) {
                    (Some(env), Some(texel)) => c.sky.of_texel(env.at(texel[q])),
                    _ => c.sky.seen(env, d),
                };
                w.out.xyz += (refr_w[q] * seen) * c.cmf;
                continue;
            }
            let out = MonoRay {
                o,
                d,
                depth: st.depth + 1,
                inside: OUTSIDE,
                lambda: c.lambda,
                kind: c.kind,
                throughput: refr_w[q],
                left: st.inside,
            };
            self.leave_bundle(st, id, out, w);
        }
        if keep == 0b1111 {
            // All four stay (the common case): a fixed loop of four.
            let l = &mut w.scratch.lanes;
            for q in 0..4 {
                l.keep(
                    k0 + q,
                    *kept + q,
                    lane(&refl_o, q),
                    lane(&refl_d, q),
                    refl_w[q],
                    facet[q],
                );
            }
            *kept += 4;
            return;
        }
        let mut m = keep;
        while m != 0 {
            let q = m.trailing_zeros() as usize;
            m &= m - 1;
            let (o, d) = (lane(&refl_o, q), lane(&refl_d, q));
            w.scratch
                .lanes
                .keep(k0 + q, *kept, o, d, refl_w[q], facet[q]);
            *kept += 1;
        }
    }

    /// A ray refracted out of a bundle's stone: traced at once when only lights and sky lie
    /// beyond, else kept to be queued in the per-ray order.
    fn leave_bundle(&self, st: &Step, id: u32, out: MonoRay, w: &mut Walk) {
        if st.ends {
            // Nothing it meets spawns a ray or draws a sample: nothing to order. What it
            // sees of the sky comes from the lane's constants.
            let c = &w.scratch.lanes.consts[st.start + id as usize];
            let seen = (c.sky, c.cmf);
            self.mono_ray_seeing(out, || seen, w);
        } else {
            w.scratch.escaped.push((id, st.depth, out));
        }
    }

    /// Whether a ray spawned at a hit at `depth` with `weight` (for a white ray, its largest
    /// sample) is traced: the depth limit, then the throughput cut-off, each counted.
    #[inline]
    fn admit(&self, w: &mut Walk, depth: u32, weight: f32) -> bool {
        if depth + 1 > self.settings.max_depth {
            w.n.cut_depth += 1;
            return false;
        }
        if weight < self.settings.min_throughput {
            w.n.cut_weight += 1;
            return false;
        }
        true
    }

    /// Queues a white ray leaving `b.p` along `b.d`, unless the depth limit or the
    /// throughput cut-off ends it.
    #[inline]
    fn push_white(&self, w: &mut Walk, b: Bounce, tp: Tp) {
        self.push_white_from(w, b, tp, (ENTERED, OUTSIDE));
    }

    /// [`Tracer::push_white`] with the new ray's exit-guess facet and the convex object it
    /// leaves ([`WhiteRay`]).
    fn push_white_from(&self, w: &mut Walk, b: Bounce, tp: Tp, (facet, left): (u32, u32)) {
        let max = match tp {
            Tp::Grey(k) => k,
            // Past the depth limit the largest sample is not needed: `admit` cuts first.
            Tp::Spectral(_) if b.depth + 1 > self.settings.max_depth => 0.0,
            Tp::Spectral(i) => w.scratch.spectra[i as usize].max(),
        };
        if !self.admit(w, b.depth, max) {
            return;
        }
        w.scratch.white.push(WhiteRay {
            o: b.origin(),
            d: b.d,
            depth: b.depth + 1,
            inside: b.inside,
            throughput: tp,
            facet,
            left,
        });
    }

    /// A white ray's next hit (distance, outward normal, surface) and, inside a convex
    /// stone, the facet it leaves by (else [`ENTERED`]): inside, the exit search from a
    /// learned guess (the full search's answer, bit for bit); just off a convex stone, the
    /// scene without it; from outside, the stone's planes and the scene without it
    /// ([`FrameScene::intersect_outside`]); on the per-ray reference path, the BVH.
    #[inline]
    fn white_hit(&self, r: &WhiteRay, w: &mut Walk) -> Option<(f32, Vec3, u32, u32)> {
        let s = self.scene;
        if self.settings.per_ray {
            // The reference path: the full search and the whole BVH.
            let (t, n, surface) = next_hit(s, r.o, r.d, r.inside)?;
            return Some((t, n, surface, ENTERED));
        }
        if r.inside != OUTSIDE {
            if let Some(h) = s.hull(r.inside) {
                let key = Guesses::key(r.inside, r.facet, direction_bin(r.d));
                let g = &mut w.scratch.guesses;
                let (t, j) = h.exit_near(r.o, r.d, g.get(key, h.planes()))?;
                g.set(key, j);
                return Some((t, h.plane(j), r.inside, j));
            }
        }
        let (t, n, surface) = if r.left != OUTSIDE {
            s.intersect_leaving(r.left, r.o, r.d)?
        } else if r.inside == OUTSIDE {
            s.intersect_outside(r.o, r.d)?
        } else {
            next_hit(s, r.o, r.d, r.inside)?
        };
        Some((t, n, surface, ENTERED))
    }

    #[inline]
    fn push_mono(&self, w: &mut Walk, r: &MonoRay, b: Bounce, weight: f32) {
        if !self.admit(w, b.depth, weight) {
            return;
        }
        w.scratch.mono.push(MonoRay {
            o: b.origin(),
            d: b.d,
            inside: b.inside,
            depth: b.depth + 1,
            throughput: weight,
            left: OUTSIDE,
            ..*r
        });
    }

    /// What a monochromatic ray sees of an emission: the smooth part over its band, or its line.
    #[inline]
    fn mono_emission(&self, e: &Emission, r: &MonoRay) -> f32 {
        match r.kind {
            Mono::Band(b) => b * e.smooth.eval(r.lambda),
            Mono::Line(i) => e.line(i),
        }
    }

    /// A monochromatic ray that leaves the scene: what it sees of the environment or the
    /// background, from its [`Sky`] and cmf(λ).
    #[inline]
    fn mono_escape(&self, r: &MonoRay, (sky, cmf): (Sky, Vec3), w: &mut Walk) {
        let seen = sky.seen(self.scene.environment.as_deref(), r.d);
        w.out.xyz += (r.throughput * seen) * cmf;
    }

    fn mono_ray(&self, r: MonoRay, w: &mut Walk) {
        let sky = || (Sky::of(self.scene, r.lambda, r.kind), cmf(r.lambda));
        self.mono_ray_seeing(r, sky, w);
    }

    /// [`Tracer::mono_ray`] with the ray's sky and cmf(λ) from `sky` (asked only if the ray
    /// leaves the scene).
    #[inline]
    fn mono_ray_seeing(&self, r: MonoRay, sky: impl FnOnce() -> (Sky, Vec3), w: &mut Walk) {
        let s = self.scene;
        w.n.rays += 1;
        w.n.mono_casts += 1;
        let hit = if r.left != OUTSIDE && r.inside == OUTSIDE {
            s.intersect_leaving(r.left, r.o, r.d)
        } else {
            next_hit(s, r.o, r.d, r.inside)
        };
        let Some(hit) = hit else {
            self.mono_escape(&r, sky(), w);
            return;
        };
        self.mono_hit(r, hit, w);
    }

    /// What [`Tracer::mono_ray`] does at its hit (distance, outward normal, surface).
    fn mono_hit(&self, r: MonoRay, (t, normal, surface): (f32, Vec3, u32), w: &mut Walk) {
        let s = self.scene;
        let p = r.o + t * r.d;
        let entering = r.d.dot(normal) < 0.0;
        let ns = if entering { normal } else { -normal };
        let refl = Bounce {
            inside: OUTSIDE,
            p,
            ns,
            d: reflect(r.d, ns),
            depth: r.depth,
        };
        match &s.surfaces[surface as usize] {
            Surface::Emitter { light } => {
                if entering {
                    let l = &s.lights[*light as usize];
                    let seen = l.cone.profile(-r.d.dot(normal));
                    let e = &l.emission;
                    w.out.xyz += (seen * r.throughput * self.mono_emission(e, &r)) * cmf(r.lambda);
                }
            }
            Surface::Mirror { reflectance } => {
                self.push_mono(w, &r, refl, r.throughput * reflectance.eval(r.lambda));
            }
            Surface::Diffuse { albedo } => {
                let weight = r.throughput * albedo.eval(r.lambda);
                let mut sum = 0.0;
                for (j, e) in s.lights.iter().enumerate() {
                    if self.cancelled() {
                        break;
                    }
                    let g = self.direct(p, ns, j, w);
                    if g > 0.0 {
                        sum += g * self.mono_emission(&e.emission, &r);
                    }
                }
                if let (Some(env), Mono::Band(b)) = (&s.environment, r.kind) {
                    let c = self.environment_direct(env, p, ns, w);
                    if c != Vec3::ZERO {
                        sum += b * basis().eval(c, r.lambda);
                    }
                }
                w.out.xyz += (weight * sum) * cmf(r.lambda);
                // The caustic photons seen through a dispersive object: those of this ray's
                // own stratum or line, which a split made at its wavelengths (their XYZ is
                // that band's light, albedo included), and the white ones, whose smooth
                // spectrum a stratum ray sees through its colour in the environment's basis
                // (clamped to the gamut, so never negative; a line ray sees none of it).
                if let Some(map) = self.caustics {
                    let strata = self.settings.wavelengths;
                    let band = match r.kind {
                        Mono::Band(b) => stratum(r.lambda, b, strata),
                        Mono::Line(i) => strata + i,
                    };
                    let (own, white) = map.radiance_of_band(p, ns, band);
                    w.out.xyz += r.throughput * own;
                    if let Mono::Band(b) = r.kind {
                        let c = xyz_to_linear_srgb(white).max(Vec3::ZERO);
                        if c != Vec3::ZERO {
                            w.out.xyz +=
                                (r.throughput * b * basis().eval(c, r.lambda)) * cmf(r.lambda);
                        }
                    }
                }
            }
            Surface::Dielectric {
                model,
                absorption,
                hull,
                ..
            } => {
                let media = Media::at(surface, hull.is_some(), entering);
                let refl = Bounce {
                    inside: media.reflected,
                    ..refl
                };
                let mut weight = r.throughput;
                if !entering {
                    if let Some(a) = absorption {
                        weight *= (-a.eval(r.lambda) * t).exp();
                    }
                }
                let ior = model.n(r.lambda as f64) as f32;
                let eta = if entering { 1.0 / ior } else { ior };
                match refract(r.d, ns, eta) {
                    None => {
                        w.n.tir += 1;
                        self.push_mono(w, &r, refl, weight);
                    }
                    Some((dt, _)) => {
                        let f = fresnel_dielectric(-r.d.dot(ns), eta);
                        self.push_mono(w, &r, refl, weight * f);
                        let b = Bounce {
                            d: dt,
                            inside: media.refracted,
                            ..refl
                        };
                        self.push_mono(w, &r, b, weight * (1.0 - f));
                    }
                }
            }
        }
    }

    /// The direct-lighting factor of light `j` at a Lambertian point: the estimate of
    /// `(1/π) ∫ V cos θ_p cos θ_l / r² dA` with `shadow_samples` stratified area samples, so
    /// that reflected radiance = albedo · emitted radiance · factor.
    ///
    /// A spot weights each sample by its profile `s(cos θ_l)`. A collimated beam is
    /// exact and noiseless: its emission is the irradiance E across the beam, so the
    /// factor is `cos θ_p / π` where the point, projected back along the beam onto the
    /// emitter's plane, lands on the emitter unoccluded, and zero elsewhere.
    fn direct(&self, p: Vec3, ns: Vec3, j: usize, w: &mut Walk) -> f32 {
        let s = self.scene;
        let e = &s.lights[j];
        let m = self.settings.shadow_samples;
        let eps = offset(p);
        let o = p + ns * eps;
        if e.cone == Cone::Collimated {
            return self.beam_direct(o, ns, e, w);
        }
        let mut g = 0.0;
        for k in 0..m {
            if self.cancelled() {
                break;
            }
            let u = (k as f32 + w.sampler.next_light()) / m as f32;
            let (q, nl) = e.sample(u, w.sampler.next_light(), w.sampler.next_light());
            let to = q - o;
            let d2 = to.length_squared();
            let dist = d2.sqrt();
            let wn = to / dist;
            let cos_p = ns.dot(wn);
            let cos_l = -nl.dot(wn);
            // 1 for a Lambertian emitter (so its estimate is unchanged), the spot's falloff.
            let prof = e.cone.profile(cos_l);
            if cos_p <= 0.0 || cos_l <= 0.0 || prof <= 0.0 {
                continue;
            }
            w.n.rays += 1;
            w.n.shadow_rays += 1;
            if !s.occluded(o, wn, dist * (1.0 - 1e-4) - eps) {
                g += prof * cos_p * cos_l / d2;
            }
        }
        g * e.area / (m as f32 * PI)
    }

    /// [`Tracer::direct`] of a collimated beam from the offset point `o`.
    fn beam_direct(&self, o: Vec3, ns: Vec3, e: &Emitter, w: &mut Walk) -> f32 {
        let a = e.axis;
        let back = -a;
        let cos_p = ns.dot(back);
        if cos_p <= 0.0 {
            return 0.0;
        }
        // Distance back along the beam to the emitter's plane.
        let t = (e.tris[0][0] - o).dot(a) / back.dot(a);
        if t <= 0.0 || !e.contains(o + back * t) {
            return 0.0;
        }
        w.n.rays += 1;
        w.n.shadow_rays += 1;
        if self.scene.occluded(o, back, t * (1.0 - 1e-4)) {
            return 0.0;
        }
        cos_p / PI
    }
}

impl Tracer<'_> {
    /// The environment's direct light at a Lambertian point, as the linear sRGB whose
    /// spectrum (`Σ c_k B_k`) times the albedo is the reflected radiance: the estimate of
    /// `(1/π) ∫ L(ω) V(ω) cos θ dω` with `shadow_samples` luminance-sampled directions,
    /// `(1/m) Σ L(ω) V cos θ / (π p(ω))`, the first dimension (the map row) stratified. The
    /// map is linear in RGB and so is the estimate: the spectrum is formed once, after the
    /// sum. Directions below the surface contribute nothing, so no light path is missed or
    /// counted twice (a Whitted diffuse surface sends no other ray toward the map).
    fn environment_direct(&self, env: &Environment, p: Vec3, ns: Vec3, w: &mut Walk) -> Vec3 {
        let s = self.scene;
        let m = self.settings.shadow_samples;
        let eps = offset(p);
        let o = p + ns * eps;
        let mut c = Vec3::ZERO;
        for k in 0..m {
            let u0 = (k as f32 + w.sampler.next_light()) / m as f32;
            let u = [
                u0,
                w.sampler.next_light(),
                w.sampler.next_light(),
                w.sampler.next_light(),
            ];
            let Some((d, rgb, pdf)) = env.sample(u) else {
                continue;
            };
            let cos = ns.dot(d);
            if cos <= 0.0 {
                continue;
            }
            w.n.rays += 1;
            w.n.shadow_rays += 1;
            if !s.occluded(o, d, f32::INFINITY) {
                c += rgb * (cos / pdf);
            }
        }
        c / (m as f32 * PI)
    }
}

/// Which object the reflected and the refracted ray travel inside after a dielectric hit.
#[derive(Clone, Copy)]
struct Media {
    reflected: u32,
    refracted: u32,
}

impl Media {
    /// At a hit on dielectric `surface` (convex if it has a hull): entering, the reflection
    /// stays outside and the refraction goes in; leaving, the reverse. Objects without a hull
    /// are left to the BVH.
    #[inline]
    fn at(surface: u32, convex: bool, entering: bool) -> Media {
        let inner = if convex { surface } else { OUTSIDE };
        if entering {
            Media {
                reflected: OUTSIDE,
                refracted: inner,
            }
        } else {
            Media {
                reflected: inner,
                refracted: OUTSIDE,
            }
        }
    }
}

/// Where a secondary ray leaves from.
#[derive(Clone, Copy)]
struct Bounce {
    /// The object the new ray travels inside, or [`OUTSIDE`].
    inside: u32,
    p: Vec3,
    /// Normal on the incident side.
    ns: Vec3,
    d: Vec3,
    /// Depth of the ray that arrived.
    depth: u32,
}

impl Bounce {
    /// The hit point nudged to the side the new ray leaves from.
    #[inline]
    fn origin(&self) -> Vec3 {
        let eps = offset(self.p);
        let side = if self.d.dot(self.ns) > 0.0 {
            self.ns
        } else {
            -self.ns
        };
        self.p + side * eps
    }
}

/// A white ray's hit on a dispersive surface.
struct SplitAt {
    media: Media,
    p: Vec3,
    d: Vec3,
    ns: Vec3,
    cos_i: f32,
    entering: bool,
    depth: u32,
}

/// XYZ of a white ray's throughput times an emission: the smooth product integrated, plus
/// each of the emission's own lines weighted by the throughput at its wavelength (Eq. 7).
#[inline]
fn white_emission(e: &Emission, tp: &Smooth) -> Vec3 {
    if e.dark {
        // What the products below give: zero (the throughput is finite and never negative).
        return Vec3::ZERO;
    }
    let mut v = xyz_smooth_product(tp, &e.smooth);
    for l in &e.lines {
        if l.weight > 0.0 {
            v += (l.weight * tp.eval(l.lambda)) * cmf(l.lambda);
        }
    }
    v
}
