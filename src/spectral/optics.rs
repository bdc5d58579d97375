//! Specular optics: mirror reflection, Snell refraction, exact unpolarized Fresnel.
//!
//! Conventions: `d` is the unit direction of travel, `n` the unit surface normal on the
//! side the ray arrives from (`d · n < 0`), and `eta = n_incident / n_transmitted`.

use glam::Vec3;

use crate::wide::F;

/// Mirror reflection of `d` about the normal `n` (either orientation).
#[inline]
pub fn reflect(d: Vec3, n: Vec3) -> Vec3 {
    d - 2.0 * d.dot(n) * n
}

/// Snell's law `η_i sin θ_i = η_t sin θ_t` in vector form. Returns the refracted direction
/// and cos θ_t, or `None` under total internal reflection.
#[inline]
pub fn refract(d: Vec3, n: Vec3, eta: f32) -> Option<(Vec3, f32)> {
    let cos_i = -d.dot(n);
    let sin2_t = eta * eta * (1.0 - cos_i * cos_i).max(0.0);
    if sin2_t >= 1.0 {
        return None;
    }
    let cos_t = (1.0 - sin2_t).sqrt();
    Some((eta * d + (eta * cos_i - cos_t) * n, cos_t))
}

/// Unpolarized Fresnel reflectance of a smooth dielectric interface,
/// `R = (R_s + R_p)/2` with `R_s = ((η_i cos i − η_t cos t)/(η_i cos i + η_t cos t))²` and
/// `R_p = ((η_t cos i − η_i cos t)/(η_t cos i + η_i cos t))²`. `eta = η_i/η_t`; 1 under total
/// internal reflection. Exact, not Schlick's approximation.
#[inline]
pub fn fresnel_dielectric(cos_i: f32, eta: f32) -> f32 {
    let cos_i = cos_i.clamp(0.0, 1.0);
    let sin2_t = eta * eta * (1.0 - cos_i * cos_i);
    if sin2_t >= 1.0 {
        return 1.0;
    }
    let cos_t = (1.0 - sin2_t).sqrt();
    // Divide through by η_t: η_i/η_t = eta, η_t/η_t = 1.
    let rs = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
    let rp = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
    0.5 * (rs * rs + rp * rp)
}

/// [`fresnel_dielectric`] of W (cos i, η) pairs at once, each lane with the scalar
/// function's operations in its order (so the same bits, for any cos i that is not NaN).
#[inline(always)]
pub fn fresnel_dielectric_w<const W: usize>(cos_i: F<W>, eta: F<W>) -> F<W> {
    let one = F::splat(1.0);
    let c = cos_i.clamp(F::splat(0.0), one);
    let s2 = eta * eta * (one - c * c);
    let ct = (one - s2).sqrt();
    let rs = (eta * c - ct) / (eta * c + ct);
    let rp = (c - eta * ct) / (c + eta * ct);
    F::select(s2.ge(one), one, F::splat(0.5) * (rs * rs + rp * rp))
}

/// The critical angle (radians) for light inside a medium of relative index `n_rel > 1`.
pub fn critical_angle(n_rel: f32) -> f32 {
    (1.0 / n_rel).asin()
}
