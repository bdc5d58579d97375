//! Overlapping objects are reported (media do not nest), touching ones are not.

use crate::util;

/// A sequence with gems `a` and `b` at the given shapes and translations.
fn two(a: &str, ta: (f32, f32, f32), b: &str, tb: (f32, f32, f32), rb: (f32, f32, f32)) -> String {
    format!(
        r#"(name: "o", output: (resolution: (8, 6)),
        camera: (position: (0.0, 1.0, 4.0), target: (0.0, 0.0, 0.0)),
        gems: [(name: "a", shape: {a}, material: Dielectric(index: Preset("diamond")),
                transform: (translation: {ta:?})),
               (name: "b", shape: {b}, material: Diffuse(albedo: Constant(0.5)),
                transform: (translation: {tb:?}, rotation_deg: {rb:?}))])"#
    )
}

fn overlapping(ron: &str) -> Vec<(String, String)> {
    gemfire::scene::overlap::overlapping(&util::scene(ron).world)
}

#[test]
fn interpenetrating_solids_are_found_and_touching_ones_are_not() {
    let ab = vec![("a".to_string(), "b".to_string())];
    let cube2 = "Cube(size: 2.0)";
    let flat = (0.0, 0.0, 0.0);
    // The same stone twice.
    assert_eq!(
        overlapping(&two("Brilliant()", flat, "Brilliant()", flat, flat)),
        ab
    );
    // A stone resting on a table: the table's top at the culet touches, a hundredth of the
    // stone higher cuts into it, a hundredth lower is clear.
    let m =
        gemfire::shapes::gem_mesh(&gemfire::shapes::Shape::Brilliant(Default::default())).unwrap();
    let culet = m.positions.iter().map(|p| p.y).fold(f32::MAX, f32::min);
    for (lift, want) in [(0.0, vec![]), (0.01, ab.clone()), (-0.01, vec![])] {
        let table = (0.0, culet - 0.05 + lift, 0.0);
        let ron = two(
            "Brilliant()",
            flat,
            "Slab(width: 3.0, height: 0.1, depth: 3.0)",
            table,
            flat,
        );
        assert_eq!(overlapping(&ron), want, "table lifted by {lift}");
    }
    // Two bars crossing like a plus sign: no corner of either is inside the other, only
    // their edges pass through each other's faces.
    let bar = "Slab(width: 4.0, height: 0.5, depth: 0.5)";
    assert_eq!(
        overlapping(&two(bar, flat, bar, flat, (0.0, 90.0, 0.0))),
        ab
    );
    // Two cubes turned 45° about z and about y, their edges pointing at each other at right
    // angles: only the cross product of the two edges (the x axis) separates them, no face
    // normal does.
    let edge_to_edge = |gap: f32| {
        format!(
            r#"(name: "o", output: (resolution: (8, 6)),
            camera: (position: (0.0, 1.0, 4.0), target: (0.0, 0.0, 0.0)),
            gems: [(name: "a", shape: {cube2}, material: Dielectric(index: Preset("diamond")),
                    transform: (rotation_deg: (0.0, 0.0, 45.0))),
                   (name: "b", shape: {cube2}, material: Diffuse(albedo: Constant(0.5)),
                    transform: (translation: ({}, 0.0, 0.0), rotation_deg: (0.0, 45.0, 0.0)))])"#,
            2.0 * 2f32.sqrt() + gap
        )
    };
    assert_eq!(overlapping(&edge_to_edge(0.01)), vec![]);
    assert_eq!(overlapping(&edge_to_edge(-0.05)), ab);
    // Cubes with every face parallel, one moved half its size up: no edge of either passes
    // through the other's inside, yet they share a slab of half the volume.
    assert_eq!(
        overlapping(&two(cube2, flat, cube2, (0.0, 1.0, 0.0), flat)),
        ab
    );
    assert_eq!(
        overlapping(&two(cube2, flat, cube2, (0.0, 2.0, 0.0), flat)),
        vec![]
    );
    // Apart by a little.
    assert_eq!(
        overlapping(&two(bar, flat, bar, (0.0, 0.51, 0.0), flat)),
        vec![]
    );
    // A cube turned 45° about y whose vertical edge reaches 0.1 into the other cube's face,
    // and the same edge stopping 0.01 short of it.
    let cube = "Cube(size: 2.0)";
    let reach = 1.0 + 2f32.sqrt();
    let turned = (0.0, 45.0, 0.0);
    assert_eq!(
        overlapping(&two(cube, flat, cube, (reach - 0.1, 0.0, 0.0), turned)),
        ab
    );
    assert_eq!(
        overlapping(&two(cube, flat, cube, (reach + 0.01, 0.0, 0.0), turned)),
        vec![]
    );
}

#[test]
fn a_render_warns_once_naming_the_pair_and_the_frame() {
    let dir = util::tempdir();
    let seq = dir.path().join("o.ron");
    // b slides into a from frame 1 on.
    let ron = r#"(name: "o", frames: 3, output: (resolution: (8, 6)),
        camera: (position: (0.0, 1.0, 4.0), target: (0.0, 0.0, 0.0)),
        gems: [(name: "a", shape: Cube(size: 1.0), material: Dielectric(index: Preset("diamond"))),
               (name: "b", shape: Cube(size: 1.0), material: Dielectric(index: Preset("quartz")),
                animation: [Keyframes(keys: [(frame: 0.0, translation: (1.5, 0.0, 0.0)),
                                             (frame: 2.0, translation: (0.5, 0.0, 0.0))])])])"#;
    std::fs::write(&seq, ron).unwrap();
    let out = dir.path().join("out");
    let r = util::gemfire(&[
        "render",
        seq.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(r.status.success(), "{err}");
    let warnings: Vec<&str> = err.lines().filter(|l| l.contains("overlap")).collect();
    assert_eq!(warnings.len(), 1, "{err}");
    assert!(
        warnings[0].contains(r#""a" and "b" overlap in frame 2"#),
        "{err}"
    );
    // `check` poses every frame and says the same before anything is rendered.
    let r = util::gemfire(&["check", seq.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(r.status.success(), "{err}");
    assert!(err.contains(r#""a" and "b" overlap in frame 2"#), "{err}");
}

#[test]
fn check_scans_every_frame_of_a_short_sequence_and_spreads_a_long_ones() {
    use gemfire::scene::overlap::{frames_to_scan, MAX_SCANNED_FRAMES};
    assert_eq!(frames_to_scan(3).collect::<Vec<_>>(), [0, 1, 2]);
    let long: Vec<u32> = frames_to_scan(1_000_000).collect();
    assert_eq!(long.len(), MAX_SCANNED_FRAMES as usize);
    assert_eq!((long[0], *long.last().unwrap()), (0, 999_999));
    assert!(long.windows(2).all(|w| w[0] < w[1]));
}
