//! Phase two of reading a sequence: check every value and spawn the world.
//!
//! Each check names the field path of the value it rejects (`tracer.spp`,
//! `lights[1].shape.width`, `gems[0].material.index`), and nothing is spawned or written
//! until the whole file has passed.

use std::path::Path;
use std::sync::Arc;

use glam::{EulerRot, Quat, Vec3};
use hecs::World;

use crate::colour::xyz;
use crate::components::{
    Aim, Camera, CameraRest, Dielectric, Gem, Keyframes, Light, Material, Name, Orbit, RestPose,
    SpawnOrder, Transform, Turntable,
};
use crate::frame_scene::STRATA_NM;
use crate::illuminant;
use crate::obj::load_obj;
use crate::sequence::{
    AnimationSpec, CameraSpec, EmissionSpec, MaterialSpec, SequenceError, SequenceSpec,
    SpectrumSpec, Strength, TransformSpec,
};
use crate::shapes::{emitter_mesh, gem_mesh, Shape};
use crate::spectrum::{Smooth, Spectrum};

/// A checked sequence: its world at rest and the settings of the render.
pub struct Scene {
    /// The checked file (after command-line overrides).
    pub spec: SequenceSpec,
    /// Entities at their rest pose; animation systems move them per frame.
    pub world: World,
    /// What escaping rays see (emitted radiance).
    pub background: Spectrum,
}

struct Check<'a> {
    file: &'a str,
}

impl Check<'_> {
    fn err(&self, field: impl Into<String>, msg: impl Into<String>) -> SequenceError {
        SequenceError::Invalid {
            file: self.file.to_string(),
            field: field.into(),
            msg: msg.into(),
        }
    }

    fn finite(&self, field: &str, v: f32) -> Result<f32, SequenceError> {
        if v.is_finite() {
            Ok(v)
        } else {
            Err(self.err(field, format!("{v} is not a finite number")))
        }
    }

    fn positive(&self, field: &str, v: f32) -> Result<f32, SequenceError> {
        if self.finite(field, v)? > 0.0 {
            Ok(v)
        } else {
            Err(self.err(field, format!("{v} must be greater than zero")))
        }
    }

    fn vec(&self, field: &str, v: Vec3) -> Result<Vec3, SequenceError> {
        if v.is_finite() {
            Ok(v)
        } else {
            Err(self.err(
                field,
                format!("{v} has a component that is not a finite number"),
            ))
        }
    }

    fn spectrum(&self, field: &str, s: &SpectrumSpec) -> Result<Spectrum, SequenceError> {
        let e = |e: crate::spectrum::SpectrumError| self.err(field, e.to_string());
        Ok(match s {
            SpectrumSpec::D65 => illuminant::d65(),
            SpectrumSpec::A => illuminant::illuminant_a(),
            SpectrumSpec::E => illuminant::equal_energy(),
            SpectrumSpec::F11 => illuminant::f11(),
            SpectrumSpec::Sodium => illuminant::sodium(),
            SpectrumSpec::Mercury => illuminant::mercury(),
            SpectrumSpec::Blackbody(k) => illuminant::blackbody(*k).map_err(e)?,
            SpectrumSpec::Constant(v) => {
                if !v.is_finite() || *v < 0.0 {
                    return Err(self.err(field, format!("{v} must be a finite number ≥ 0")));
                }
                Spectrum::constant(*v)
            }
            SpectrumSpec::Table(t) => illuminant::user(t, &[]).map_err(e)?,
            SpectrumSpec::Lines(l) => illuminant::user(&[], l).map_err(e)?,
            SpectrumSpec::Composite { table, lines } => {
                illuminant::user(table, lines).map_err(e)?
            }
        })
    }

    /// A reflectance, albedo or absorption: smooth only.
    fn smooth(
        &self,
        field: &str,
        s: &SpectrumSpec,
        at_most_one: bool,
    ) -> Result<Smooth, SequenceError> {
        let sp = self.spectrum(field, s)?;
        if !sp.spikes().is_empty() {
            return Err(self.err(
                field,
                "a reflectance or absorption cannot have spectral lines",
            ));
        }
        if at_most_one && sp.smooth.max() > 1.0 {
            return Err(self.err(field, "a reflectance or albedo must not exceed 1"));
        }
        Ok(sp.smooth)
    }

    /// An emitted spectrum scaled to unit luminance.
    fn emission_shape(&self, field: &str, s: &SpectrumSpec) -> Result<Spectrum, SequenceError> {
        let sp = self.spectrum(field, s)?;
        let y = xyz(&sp).y;
        if y.is_nan() || y <= 0.0 {
            return Err(self.err(field, "the spectrum emits no visible light"));
        }
        Ok(sp.scale(1.0 / y))
    }

    fn strength(&self, field: &str, s: &Strength) -> Result<(), SequenceError> {
        match s {
            Strength::Radiance(v) | Strength::Power(v) => {
                if !v.is_finite() || *v < 0.0 {
                    return Err(self.err(field, format!("{v} must be a finite number ≥ 0")));
                }
            }
        }
        Ok(())
    }

    fn transform(&self, field: &str, t: &TransformSpec) -> Result<Transform, SequenceError> {
        let r = self.vec(&format!("{field}.rotation_deg"), t.rotation_deg)?;
        Ok(Transform {
            translation: self.vec(&format!("{field}.translation"), t.translation)?,
            rotation: euler(r),
            scale: self.positive(&format!("{field}.scale"), t.scale)?,
        })
    }
}

/// Intrinsic XYZ Euler angles in degrees to a rotation.
pub fn euler(deg: Vec3) -> Quat {
    Quat::from_euler(
        EulerRot::XYZ,
        deg.x.to_radians(),
        deg.y.to_radians(),
        deg.z.to_radians(),
    )
}

/// Checks `spec` and spawns its world. `file` names the sequence in messages; relative
/// OBJ paths are resolved against `base_dir`.
pub fn resolve(spec: SequenceSpec, file: &str, base_dir: &Path) -> Result<Scene, SequenceError> {
    let c = Check { file };
    if spec.name.trim().is_empty() {
        return Err(c.err("name", "must not be empty"));
    }
    if spec.frames == 0 {
        return Err(c.err("frames", "must be at least 1"));
    }
    c.positive("fps", spec.fps)?;
    let (w, h) = spec.output.resolution;
    if w == 0 || h == 0 || w > 32768 || h > 32768 {
        return Err(c.err(
            "output.resolution",
            format!("{w}x{h} must be 1–32768 on each side"),
        ));
    }
    if spec.output.dir.is_empty() {
        return Err(c.err("output.dir", "must not be empty"));
    }
    if !spec.output.pattern.is_empty() && !spec.output.pattern.contains('#') {
        return Err(c.err("output.pattern", "needs a run of '#' for the frame number"));
    }
    if spec.output.pattern.contains('/') {
        return Err(c.err(
            "output.pattern",
            "is a file name; put directories in output.dir",
        ));
    }
    let t = &spec.tracer;
    if t.spp == 0 {
        return Err(c.err("tracer.spp", "must be at least 1"));
    }
    if t.wavelengths == 0 || t.wavelengths > 400 {
        return Err(c.err("tracer.wavelengths", "must be 1–400"));
    }
    if t.shadow_samples == 0 {
        return Err(c.err("tracer.shadow_samples", "must be at least 1"));
    }
    if t.max_depth > 1000 {
        return Err(c.err("tracer.max_depth", "must be at most 1000"));
    }
    let mt = c.finite("tracer.min_throughput", t.min_throughput)?;
    if !(0.0..1.0).contains(&mt) {
        return Err(c.err("tracer.min_throughput", "must be in [0, 1)"));
    }
    let background = match &t.background {
        None => Spectrum::zero(),
        Some(EmissionSpec { spectrum, strength }) => {
            c.strength("tracer.background.strength", strength)?;
            let Strength::Radiance(r) = strength else {
                return Err(c.err(
                    "tracer.background.strength",
                    "the background takes a Radiance, not a Power",
                ));
            };
            c.emission_shape("tracer.background.spectrum", spectrum)?
                .scale(*r)
        }
    };

    let mut world = World::new();
    let mut order = 0u32;
    let mut next_order = || {
        order += 1;
        SpawnOrder(order - 1)
    };

    let camera = check_camera(&c, &spec.camera)?;
    let cam = world.spawn((
        Name("camera".into()),
        next_order(),
        camera,
        CameraRest(camera),
    ));
    for (i, a) in spec.camera.animation.iter().enumerate() {
        let field = format!("camera.animation[{i}]");
        match a {
            AnimationSpec::Orbit {
                target,
                radius,
                height,
                start_deg,
                degrees_per_frame,
            } => {
                let orbit = Orbit {
                    target: c.vec(&format!("{field}.target"), *target)?,
                    radius: c.positive(&format!("{field}.radius"), *radius)?,
                    height: c.finite(&format!("{field}.height"), *height)?,
                    start_deg: c.finite(&format!("{field}.start_deg"), *start_deg)?,
                    degrees_per_frame: match degrees_per_frame {
                        Some(d) => c.finite(&format!("{field}.degrees_per_frame"), *d)?,
                        None => 360.0 / spec.frames as f32,
                    },
                };
                insert(&mut world, cam, orbit, &c, &field)?;
            }
            AnimationSpec::Keyframes {
                interpolation,
                keys,
            } => {
                let k = check_keys(&c, &field, *interpolation, keys, true)?;
                insert(&mut world, cam, k, &c, &field)?;
            }
            AnimationSpec::Turntable { .. } => {
                return Err(c.err(field, "a camera cannot have a Turntable; use Orbit"));
            }
        }
    }

    for (i, l) in spec.lights.iter().enumerate() {
        let field = format!("lights[{i}]");
        let mesh =
            emitter_mesh(&l.shape).map_err(|e| c.err(format!("{field}.shape"), e.to_string()))?;
        let spectrum =
            c.emission_shape(&format!("{field}.emission.spectrum"), &l.emission.spectrum)?;
        c.strength(&format!("{field}.emission.strength"), &l.emission.strength)?;
        let transform = c.transform(&format!("{field}.transform"), &l.transform)?;
        let name = if l.name.is_empty() {
            format!("light {i}")
        } else {
            l.name.clone()
        };
        let e = world.spawn((
            Name(name),
            next_order(),
            transform,
            RestPose(transform),
            Light {
                mesh: Arc::new(mesh),
                spectrum,
                strength: l.emission.strength,
            },
        ));
        if let Some(t) = l.target {
            let t = c.vec(&format!("{field}.target"), t)?;
            if t.distance(transform.translation) < 1e-6 {
                return Err(c.err(
                    format!("{field}.target"),
                    "coincides with the light's position",
                ));
            }
            insert(&mut world, e, Aim(t), &c, &field)?;
        }
        spawn_animations(&mut world, e, &c, &field, &l.animation, spec.frames)?;
    }

    for (i, g) in spec.gems.iter().enumerate() {
        let field = format!("gems[{i}]");
        let mesh = match &g.shape {
            Shape::Obj { path } => {
                let p = base_dir.join(path);
                load_obj(&p).map_err(|e| c.err(format!("{field}.shape.path"), e.to_string()))?
            }
            s => gem_mesh(s).map_err(|e| c.err(format!("{field}.shape"), e.to_string()))?,
        };
        let material = check_material(&c, &format!("{field}.material"), &g.material)?;
        let transform = c.transform(&format!("{field}.transform"), &g.transform)?;
        let name = if g.name.is_empty() {
            format!("gem {i}")
        } else {
            g.name.clone()
        };
        let e = world.spawn((
            Name(name),
            next_order(),
            transform,
            RestPose(transform),
            Gem {
                mesh: Arc::new(mesh),
                material,
            },
        ));
        spawn_animations(&mut world, e, &c, &field, &g.animation, spec.frames)?;
    }

    Ok(Scene {
        spec,
        world,
        background,
    })
}

/// Adds an animation component, refusing a second one of the same kind: it would
/// silently replace the first.
fn insert<T: hecs::Component>(
    world: &mut World,
    e: hecs::Entity,
    component: T,
    c: &Check,
    field: &str,
) -> Result<(), SequenceError> {
    if world.get::<&T>(e).is_ok() {
        return Err(c.err(field, "only one animation of each kind per entity"));
    }
    world
        .insert_one(e, component)
        .expect("entity was just spawned");
    Ok(())
}

fn spawn_animations(
    world: &mut World,
    e: hecs::Entity,
    c: &Check,
    field: &str,
    anims: &[AnimationSpec],
    frames: u32,
) -> Result<(), SequenceError> {
    for (i, a) in anims.iter().enumerate() {
        let field = format!("{field}.animation[{i}]");
        match a {
            AnimationSpec::Turntable {
                axis,
                start_deg,
                degrees_per_frame,
                frames_per_revolution,
            } => {
                let axis = c.vec(&format!("{field}.axis"), *axis)?;
                if axis.length() < 1e-6 {
                    return Err(c.err(format!("{field}.axis"), "must not be zero"));
                }
                let speed = match (degrees_per_frame, frames_per_revolution) {
                    (Some(_), Some(_)) => {
                        return Err(c.err(
                            &field,
                            "give degrees_per_frame or frames_per_revolution, not both",
                        ))
                    }
                    (Some(d), None) => c.finite(&format!("{field}.degrees_per_frame"), *d)?,
                    (None, Some(n)) => {
                        360.0 / c.positive(&format!("{field}.frames_per_revolution"), *n)?
                    }
                    (None, None) => 360.0 / frames as f32,
                };
                let t = Turntable {
                    axis: axis.normalize(),
                    start_deg: c.finite(&format!("{field}.start_deg"), *start_deg)?,
                    degrees_per_frame: speed,
                };
                insert(world, e, t, c, &field)?;
            }
            AnimationSpec::Keyframes {
                interpolation,
                keys,
            } => {
                let k = check_keys(c, &field, *interpolation, keys, false)?;
                insert(world, e, k, c, &field)?;
            }
            AnimationSpec::Orbit { .. } => {
                return Err(c.err(field, "Orbit is for the camera only"));
            }
        }
    }
    Ok(())
}

fn check_keys(
    c: &Check,
    field: &str,
    interpolation: crate::sequence::Interpolation,
    keys: &[crate::sequence::Key],
    camera: bool,
) -> Result<Keyframes, SequenceError> {
    if keys.is_empty() {
        return Err(c.err(format!("{field}.keys"), "needs at least one key"));
    }
    for (i, k) in keys.iter().enumerate() {
        let f = format!("{field}.keys[{i}]");
        c.finite(&format!("{f}.frame"), k.frame)?;
        if i > 0 && k.frame <= keys[i - 1].frame {
            return Err(c.err(
                format!("{f}.frame"),
                "keys must be in strictly increasing frame order",
            ));
        }
        if let Some(v) = k.translation {
            c.vec(&format!("{f}.translation"), v)?;
        }
        if let Some(v) = k.target {
            c.vec(&format!("{f}.target"), v)?;
        }
        if let Some(v) = k.rotation_deg {
            if camera {
                return Err(c.err(
                    format!("{f}.rotation_deg"),
                    "the camera is keyed by translation and target",
                ));
            }
            c.vec(&format!("{f}.rotation_deg"), v)?;
        }
        if let Some(s) = k.scale {
            if camera {
                return Err(c.err(format!("{f}.scale"), "the camera has no scale"));
            }
            c.positive(&format!("{f}.scale"), s)?;
        }
        if !camera && k.target.is_some() {
            return Err(c.err(
                format!("{f}.target"),
                "target is keyed on the camera only; aim lights with their target field",
            ));
        }
    }
    Ok(Keyframes {
        interpolation,
        keys: keys.to_vec(),
    })
}

fn check_camera(c: &Check, s: &CameraSpec) -> Result<Camera, SequenceError> {
    let position = c.vec("camera.position", s.position)?;
    let target = c.vec("camera.target", s.target)?;
    let up = c.vec("camera.up", s.up)?;
    if position.distance(target) < 1e-6 {
        return Err(c.err("camera.target", "coincides with camera.position"));
    }
    if up.length() < 1e-6
        || (target - position)
            .normalize()
            .cross(up.normalize())
            .length()
            < 1e-4
    {
        return Err(c.err(
            "camera.up",
            "must be non-zero and not parallel to the view direction",
        ));
    }
    let fov = c.positive("camera.fov_deg", s.fov_deg)?;
    if fov >= 179.0 {
        return Err(c.err("camera.fov_deg", "must be below 179°"));
    }
    let aperture = c.finite("camera.aperture", s.aperture)?;
    if aperture < 0.0 {
        return Err(c.err("camera.aperture", "must not be negative"));
    }
    let focus_distance = match s.focus_distance {
        Some(d) => Some(c.positive("camera.focus_distance", d)?),
        None => None,
    };
    Ok(Camera {
        position,
        target,
        up,
        fov_deg: fov,
        aperture,
        focus_distance,
    })
}

fn check_material(c: &Check, field: &str, m: &MaterialSpec) -> Result<Material, SequenceError> {
    Ok(match m {
        MaterialSpec::Dielectric { index, absorption } => {
            let f = format!("{field}.index");
            let (name, model, valid_nm) = index.resolve().map_err(|e| c.err(&f, e.to_string()))?;
            model
                .validate(valid_nm)
                .map_err(|e| c.err(&f, e.to_string()))?;
            if model.disperses() {
                // Split rays sample the strata range; say once if the data do not cover it.
                let used = (STRATA_NM.0 as f64, STRATA_NM.1 as f64);
                crate::dispersion::warn_outside_range(&name, valid_nm, used);
            }
            let absorption = match absorption {
                Some(a) => Some(c.smooth(&format!("{field}.absorption"), a, false)?),
                None => None,
            };
            Material::Dielectric(Dielectric {
                name,
                model,
                valid_nm,
                absorption,
            })
        }
        MaterialSpec::Mirror { reflectance } => Material::Mirror {
            reflectance: c.smooth(&format!("{field}.reflectance"), reflectance, true)?,
        },
        MaterialSpec::Diffuse { albedo } => Material::Diffuse {
            albedo: c.smooth(&format!("{field}.albedo"), albedo, true)?,
        },
    })
}
