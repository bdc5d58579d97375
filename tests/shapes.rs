//! Gem and emitter meshes are closed, outward-facing and have the facets they should.

use std::collections::HashMap;

use gemfire::shapes::{
    emitter_mesh, gem_mesh, Brilliant, EmitterShape, Mesh, Shape, BRILLIANT_GIRDLE_FACET_BASE,
};

/// Every directed edge appears once and its reverse once: the mesh is closed and
/// consistently oriented.
fn assert_closed(m: &Mesh, what: &str) {
    let mut edges: HashMap<(u32, u32), i32> = HashMap::new();
    for t in &m.triangles {
        for k in 0..3 {
            *edges.entry((t[k], t[(k + 1) % 3])).or_default() += 1;
        }
    }
    for (&(a, b), &c) in &edges {
        assert_eq!(c, 1, "{what}: edge {a}-{b} used {c} times");
        assert_eq!(
            edges.get(&(b, a)),
            Some(&1),
            "{what}: edge {a}-{b} has no twin"
        );
    }
    assert!(m.volume() > 0.0, "{what}: faces point inward");
}

#[test]
fn polyhedra_are_closed_outward_and_have_their_volumes() {
    let cases: Vec<(Shape, usize, f32)> = vec![
        (Shape::Cube { size: 2.0 }, 6, 8.0),
        (
            Shape::Slab {
                width: 1.0,
                height: 2.0,
                depth: 0.5,
            },
            6,
            1.0,
        ),
        // Regular octahedron with vertex distance r: volume 4r³/3.
        (Shape::Octahedron { radius: 1.0 }, 8, 4.0 / 3.0),
        // Prism: base width 2h·tan(A/2), triangle area · length.
        (
            Shape::Prism {
                apex_deg: 60.0,
                height: 1.0,
                length: 2.0,
            },
            5,
            (30f32.to_radians().tan()) * 2.0,
        ),
        // Hexagonal pyramid: (3√3/2 r²) h / 3.
        (
            Shape::HexPyramid {
                radius: 1.0,
                height: 1.5,
            },
            7,
            3f32.sqrt() * 3.0 / 2.0 * 1.5 / 3.0,
        ),
    ];
    for (shape, facets, volume) in cases {
        let m = gem_mesh(&shape).unwrap();
        assert_closed(&m, &format!("{shape:?}"));
        assert_eq!(m.facet_count(), facets, "{shape:?}");
        assert!(
            (m.volume() - volume).abs() < 1e-4 * volume.max(1.0),
            "{shape:?}: volume {} vs {volume}",
            m.volume()
        );
    }
}

#[test]
fn the_round_brilliant_has_57_facets_and_a_girdle() {
    let b = Brilliant::default();
    let m = gem_mesh(&Shape::Brilliant(b.clone())).unwrap();
    assert_closed(&m, "brilliant");
    let mut facets = m.facets.clone();
    facets.sort_unstable();
    facets.dedup();
    let crown_pavilion = facets
        .iter()
        .filter(|&&f| f < BRILLIANT_GIRDLE_FACET_BASE)
        .count();
    assert_eq!(
        crown_pavilion, 57,
        "table, 8 stars, 8 bezels, 16 upper girdles, 8 pavilion mains, 16 lower girdles"
    );
    assert_eq!(facets.len() - crown_pavilion, b.girdle_facets as usize);
    // Diameter 1; table about 56 % of it; total depth near the classic 60 %.
    let (lo, hi) = m
        .positions
        .iter()
        .fold((f32::MAX, f32::MIN), |(lo, hi), p| {
            (lo.min(p.y), hi.max(p.y))
        });
    let depth = hi - lo;
    assert!((0.55..0.66).contains(&depth), "total depth {depth}");
    let width = m.positions.iter().map(|p| p.x.abs()).fold(0.0, f32::max) * 2.0;
    assert!((width - 1.0).abs() < 0.02, "diameter {width}");
    // Other proportions still give closed stones.
    let steep = Brilliant {
        crown_deg: 40.0,
        pavilion_deg: 42.0,
        table: 0.6,
        ..Brilliant::default()
    };
    assert_closed(
        &gem_mesh(&Shape::Brilliant(steep)).unwrap(),
        "steep brilliant",
    );
}

#[test]
fn bad_shape_parameters_are_errors() {
    assert!(gem_mesh(&Shape::Cube { size: 0.0 }).is_err());
    assert!(gem_mesh(&Shape::Prism {
        apex_deg: 190.0,
        height: 1.0,
        length: 1.0
    })
    .is_err());
    let bad = Brilliant {
        crown_deg: f32::NAN,
        ..Brilliant::default()
    };
    let e = gem_mesh(&Shape::Brilliant(bad)).unwrap_err().to_string();
    assert!(e.contains("crown_deg"), "{e}");
}

#[test]
fn emitters_face_their_emission_direction() {
    let rect = emitter_mesh(&EmitterShape::Rect {
        width: 2.0,
        height: 1.0,
    })
    .unwrap();
    assert!((rect.area() - 2.0).abs() < 1e-6);
    for i in 0..rect.triangles.len() {
        let [a, b, c] = rect.corners(i);
        assert!((b - a).cross(c - a).z < 0.0, "rect emits toward −z");
    }
    let disk = emitter_mesh(&EmitterShape::Disk { radius: 1.0 }).unwrap();
    assert!((disk.area() - std::f32::consts::PI).abs() < 0.01 * std::f32::consts::PI);
    let sphere = emitter_mesh(&EmitterShape::Sphere { radius: 1.0 }).unwrap();
    assert_closed(&sphere, "sphere");
    assert!((sphere.area() - 4.0 * std::f32::consts::PI).abs() < 0.03 * 4.0 * std::f32::consts::PI);
}
