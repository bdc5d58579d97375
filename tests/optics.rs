//! Fresnel against tests/data/oracle_fresnel.csv and prism deviation against
//! tests/data/oracle_prism_min_deviation.csv (both float64, independent scripts).

use glam::{Vec2, Vec3};

use gemfire::spectral::dispersion::preset;
use gemfire::spectral::optics::{
    critical_angle, fresnel_dielectric, fresnel_dielectric_w, reflect, refract,
};

use crate::util::{close, col, oracle};

#[test]
fn fresnel_matches_the_oracle_at_every_tabulated_angle() {
    let (h, rows) = oracle("oracle_fresnel.csv");
    let mut checked = 0;
    for r in &rows {
        let n1: f32 = r[col(&h, "n1")].parse().unwrap();
        let n2: f32 = r[col(&h, "n2")].parse().unwrap();
        let inc: f32 = r[col(&h, "incidence_deg")].parse().unwrap();
        let want: f64 = r[col(&h, "R_unpolarised")].parse().unwrap();
        match r[0].as_str() {
            "outside" | "inside" | "brewster_outside" | "brewster_inside" => {
                let got = fresnel_dielectric(inc.to_radians().cos(), n1 / n2);
                close(
                    got as f64,
                    want,
                    2e-6,
                    &format!("{} {n1}->{n2} at {inc}°", r[0]),
                );
                checked += 1;
            }
            "critical_angle_inside" => {
                close(
                    critical_angle(n1 / n2).to_degrees() as f64,
                    inc as f64,
                    1e-4,
                    "critical angle",
                );
                // Just past the critical angle everything reflects; just before, not.
                let past = fresnel_dielectric((inc + 0.01).to_radians().cos(), n1 / n2);
                let before = fresnel_dielectric((inc - 0.01).to_radians().cos(), n1 / n2);
                assert_eq!(past, 1.0);
                assert!(before < 1.0);
                checked += 1;
            }
            other => panic!("unexpected oracle row {other}"),
        }
    }
    assert_eq!(checked, rows.len());
}

#[test]
fn refraction_obeys_snell_and_reports_tir() {
    let n = Vec3::Y;
    let d = Vec3::new(0.5f32.sin(), -(0.5f32.cos()), 0.0);
    let (t, cos_t) = refract(d, n, 1.0 / 1.5).unwrap();
    close(t.length() as f64, 1.0, 1e-6, "unit");
    close((0.5f32.sin() / t.x) as f64, 1.5, 1e-5, "sin i / sin t");
    close(cos_t as f64, (-t.y) as f64, 1e-6, "cos t");
    // Inside diamond at 30° there is no transmitted ray.
    let d = Vec3::new(0.5, -(0.75f32.sqrt()), 0.0);
    assert!(refract(d, n, 2.417).is_none());
    let r = reflect(d, n);
    close(r.y as f64, 0.75f64.sqrt(), 1e-6, "mirror");
}

/// Traces a ray in the xy plane through a prism with apex angle `apex_deg` (apex at the
/// origin, pointing up, symmetric about the y axis) and returns the deviation in degrees,
/// or `None` under total internal reflection at the exit face.
fn prism_deviation(n: f32, apex_deg: f32, incidence_deg: f32) -> Option<f32> {
    let half = (apex_deg / 2.0).to_radians();
    // Outward normals of the left and right faces.
    let n_left = Vec3::new(-half.cos(), half.sin(), 0.0);
    let n_right = Vec3::new(half.cos(), half.sin(), 0.0);
    // The incident ray comes from the left, at `incidence` to the left face's normal.
    let inc = incidence_deg.to_radians();
    let inward = -n_left;
    let rot = |v: Vec3, a: f32| {
        let (s, c) = a.sin_cos();
        Vec3::new(c * v.x - s * v.y, s * v.x + c * v.y, 0.0)
    };
    // Rotate the inward normal up by the incidence: the ray arrives from below-left.
    let d_in = rot(inward, inc);
    let (d_glass, _) = refract(d_in, n_left, 1.0 / n)?;
    let (d_out, _) = refract(d_glass, -n_right, n)?;
    let a = Vec2::new(d_in.x, d_in.y);
    let b = Vec2::new(d_out.x, d_out.y);
    Some(a.angle_to(b).abs().to_degrees())
}

#[test]
fn an_n_bk7_prism_deviates_each_line_as_the_oracle_says() {
    let (h, rows) = oracle("oracle_prism_min_deviation.csv");
    let bk7 = &preset("n-bk7").unwrap().model;
    let mut by_wavelength = Vec::new();
    for r in rows.iter().filter(|r| r[0] == "Schott N-BK7") {
        let lambda: f64 = r[col(&h, "wavelength_nm")].parse().unwrap();
        let apex: f32 = r[col(&h, "apex_deg")].parse().unwrap();
        let theta: f32 = r[col(&h, "theta_in_at_min_deg")].parse().unwrap();
        let want: f64 = r[col(&h, "delta_min_deg")].parse().unwrap();
        let n = bk7.n(lambda) as f32;
        let got = prism_deviation(n, apex, theta).expect("BK7 transmits");
        close(got as f64, want, 0.01, &format!("deviation at {lambda} nm"));
        // It is a minimum: a degree either side deviates more.
        assert!(prism_deviation(n, apex, theta - 1.0).unwrap() > got);
        assert!(prism_deviation(n, apex, theta + 1.0).unwrap() > got);
        by_wavelength.push((lambda, got));
    }
    assert_eq!(by_wavelength.len(), 5);
    by_wavelength.sort_by(|a, b| a.0.total_cmp(&b.0));
    // Red is deviated least: deviation falls as wavelength rises.
    assert!(by_wavelength.windows(2).all(|w| w[1].1 < w[0].1));
}

#[test]
fn a_diamond_prism_under_48_degrees_transmits_and_at_60_reflects_totally() {
    let (h, rows) = oracle("oracle_prism_min_deviation.csv");
    let diamond = &preset("diamond").unwrap().model;
    for r in rows.iter().filter(|r| r[0] == "Diamond (Peter 1923)") {
        let lambda: f64 = r[col(&h, "wavelength_nm")].parse().unwrap();
        let apex: f32 = r[col(&h, "apex_deg")].parse().unwrap();
        let n = diamond.n(lambda) as f32;
        let want = &r[col(&h, "delta_min_deg")];
        if want == "none" {
            for inc in [10.0, 30.0, 50.0, 70.0, 89.0] {
                assert!(
                    prism_deviation(n, apex, inc).is_none(),
                    "TIR at the exit face of a {apex}° diamond prism ({lambda} nm, {inc}°)"
                );
            }
        } else {
            let theta: f32 = r[col(&h, "theta_in_at_min_deg")].parse().unwrap();
            let got = prism_deviation(n, apex, theta).unwrap();
            close(got as f64, want.parse().unwrap(), 0.01, "diamond deviation");
        }
    }
}

/// The lane Fresnel reflectance the bundles use gives each lane the scalar function's bits,
/// at 4 and 16 lanes, across incidence (including grazing and past the clamp) and relative
/// indices both sides of 1 (including total internal reflection).
#[test]
fn lane_fresnel_is_the_scalar_one_bit_for_bit() {
    use gemfire::wide::F;
    for i in 0..2000 {
        let cos = -0.1 + 1.2 * i as f32 / 1999.0;
        let etas = [0.4, 0.7 + cos * 0.01, 1.0 / 2.42, 2.42];
        let four = fresnel_dielectric_w(F::<4>::splat(cos), F::from_array(etas)).to_array();
        let sixteen =
            fresnel_dielectric_w(F::<16>::splat(cos), F::from_fn(|q| etas[q % 4])).to_array();
        for (k, eta) in etas.into_iter().enumerate() {
            let one = fresnel_dielectric(cos, eta).to_bits();
            assert_eq!(four[k].to_bits(), one, "cos {cos}, eta {eta}");
            assert_eq!(sixteen[k + 12].to_bits(), one, "cos {cos}, eta {eta}");
        }
    }
}
