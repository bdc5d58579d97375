//! GemCAD `.asc` designs: the parser, the exact half-space build, its scaling, and its
//! errors. The test designs in `tests/data/asc/` were written for these tests (the brilliant
//! by computing the facet distances of `Brilliant()`'s defaults), not taken from any
//! published design.

use std::path::PathBuf;

use gemfire::shapes::asc;
use gemfire::shapes::MeshFileError;
use gemfire::shapes::{gem_mesh, Brilliant, Mesh, Shape};

fn design(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/asc")
        .join(name)
}

fn parse(text: &str) -> Result<asc::Stone, MeshFileError> {
    asc::parse(text, "t.asc").and_then(|d| asc::build(&d, "t.asc"))
}

/// Every plane of `a` has a plane of `b` within `tol` (normal components and distance).
fn planes_match(a: &Mesh, b: &Mesh, tol: f32) -> Result<(), String> {
    for (n, d) in &a.planes {
        let best = b
            .planes
            .iter()
            .map(|(m, e)| (*n - *m).abs().max_element().max((d - e).abs()))
            .fold(f32::INFINITY, f32::min);
        if best > tol {
            return Err(format!("plane {n} · x = {d}: nearest differs by {best}"));
        }
    }
    Ok(())
}

#[test]
fn a_hand_written_brilliant_equals_the_built_in_one() {
    let stone = asc::load(&design("brilliant.asc")).unwrap();
    assert!(stone.warnings.is_empty(), "{:?}", stone.warnings);
    let built = gem_mesh(&Shape::Brilliant(Brilliant::default())).unwrap();
    assert_eq!(stone.mesh.planes.len(), built.planes.len());
    planes_match(&stone.mesh, &built, 1e-6).unwrap();
    planes_match(&built, &stone.mesh, 1e-6).unwrap();
    let (va, vb) = (stone.mesh.volume(), built.volume());
    assert!((va - vb).abs() <= 1e-6, "volume {va} vs {vb}");
    assert_eq!(stone.mesh.facet_count(), built.facet_count());
}

#[test]
fn a_cube_and_an_octahedron_have_their_exact_volumes() {
    let cube = asc::load(&design("cube.asc")).unwrap();
    assert!(
        (cube.mesh.volume() - 1.0).abs() < 1e-6,
        "{}",
        cube.mesh.volume()
    );
    assert_eq!(cube.mesh.facet_count(), 6);
    let octa = asc::load(&design("octahedron.asc")).unwrap();
    // No girdle facets: scaled so the vertices on the girdle plane are 0.5 from the axis.
    let v = octa.mesh.volume() as f64;
    assert!((v - 1.0 / 6.0).abs() < 1e-6, "{v}");
    assert_eq!(octa.mesh.facet_count(), 8);
}

#[test]
fn minus_zero_is_a_pavilion_culet() {
    let text = "GemCad 5.0\ng 96 0\na 90 1 0 24 48 72\na 0 1 0\na -0 0.5 0\n";
    let s = parse(text).unwrap();
    let lowest = s
        .mesh
        .positions
        .iter()
        .map(|p| p.y)
        .fold(f32::INFINITY, f32::min);
    // Girdle radius 1 → 0.5, so the culet facet at 0.5 lands at −0.25.
    assert!((lowest + 0.25).abs() < 1e-6, "{lowest}");
}

#[test]
fn windows_1252_crlf_and_ctrl_z_are_read() {
    let mut bytes = b"GemCad 5.0\r\ng 64 0\r\nH Caf\xe9 \x96 a heading\r\n".to_vec();
    bytes.extend_from_slice(
        b"a 90 1 0 16 32 48\r\na 45 1 8 24 40 56\r\na -45 1 8 24 40 56\r\n\x1a\x1a",
    );
    let d = asc::parse(&asc::decode(&bytes), "t.asc").unwrap();
    assert_eq!(d.headings, vec!["Café – a heading".to_string()]);
    assert_eq!(d.teeth, 64);
    asc::build(&d, "t.asc").unwrap();
}

#[test]
fn malformed_designs_name_the_line_and_why() {
    let cases = [
        (
            "GemCad 5.0\ng 96 0\nq 1 2\n",
            "t.asc:3: unknown record \"q\"",
        ),
        (
            "GemCad 5.0\ng 96 0\na 45 1 3 97\n",
            "t.asc:3: index 97 outside the 96-tooth gear",
        ),
        (
            "GemCad 5.0\ng 96 0\na 45 1 0 24 48 72\n",
            "the facets do not close a solid",
        ),
        ("Hello\n", "t.asc:1: not a GemCAD design"),
        ("", "not a GemCAD design"),
        ("GemCad 5.0\ng 96 0\n", "no facets"),
        (
            "GemCad 5.0\na 45 x 3\n",
            "t.asc:2: distance \"x\" is not a number",
        ),
        ("GemCad 5.0\na 95 1 3\n", "t.asc:2: angle 95 is beyond ±90°"),
        (
            "GemCad 5.0\na 45 -1 3\n",
            "t.asc:2: distance -1 must be greater than 0",
        ),
        (
            "GemCad 5.0\na 45 1 n\n",
            "t.asc:2: the label `n` needs a name",
        ),
        ("GemCad 5.0\ng 0 0\n", "t.asc:2: gear teeth 0"),
        ("GemCad 5.0\na 45 1\n", "t.asc:2: the tier has no index"),
        ("GemCad 5.0\n12 13\n", "t.asc:2: unknown record"),
    ];
    for (text, want) in cases {
        let e = parse(text)
            .err()
            .unwrap_or_else(|| panic!("{text:?} accepted"));
        assert!(
            e.to_string().contains(want),
            "{text:?}: {e} (want {want:?})"
        );
    }
}

#[test]
fn a_tier_cut_away_entirely_is_a_warning_naming_it() {
    // A crown tier far outside the others cuts nothing.
    let text = "GemCad 5.0\ng 96 0\na 90 1 0 24 48 72\na 0 1 0\na -0 1 0\na 45 50 12 36 n Far\n";
    let s = parse(text).unwrap();
    assert_eq!(s.warnings.len(), 1, "{:?}", s.warnings);
    assert!(
        s.warnings[0].contains("t.asc:6")
            && s.warnings[0].contains("\"Far\"")
            && s.warnings[0].contains("cut away entirely"),
        "{}",
        s.warnings[0]
    );
}

#[test]
fn no_byte_sequence_makes_the_reader_panic() {
    let seed = std::fs::read(design("brilliant.asc")).unwrap();
    let mut state = 0x9e3779b97f4a7c15u64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    for round in 0..3000 {
        let mut bytes = if round % 3 == 0 {
            let len = (next() % 200) as usize;
            let mut b = b"GemCad 5.0\n".to_vec();
            b.extend((0..len).map(|_| {
                // Mostly the format's own characters, so the parser gets deep.
                b"a g y n G 0123456789.-\n \x1a\xff"[(next() % 24) as usize]
            }));
            b
        } else {
            let mut b = seed.clone();
            for _ in 0..(1 + next() % 8) {
                let i = (next() as usize) % b.len();
                b[i] = (next() & 0xff) as u8;
            }
            b
        };
        if round % 5 == 0 {
            bytes.truncate((next() as usize) % (bytes.len() + 1));
        }
        let text = asc::decode(&bytes);
        if let Ok(d) = asc::parse(&text, "fuzz.asc") {
            let _ = asc::build(&d, "fuzz.asc");
        }
    }
}

#[test]
fn asc_designs_in_a_sequence() {
    let dir = crate::util::tempdir();
    std::fs::copy(design("brilliant.asc"), dir.path().join("b.asc")).unwrap();
    std::fs::write(
        dir.path().join("bad.asc"),
        "GemCad 5.0\ng 96 0\na 45 1 3 97\n",
    )
    .unwrap();
    let seq = |path: &str| {
        format!(
            "(name: \"a\", output: (resolution: (16, 16)), tracer: (spp: 1), \
             camera: (position: (0.0, 3.0, 0.5)), \
             lights: [(shape: Disk(radius: 2.0), emission: (spectrum: D65, strength: Radiance(1.0)), \
             transform: (translation: (0.0, 4.0, 0.0)), target: (0.0, 0.0, 0.0))], \
             gems: [(shape: Asc(path: {path:?}), material: Dielectric(index: Preset(\"diamond\")))])"
        )
    };
    std::fs::write(dir.path().join("ok.ron"), seq("b.asc")).unwrap();
    std::fs::write(dir.path().join("bad.ron"), seq("bad.asc")).unwrap();
    let run = |f: &str| {
        std::process::Command::new(env!("CARGO_BIN_EXE_gemfire"))
            .args(["check", f])
            .current_dir(dir.path())
            .output()
            .unwrap()
    };
    let ok = run("ok.ron");
    assert!(
        ok.status.success(),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );
    let bad = run("bad.ron");
    let err = String::from_utf8_lossy(&bad.stderr);
    assert_eq!(bad.status.code(), Some(2));
    assert!(
        err.contains("gems[0].shape.path")
            && err.contains("bad.asc:3: index 97 outside the 96-tooth gear"),
        "{err}"
    );
    // The stone renders: its hull planes are kept, so rays inside find their exits.
    let spec = gemfire::scene::sequence::load(&dir.path().join("ok.ron")).unwrap();
    let mut scene = gemfire::scene::resolve::resolve(spec, "ok.ron", dir.path()).unwrap();
    let (film, rec) =
        gemfire::render::render_one(&mut scene, 0, gemfire::render::Hooks::none()).unwrap();
    assert!(rec.counters.splits > 0);
    assert!(film.rgba.iter().any(|p| p[0] > 0.0));
}
