//! The dielectric interface event: what light does where it meets the boundary between two
//! media, written once for every path that crosses one — white rays, the monochromatic rays
//! of a split, the lanes of a wavelength bundle, and caustic photons.
//!
//! Given the direction of travel `d`, the unit normal `ns` on the side the light arrives from
//! (`d · ns < 0`), the relative index `eta = n_incident / n_transmitted` and the weight that
//! arrives (already attenuated by the medium it crossed, [`absorbed`]), the event returns the
//! mirror direction with its weight `w F` and, unless the light is totally reflected, the
//! Snell direction with its weight `w (1 − F)` (F the exact unpolarised Fresnel reflectance,
//! [`fresnel_dielectric`]). Total internal reflection gives the reflection the whole weight.
//!
//! [`interface_w`] is the same function over W lanes (4, 8 or 16), each lane with the
//! scalar function's operations in its order (no fused multiply-add, no reassociation), so
//! every width gives the scalar bits; a test holds them to it on random, grazing and exactly
//! critical inputs, at each width and compiled for each instruction set this CPU has.
//!
//! **Polarisation.** The event is where a polarisation state will ride along: the Fresnel
//! step already forms the s and p amplitude ratios (`rs`, `rp` in [`fresnel_dielectric`]);
//! a Stokes or Jones state carried beside `weight` would be transformed here by the
//! Mueller matrix of those two, in the plane of incidence spanned by `d` and `ns`, and leave
//! with each child. Nothing else in the tracer needs to change for it.

use glam::Vec3;

use crate::spectral::optics::{fresnel_dielectric_w, reflect, refract};
use crate::wide::{F, M};

/// The exact unpolarised Fresnel reflectance (the event's F), for a reflection alone: a
/// split's reflected white ray weighs it at every grid wavelength.
pub use crate::spectral::optics::fresnel_dielectric;
use crate::spectral::spectrum::Smooth;

/// What leaves an interface: the reflection always, the refraction unless the light is
/// totally reflected.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Event {
    /// The mirror direction.
    pub reflected: Vec3,
    /// The reflection's weight: `w F`, or `w` under total internal reflection.
    pub reflected_weight: f32,
    /// The refracted direction and its weight `w (1 − F)`; `None` under total internal
    /// reflection.
    pub refracted: Option<(Vec3, f32)>,
}

/// The interface event for light arriving along `d` with `weight` at a boundary of
/// relative index `eta`, `ns` the normal on its side.
#[inline(always)]
pub fn interface(d: Vec3, ns: Vec3, eta: f32, weight: f32) -> Event {
    let reflected = reflect(d, ns);
    match refract(d, ns, eta) {
        None => Event {
            reflected,
            reflected_weight: weight,
            refracted: None,
        },
        Some((dt, _)) => {
            let f = fresnel_dielectric(-d.dot(ns), eta);
            Event {
                reflected,
                reflected_weight: weight * f,
                refracted: Some((dt, weight * (1.0 - f))),
            }
        }
    }
}

/// `eta` of a boundary crossed by light entering (from the air into index `n`) or leaving.
#[inline]
pub fn relative_index(n: f32, entering: bool) -> f32 {
    if entering {
        1.0 / n
    } else {
        n
    }
}

/// A weight after a path of length `t` through a medium of Beer–Lambert coefficient `a` at
/// the light's wavelength: `w e^{−a t}`.
#[inline]
pub fn absorbed(weight: f32, a: f32, t: f32) -> f32 {
    weight * (-a * t).exp()
}

/// [`absorbed`] for a whole smooth throughput, wavelength by wavelength.
#[inline]
pub fn absorbed_smooth(tp: &mut Smooth, a: &Smooth, t: f32) {
    for (v, k) in tp.0.iter_mut().zip(a.0.iter()) {
        *v *= (-k * t).exp();
    }
}

/// [`Event`] of W lanes: x, y and z of each direction as lane vectors.
#[derive(Clone, Copy, Debug)]
pub struct EventW<const W: usize> {
    /// The mirror directions.
    pub reflected: [F<W>; 3],
    /// The reflections' weights.
    pub reflected_weight: F<W>,
    /// The refracted directions (meaningless in totally reflected lanes).
    pub refracted: [F<W>; 3],
    /// The refractions' weights (meaningless in totally reflected lanes).
    pub refracted_weight: F<W>,
    /// The lanes totally reflected.
    pub tir: M<W>,
}

/// [`interface`] of W lanes, with the scalar function's arithmetic lane by lane.
#[inline(always)]
pub fn interface_w<const W: usize>(
    [dx, dy, dz]: [F<W>; 3],
    [nx, ny, nz]: [F<W>; 3],
    eta: F<W>,
    weight: F<W>,
) -> EventW<W> {
    let one = F::splat(1.0);
    // reflect(d, ns) = d − (2 (d · ns)) ns
    let dd = dx * nx + dy * ny + dz * nz;
    let two_dd = F::splat(2.0) * dd;
    let reflected = [dx - two_dd * nx, dy - two_dd * ny, dz - two_dd * nz];
    // refract(d, ns, eta)
    let cos_i = -dd;
    let sin2_t = eta * eta * (one - cos_i * cos_i).max(F::splat(0.0));
    let tir = sin2_t.ge(one);
    let cos_t = (one - sin2_t).sqrt();
    let k = eta * cos_i - cos_t;
    let refracted = [eta * dx + k * nx, eta * dy + k * ny, eta * dz + k * nz];
    let f = fresnel_dielectric_w(cos_i, eta);
    EventW {
        reflected,
        reflected_weight: F::select(tir, weight, weight * f),
        refracted,
        refracted_weight: weight * (one - f),
        tir,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wide::{Level, Wide};

    /// W lanes of `interface_w` against `interface` lane by lane, bit for bit.
    struct Agree<'c>(&'c [(Vec3, Vec3, f32, f32)]);

    impl Wide for Agree<'_> {
        type Output = usize;
        #[inline(always)]
        fn run<const W: usize>(self) -> usize {
            let mut tir = 0;
            for q in self.0.chunks(W) {
                let lane = |k: usize| q[k.min(q.len() - 1)];
                let v = |f: &dyn Fn(usize) -> f32| F::<W>::from_fn(f);
                let d = [
                    v(&|k| lane(k).0.x),
                    v(&|k| lane(k).0.y),
                    v(&|k| lane(k).0.z),
                ];
                let n = [
                    v(&|k| lane(k).1.x),
                    v(&|k| lane(k).1.y),
                    v(&|k| lane(k).1.z),
                ];
                let wide = interface_w(d, n, v(&|k| lane(k).2), v(&|k| lane(k).3));
                for k in 0..q.len() {
                    let (d, ns, eta, w) = q[k];
                    let one = interface(d, ns, eta, w);
                    let at = |v: [F<W>; 3]| Vec3::new(v[0][k], v[1][k], v[2][k]);
                    let bits = |v: Vec3| v.to_array().map(f32::to_bits);
                    let case = format!("W {W} d {d:?} n {ns:?} eta {eta:?} w {w:?}");
                    assert_eq!(bits(at(wide.reflected)), bits(one.reflected), "{case}");
                    assert_eq!(
                        wide.reflected_weight[k].to_bits(),
                        one.reflected_weight.to_bits(),
                        "{case}"
                    );
                    assert_eq!(wide.tir.test(k), one.refracted.is_none(), "{case}");
                    match one.refracted {
                        None => tir += 1,
                        Some((dt, wt)) => {
                            assert_eq!(bits(at(wide.refracted)), bits(dt), "{case}");
                            assert_eq!(wide.refracted_weight[k].to_bits(), wt.to_bits(), "{case}");
                        }
                    }
                }
            }
            tir
        }
    }

    /// The cases at every width and instruction set this CPU has (4 lanes on the baseline,
    /// and 4, 8 and 16 compiled for AVX2 and AVX-512 where present).
    fn agree(cases: &[(Vec3, Vec3, f32, f32)]) -> usize {
        let tir = Level::Base.run(Agree(cases));
        for level in [Level::avx2(), Level::avx512()].into_iter().flatten() {
            assert_eq!(level.run(Agree(cases)), tir);
        }
        assert_eq!(Agree(cases).run::<8>(), tir);
        assert_eq!(Agree(cases).run::<16>(), tir);
        tir
    }

    /// The lane event is the scalar one to the bit: on random directions, normals, indices
    /// (entering and leaving) and weights; at grazing incidence; exactly at the critical
    /// angle (sin²θ_t = 1 to the bit, on the total-reflection side) and on either side of it;
    /// at normal incidence; and at the extremes of weight that stay finite.
    #[test]
    fn lanes_are_the_scalar_event_to_the_bit_at_every_width() {
        let mut rng = crate::trace::sampler::Sampler::photon(18, 0, 0);
        let mut u = move || rng.next_photon();
        let mut cases = Vec::new();
        for _ in 0..20_000 {
            let ns = Vec3::new(u() - 0.5, u() - 0.5, u() - 0.5).normalize();
            let mut d = Vec3::new(u() - 0.5, u() - 0.5, u() - 0.5).normalize();
            if d.dot(ns) > 0.0 {
                d = -d;
            }
            let n = 1.0 + 2.5 * u();
            let eta = relative_index(n, u() < 0.5);
            cases.push((d, ns, eta, 1e-3 + u()));
        }
        // Grazing: d almost in the surface.
        let ns = Vec3::Z;
        for k in 0..64 {
            let c = (k as f32) * 1e-8;
            let d = Vec3::new((1.0 - c * c).sqrt(), 0.0, -c).normalize();
            cases.push((d, ns, 1.0 / 2.42, 1.0));
            cases.push((d, ns, 2.42, 1.0));
        }
        // Exactly critical: along x at cos θ_i = 0.6 (sin² = 0.64 exactly in f32 arithmetic
        // of the event), η with η² · 0.64 = 1 to the bit, and its neighbours.
        let d = Vec3::new(0.8, 0.0, -0.6);
        let sin2 = 1.0 - 0.6f32 * 0.6;
        let mut crit = None;
        for bits in (1.25f32.to_bits() - 64)..(1.25f32.to_bits() + 64) {
            let eta = f32::from_bits(bits);
            if eta * eta * sin2 == 1.0 {
                crit = Some(eta);
            }
            cases.push((d, ns, eta, 0.5));
        }
        assert!(crit.is_some(), "an η exactly at the critical angle");
        // Normal incidence, and the finite extremes of weight.
        for w in [f32::MIN_POSITIVE, 1e-30, 1.0, 1e30, f32::MAX] {
            cases.push((-Vec3::Z, ns, 1.0 / 1.5, w));
            cases.push((Vec3::new(0.6, 0.0, -0.8), ns, 1.7, w));
        }
        let tir = agree(&cases);
        assert!(
            tir > 1000 && tir < cases.len() / 2,
            "{tir} of {}",
            cases.len()
        );
    }

    /// The event conserves what arrives: reflected plus refracted weight is the weight that
    /// came (to rounding), all of it reflected under total internal reflection, and the
    /// refracted ray obeys Snell's law.
    #[test]
    fn the_event_conserves_weight_and_obeys_snell() {
        let ns = Vec3::Z;
        for k in 1..90 {
            let a = (k as f32).to_radians();
            let d = Vec3::new(a.sin(), 0.0, -a.cos());
            for eta in [1.0 / 2.42, 1.0 / 1.5, 1.5, 2.42] {
                let ev = interface(d, ns, eta, 0.7);
                match ev.refracted {
                    None => {
                        assert!(eta * a.sin() >= 1.0 - 1e-6);
                        assert_eq!(ev.reflected_weight, 0.7);
                    }
                    Some((dt, wt)) => {
                        assert!((ev.reflected_weight + wt - 0.7).abs() < 1e-6);
                        let sin_t = (1.0 - dt.z * dt.z).sqrt();
                        assert!((sin_t - eta * a.sin()).abs() < 1e-5, "{k}° η {eta}");
                    }
                }
                assert!((ev.reflected - Vec3::new(d.x, d.y, -d.z)).length() < 1e-6);
            }
        }
    }
}
