//! Extraction: the posed ECS world flattened into the frame scene the tracer reads
//! (bevy's render-world extraction, pbrt-v4's scene → aggregate step).

use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Duration;

use glam::Vec3;
use hecs::World;
use obvhs::bvh2::builder::build_bvh2_from_tris;
use obvhs::bvh2::Bvh2;
use obvhs::rt_triangle::RtTriangle;
use obvhs::triangle::Triangle;
use obvhs::BvhBuildParams;

use crate::scene::components::{Camera, Gem, Light, Material, SpawnOrder, Transform};
use crate::scene::resolve::Scene;
use crate::scene::sequence::Strength;
use crate::spectral::spectrum::{Smooth, Spectrum};
use crate::trace::accel::{
    bounding_sphere, fans_of, outside_of, surface_spheres, Outside, Without, MAX_WITHOUT,
    MAX_WITHOUT_TRIANGLES,
};
use crate::trace::frame_scene::{CameraFrame, Cone, Emission, Emitter, FrameScene, Prim, Surface};
use crate::trace::hull::Hull;

/// BVH build settings. A gem is a few hundred triangles, so the build costs tens of
/// microseconds and the BVH is rebuilt every frame. On the brilliant a BVH2 with up to 3
/// triangles per leaf traced closest hits 17 % faster than obvhs's CWBVH (152 vs 184 ns per
/// ray, BENCHMARKS.md), so the flat frame scene uses the BVH2.
pub(crate) fn bvh_params() -> BvhBuildParams {
    BvhBuildParams {
        max_prims_per_leaf: 3,
        ..BvhBuildParams::medium_build()
    }
}

/// The posed entities with component `T`, in the order of the sequence file whatever the
/// ECS storage order.
pub(crate) fn in_spawn_order<T: hecs::Component + Clone>(world: &World) -> Vec<(Transform, T)> {
    let mut v: Vec<(SpawnOrder, Transform, T)> = world
        .query::<(&SpawnOrder, &Transform, &T)>()
        .iter()
        .map(|(o, t, c)| (*o, *t, c.clone()))
        .collect();
    v.sort_by_key(|e| e.0);
    v.into_iter().map(|(_, t, c)| (t, c)).collect()
}

impl Scene {
    /// The flat frame scene of `frame`: the world posed for it ([`Scene::pose`]), then
    /// extracted with the output's aspect ratio and the scene's environment; `None` if
    /// `stop` is raised first. The one way from a sequence to what the tracer reads.
    pub fn frame_scene(&mut self, frame: u32, stop: &AtomicUsize) -> Option<FrameScene> {
        self.pose(frame);
        let (w, h) = self.spec.output.resolution;
        let fs = extract_cancellable(&self.world, &self.background, w as f32 / h as f32, stop)?;
        Some(fs.with_environment(self.environment.clone()))
    }
}

/// Builds the frame scene from the posed world.
pub fn extract(world: &World, background: &Spectrum, aspect: f32) -> FrameScene {
    extract_cancellable(world, background, aspect, &crate::cancel::NEVER)
        .expect("a flag that is never raised does not cancel")
}

/// [`extract`], abandoned (`None`) once `stop` is non-zero: polled between lights and
/// between gems, so tens of thousands of them do not delay a signal. The BVH build of one
/// huge mesh cannot be polled (obvhs has no hook), nor can a single mesh's transform; those
/// are bounded by the mesh size the validation allows.
pub fn extract_cancellable(
    world: &World,
    background: &Spectrum,
    aspect: f32,
    stop: &AtomicUsize,
) -> Option<FrameScene> {
    let cancelled = || stop.load(Ordering::Relaxed) != 0;
    let lights_in: Vec<(Transform, Light)> = in_spawn_order(world);
    let lines = line_table(background, &lights_in);
    let mut geo = Geometry::default();
    let mut lights = Vec::new();
    let mut has_smooth_emission = !background.smooth.is_zero();
    for (t, l) in &lights_in {
        if cancelled() {
            return None;
        }
        let e = geo.light(t, l, lights.len() as u32, &lines);
        has_smooth_emission |= !e.emission.smooth.is_zero();
        lights.push(e);
    }
    let mut specular_bounds = Vec::new();
    for (t, g) in &in_spawn_order::<Gem>(world) {
        if cancelled() {
            return None;
        }
        specular_bounds.extend(geo.gem(t, g));
    }
    if cancelled() {
        return None;
    }
    let start = std::time::Instant::now();
    let accel = acceleration(&geo);
    let bvh_seconds = start.elapsed().as_secs_f64();
    Some(FrameScene {
        bvh: accel.bvh,
        tris: accel.tris,
        prims: accel.prims,
        surfaces: geo.surfaces,
        lights,
        background: Emission::new(background, &lines),
        environment: None,
        lines,
        has_smooth_emission,
        camera: camera(world, aspect),
        specular_bounds,
        bvh_seconds,
        without: accel.without,
        outside: accel.outside,
    })
}

/// The distinct line wavelengths of the background and the lights, in a fixed order
/// (sorted, deduplicated): the lines every split sends a line ray on.
fn line_table(background: &Spectrum, lights: &[(Transform, Light)]) -> Vec<f32> {
    let mut lines: Vec<f32> = background.spikes().iter().map(|s| s.lambda).collect();
    for (_, l) in lights {
        lines.extend(l.spectrum.spikes().iter().map(|s| s.lambda));
    }
    lines.sort_by(f32::total_cmp);
    lines.dedup();
    lines
}

/// The frame's triangles (in file order, before the BVH orders them), their normals and
/// surfaces, and the surfaces' table, as the lights and the gems are added.
#[derive(Default)]
struct Geometry {
    tris: Vec<Triangle>,
    prims: Vec<Prim>,
    surfaces: Vec<Surface>,
}

impl Geometry {
    /// Adds mesh `m` under transform `t` as surface `surface`, skipping degenerate
    /// triangles; returns the world-space triangles added.
    fn mesh(&mut self, t: &Transform, m: &crate::shapes::Mesh, surface: u32) -> Vec<[Vec3; 3]> {
        let mat = t.matrix();
        let mut out = Vec::with_capacity(m.triangles.len());
        for i in 0..m.triangles.len() {
            let [a, b, c] = m.corners(i).map(|p| mat.transform_point3(p));
            let n = (b - a).cross(c - a);
            if n.length_squared() == 0.0 {
                continue;
            }
            self.tris.push(Triangle {
                v0: a.into(),
                v1: b.into(),
                v2: c.into(),
            });
            self.prims.push(Prim {
                normal: n.normalize(),
                surface,
            });
            out.push([a, b, c]);
        }
        out
    }

    /// Light `l` (the `index`-th) as a surface and an emitter for light sampling: its
    /// triangles' area CDF, its cone, and its radiance from its strength.
    fn light(&mut self, t: &Transform, l: &Light, index: u32, lines: &[f32]) -> Emitter {
        let surface = self.surfaces.len() as u32;
        self.surfaces.push(Surface::Emitter { light: index });
        let wt = self.mesh(t, &l.mesh, surface);
        let areas: Vec<f32> = wt
            .iter()
            .map(|[a, b, c]| 0.5 * (*b - *a).cross(*c - *a).length())
            .collect();
        let area: f32 = areas.iter().sum();
        let mut acc = 0.0;
        let cdf = areas
            .iter()
            .map(|a| {
                acc += a / area;
                acc
            })
            .collect();
        let cone = Cone::of(l.cone_deg);
        let radiance = match (l.strength, cone) {
            (Strength::Radiance(r), _) => r,
            (Strength::Power(p), Cone::Lambert) => p / (std::f32::consts::PI * area),
            // A beam's emission is its irradiance across the beam.
            (Strength::Power(p), Cone::Collimated) => p / area,
            (Strength::Power(p), c) => p / (c.projected_solid_angle() * area),
        };
        let spectrum = l.spectrum.scale(radiance);
        Emitter {
            emission: Emission::new(&spectrum, lines),
            normals: wt
                .iter()
                .map(|[a, b, c]| (*b - *a).cross(*c - *a).normalize())
                .collect(),
            tris: wt,
            cdf,
            area,
            cone,
            axis: (t.rotation * Vec3::NEG_Z).normalize(),
        }
    }

    /// Gem `g` as a surface (a dielectric with its hull when convex, a mirror, a diffuse
    /// surface); returns its bounding sphere if it is specular (the photons' targets).
    fn gem(&mut self, t: &Transform, g: &Gem) -> Option<(Vec3, f32)> {
        let surface = self.surfaces.len() as u32;
        self.surfaces.push(match &g.material {
            Material::Dielectric(d) => Surface::Dielectric {
                hull: (!g.mesh.planes.is_empty())
                    .then(|| Box::new(Hull::new(&g.mesh.planes, &g.mesh.positions, t))),
                disperses: d.model.disperses(),
                n_const: d.model.n(587.6) as f32,
                n_grid: Box::new(Smooth::from_fn(|l| d.model.n(l as f64) as f32)),
                absorption: d.absorption.map(Box::new),
                model: d.model.clone(),
            },
            Material::Mirror { reflectance } => Surface::Mirror {
                reflectance: Box::new(*reflectance),
            },
            Material::Diffuse { albedo } => Surface::Diffuse {
                albedo: Box::new(*albedo),
            },
        });
        let wt = self.mesh(t, &g.mesh, surface);
        if matches!(g.material, Material::Diffuse { .. }) || wt.is_empty() {
            return None;
        }
        let (c, r) = bounding_sphere(wt.iter().flatten().copied());
        Some((c, r * (1.0 + 1e-4) + 1e-6))
    }
}

/// What finds closest hits: the BVH over every triangle (and the triangles and prims in its
/// order), per convex dielectric the scene without it, and the one convex stone's entry.
struct Acceleration {
    bvh: Option<Bvh2>,
    tris: Vec<RtTriangle>,
    prims: Vec<Prim>,
    without: Vec<Option<Without>>,
    outside: Option<Outside>,
}

/// The acceleration structures of `geo` (see [`Acceleration`]).
fn acceleration(geo: &Geometry) -> Acceleration {
    let (tris, prims_in, surfaces) = (&geo.tris, &geo.prims, &geo.surfaces);
    let (bvh, rt, prims) = if tris.is_empty() {
        (None, Vec::new(), Vec::new())
    } else {
        let bvh = build_bvh2_from_tris(tris, bvh_params(), &mut Duration::default());
        let rt: Vec<RtTriangle> = bvh
            .primitive_indices
            .iter()
            .map(|&i| RtTriangle::from(&tris[i as usize]))
            .collect();
        let p: Vec<Prim> = bvh
            .primitive_indices
            .iter()
            .map(|&i| prims_in[i as usize])
            .collect();
        (Some(bvh), rt, p)
    };
    let convex: Vec<u32> = (0..surfaces.len() as u32)
        .filter(|&i| {
            matches!(
                &surfaces[i as usize],
                Surface::Dielectric { hull: Some(_), .. }
            )
        })
        .collect();
    let mut without: Vec<Option<Without>> = (0..surfaces.len()).map(|_| None).collect();
    if convex.len() <= MAX_WITHOUT && tris.len() <= MAX_WITHOUT_TRIANGLES {
        // The largest coordinate of the scene (for the fans' rounding, to which a ray's
        // origin adds its own).
        let extent = tris
            .iter()
            .flat_map(|t| [t.v0, t.v1, t.v2])
            .fold(0.0f32, |m, v| m.max(v.abs().max_element()));
        for &x in &convex {
            without[x as usize] = without_of(x, geo, extent);
        }
    }
    let outside = match convex[..] {
        [x] if without[x as usize].is_some() => {
            let (stone, ids): (Vec<Triangle>, Vec<u32>) = tris
                .iter()
                .zip(prims_in)
                .filter(|(_, p)| p.surface == x)
                .map(|(t, p)| (*t, p.surface))
                .unzip();
            outside_of(x, surfaces, (&rt, &prims), surface_spheres(&stone, &ids))
        }
        _ => None,
    };
    Acceleration {
        bvh,
        tris: rt,
        prims,
        without,
        outside,
    }
}

/// The scene of `geo` without convex object `x`, in its own BVH; `None` if nothing else is
/// left. `extent` is the scene's largest coordinate.
fn without_of(x: u32, geo: &Geometry, extent: f32) -> Option<Without> {
    let (tris, prims_in, surfaces) = (&geo.tris, &geo.prims, &geo.surfaces);
    let keep: Vec<usize> = (0..tris.len())
        .filter(|&i| prims_in[i].surface != x)
        .collect();
    if keep.is_empty() {
        return None;
    }
    let sub: Vec<Triangle> = keep.iter().map(|&i| tris[i]).collect();
    let b = build_bvh2_from_tris(&sub, bvh_params(), &mut Duration::default());
    let emitters_only = keep.iter().all(|&i| {
        matches!(
            surfaces[prims_in[i].surface as usize],
            Surface::Emitter { .. }
        )
    });
    let surface: Vec<u32> = keep.iter().map(|&i| prims_in[i].surface).collect();
    let in_order: Vec<Triangle> = b
        .primitive_indices
        .iter()
        .map(|&i| sub[i as usize])
        .collect();
    let prims: Vec<Prim> = b
        .primitive_indices
        .iter()
        .map(|&i| prims_in[keep[i as usize]])
        .collect();
    Some(Without {
        fans: fans_of(&in_order, &prims, extent),
        emitters_only,
        bounds: b.nodes[0].aabb,
        spheres: surface_spheres(&sub, &surface),
        tris: in_order.iter().map(RtTriangle::from).collect(),
        prims,
        bvh: b,
    })
}

/// The camera of the posed world as the tracer uses it, for an image of `aspect`.
fn camera(world: &World, aspect: f32) -> CameraFrame {
    let cam = world
        .query::<&Camera>()
        .iter()
        .next()
        .copied()
        .expect("a resolved world has a camera");
    let forward = (cam.target - cam.position).normalize();
    let right = forward.cross(cam.up).normalize();
    let up = right.cross(forward);
    CameraFrame {
        origin: cam.position,
        forward,
        right,
        up,
        tan_half: (cam.fov_deg.to_radians() / 2.0).tan(),
        aspect,
        aperture: cam.aperture,
        focus: cam
            .focus_distance
            .unwrap_or(cam.position.distance(cam.target)),
    }
}
