//! The paper-figure measures on synthetic frames whose answers are known: a stepped ramp
//! has a high plateau share and a smooth one none; an analytic highlight has the area the
//! measure reports and its fringes their widths; peaks land where the lines are.

use gemfire::output::film::Film;
use gemfire::output::measure::{banding, chromaticity_error, coloured_share, highlight, peaks};

fn film(w: u32, h: u32, f: impl Fn(u32, u32) -> [f32; 3]) -> Film {
    let mut film = Film::new(w, h);
    for y in 0..h {
        for x in 0..w {
            let [r, g, b] = f(x, y);
            film.rgba[(y * w + x) as usize] = [r, g, b, 1.0];
        }
    }
    film
}

#[test]
fn a_stepped_ramp_has_a_high_plateau_share_and_a_smooth_one_none() {
    let smooth = film(96, 8, |x, _| [x as f32 / 96.0, 0.5, 0.2]);
    let stepped = film(96, 8, |x, _| [(x / 8 * 8) as f32 / 96.0, 0.5, 0.2]);
    let b = banding(&stepped, &smooth).unwrap();
    assert!(b.plateau_share > 0.8, "{b:?}");
    let b = banding(&smooth, &smooth).unwrap();
    assert_eq!(b.plateau_share, 0.0, "{b:?}");
    assert!(
        banding(&film(4, 4, |_, _| [0.0; 3]), &smooth).is_err(),
        "sizes differ"
    );
}

#[test]
fn the_chromaticity_error_is_zero_for_the_same_frame_and_grows_with_a_shift() {
    let a = film(16, 16, |x, _| [0.5, 0.4 + x as f32 / 100.0, 0.3]);
    let b = film(16, 16, |x, _| [0.6, 0.4 + x as f32 / 100.0, 0.3]);
    assert_eq!(chromaticity_error(&a, &a).unwrap(), 0.0);
    let e = chromaticity_error(&b, &a).unwrap();
    assert!(e > 0.005 && e < 0.1, "{e}");
}

#[test]
fn an_analytic_highlight_has_the_area_the_measure_reports() {
    let (cx, cy, r) = (32.0f32, 30.0f32, 10.0f32);
    let inside = |x: u32, y: u32| {
        let (dx, dy) = (x as f32 + 0.5 - cx, y as f32 + 0.5 - cy);
        dx * dx + dy * dy < r * r
    };
    let f = film(
        64,
        64,
        |x, y| if inside(x, y) { [1.0; 3] } else { [0.0; 3] },
    );
    let exact = (0..64 * 64).filter(|i| inside(i % 64, i / 64)).count();
    let h = highlight(&f, &[0.5]).unwrap();
    assert_eq!(h.areas, vec![(0.5, exact)]);
    let pi_r2 = std::f32::consts::PI * r * r;
    assert!((exact as f32 - pi_r2).abs() < 0.03 * pi_r2);
    assert_eq!(h.fringes, (0, 0), "a white highlight has no fringes");
}

#[test]
fn fringes_at_both_ends_are_measured_with_their_hues() {
    // On row 4: 6 red pixels, 20 white, 7 blue; other rows dark.
    let f = film(48, 9, |x, y| {
        if y != 4 || !(5..38).contains(&x) {
            [0.0; 3]
        } else if x < 11 {
            [1.0, 0.3, 0.2]
        } else if x < 31 {
            [1.0, 1.0, 1.0]
        } else {
            [0.2, 0.4, 1.0]
        }
    });
    let h = highlight(&f, &[0.1]).unwrap();
    assert_eq!(h.row, 4);
    assert_eq!(h.span, (5, 37));
    assert_eq!(h.fringes, (6, 7));
    assert_eq!(h.hues, ('r', 'b'));
}

#[test]
fn coloured_shares_are_per_object() {
    let mut f = film(10, 10, |x, _| {
        if x < 5 {
            [1.0, 1.0, 1.0]
        } else {
            [1.0, 0.1, 0.1]
        }
    });
    for (i, id) in f.id.iter_mut().enumerate() {
        *id = if i % 10 < 5 { 1.0 } else { 2.0 };
    }
    assert_eq!(
        coloured_share(&f, 0.01).unwrap(),
        vec![(1, 50, 0.0), (2, 50, 1.0)]
    );
}

#[test]
fn peaks_land_on_the_lines() {
    let g = |x: f32, c: f32| (-(x - c) * (x - c) / 2.0).exp();
    let f = film(80, 6, |x, _| {
        let v = g(x as f32 + 0.5, 20.0) + 0.5 * g(x as f32 + 0.5, 45.0);
        [v, v, v]
    });
    let p = peaks(&f, true, 2);
    assert_eq!(p.len(), 2);
    assert!(
        (p[0] - 20.0).abs() < 0.25 && (p[1] - 45.0).abs() < 0.25,
        "{p:?}"
    );
}

#[test]
fn the_prism_wall_lines_land_where_snells_law_puts_them() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("sequences/prism-wall.ron");
    let spec = gemfire::scene::sequence::load(&path).unwrap();
    let pw = gemfire::output::measure::prism_wall(&spec, "prism-wall.ron", path.parent().unwrap())
        .unwrap();
    assert_eq!(pw.lines.len(), 2);
    for (nm, got, want) in &pw.lines {
        assert!(
            (got - want).abs() <= 0.02 * pw.width,
            "{nm} nm: {got} vs {want}"
        );
    }
    // A scene that is not laid out as a prism wall is refused, not measured.
    let other =
        gemfire::scene::sequence::parse("(name: \"x\", camera: (position: (0.0, 0.0, 3.0)))", "x")
            .unwrap();
    assert!(gemfire::output::measure::prism_wall(&other, "x", path.parent().unwrap()).is_err());
}
