//! Direct light at a Lambertian point: stratified area samples of the lights, one exact
//! shadow ray for a collimated beam, luminance-sampled directions of the environment map.

use std::f32::consts::PI;

use glam::Vec3;

use crate::scene::environment::Environment;
use crate::trace::frame_scene::{Cone, Emitter};
use crate::trace::tracer::{offset, Tracer, Walk};

impl Tracer<'_> {
    /// The direct-lighting factor of light `j` at a Lambertian point: the estimate of
    /// `(1/π) ∫ V cos θ_p cos θ_l / r² dA` with `shadow_samples` stratified area samples, so
    /// that reflected radiance = albedo · emitted radiance · factor.
    ///
    /// A spot weights each sample by its profile `s(cos θ_l)`. A collimated beam is
    /// exact and noiseless: its emission is the irradiance E across the beam, so the
    /// factor is `cos θ_p / π` where the point, projected back along the beam onto the
    /// emitter's plane, lands on the emitter unoccluded, and zero elsewhere.
    pub(crate) fn direct(&self, p: Vec3, ns: Vec3, j: usize, w: &mut Walk) -> f32 {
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
    pub(crate) fn beam_direct(&self, o: Vec3, ns: Vec3, e: &Emitter, w: &mut Walk) -> f32 {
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
    /// The environment's direct light at a Lambertian point, as the linear sRGB whose
    /// spectrum (`Σ c_k B_k`) times the albedo is the reflected radiance: the estimate of
    /// `(1/π) ∫ L(ω) V(ω) cos θ dω` with `shadow_samples` luminance-sampled directions,
    /// `(1/m) Σ L(ω) V cos θ / (π p(ω))`, the first dimension (the map row) stratified. The
    /// map is linear in RGB and so is the estimate: the spectrum is formed once, after the
    /// sum. Directions below the surface contribute nothing, so no light path is missed or
    /// counted twice (a Whitted diffuse surface sends no other ray toward the map).
    pub(crate) fn environment_direct(
        &self,
        env: &Environment,
        p: Vec3,
        ns: Vec3,
        w: &mut Walk,
    ) -> Vec3 {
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
