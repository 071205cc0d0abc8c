//! Scene files: the TOML scene format of DESIGN.md §4, and bare mesh files as scenes.
//!
//! In: a path (or TOML text and the path it came from). Out: a validated
//! [`Scene`], or a [`SceneError`] naming the file, the line or key, and what is
//! wrong. Parsing happens in two steps, as ripgrep does with flags: the raw tables exactly as
//! written (serde, unknown keys refused), then validation into the scene model with defaults.

use std::path::{Path, PathBuf};

use glam::{EulerRot, Mat4, Quat, Vec3};
use serde::Deserialize;

use super::model::*;
use super::{builtin, hint, load, Mesh, MeshPart, SceneError};

/// The scene `proof render` draws when given none: the built-in teapot.
pub const DEFAULT_SCENE_TOML: &str = include_str!("../../../../scenes/teapot.toml");
/// The name the default scene's messages carry.
pub const DEFAULT_SCENE_NAME: &str = "builtin:teapot.toml";

/// Loads a scene: a `.toml` scene file, or a mesh file (`.obj`, `.ply`, `.gltf`, `.glb`)
/// framed by the default camera, lights and material.
pub fn load_scene(path: &Path) -> Result<Scene, SceneError> {
    let is_toml = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("toml"));
    if is_toml {
        let text = read_text(path)?;
        parse_scene(&text, path)
    } else {
        let parts = load::load_mesh_file(path)?;
        let material = Material {
            kd: Vec3::new(0.8, 0.5, 0.3),
            ks: 0.5,
            m: 30.0,
            opacity: 1.0,
        };
        let models = models_from_parts(&path.display().to_string(), parts, &material, None);
        finish_scene(
            default_image(),
            None,
            default_shading(),
            FilterKind::Tent,
            ClassifierKind::Refined,
            None,
            models,
            path,
        )
    }
}

/// The built-in teapot scene.
pub fn default_scene() -> Scene {
    parse_scene(DEFAULT_SCENE_TOML, Path::new(DEFAULT_SCENE_NAME))
        .expect("the embedded default scene is valid")
}

fn read_text(path: &Path) -> Result<String, SceneError> {
    let bytes = load::read_regular_file(path, u64::MAX).map_err(|m| SceneError::new(path, m))?;
    String::from_utf8(bytes).map_err(|e| {
        let bytes = e.as_bytes();
        let offset = e.utf8_error().valid_up_to();
        let line = bytes[..offset].iter().filter(|&&b| b == b'\n').count() + 1;
        SceneError::at(
            path,
            format!("line {line}"),
            format!("not UTF-8 text (byte {offset}): binary data, not a TOML scene"),
        )
    })
}

/// Parses TOML scene text; `path` names it in messages and anchors relative mesh paths.
pub fn parse_scene(text: &str, path: &Path) -> Result<Scene, SceneError> {
    let raw: RawScene = toml::from_str(text).map_err(|e| {
        let place = e.span().map(|span| line_column(text, span.start));
        let message = toml_message(e.message());
        match place {
            Some(place) => SceneError::at(path, place, message),
            None => SceneError::new(path, message),
        }
    })?;
    let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
    let check = Checker { path };
    let image = check.image(raw.image)?;
    let shading = check.shading(raw.shading)?;
    let intersection_aa = raw
        .filter
        .as_ref()
        .and_then(|f| f.intersection_aa)
        .unwrap_or(false);
    let filter = match raw.filter {
        Some(f) => check.filter(f)?,
        None => FilterKind::Tent,
    };
    let classifier = match raw.opp {
        Some(o) => check.classifier(o)?,
        None => ClassifierKind::Refined,
    };
    let lights = match raw.lights {
        Some(lights) => Some(
            lights
                .into_iter()
                .enumerate()
                .map(|(i, l)| check.light(i, l))
                .collect::<Result<Vec<_>, _>>()?,
        ),
        None => None,
    };
    let mut models = Vec::new();
    for (i, object) in raw.objects.into_iter().enumerate() {
        models.extend(check.object(i, object, &base)?);
    }
    let camera = raw.camera;
    let mut scene = finish_scene(
        image,
        camera.map(|c| (c, check)),
        shading,
        filter,
        classifier,
        lights,
        models,
        path,
    )?;
    scene.intersection_aa = intersection_aa;
    Ok(scene)
}

#[allow(clippy::too_many_arguments)]
fn finish_scene(
    image: ImageSettings,
    camera: Option<(RawCamera, Checker)>,
    shading: ShadingSettings,
    filter: FilterKind,
    classifier: ClassifierKind,
    lights: Option<Vec<Light>>,
    models: Vec<Model>,
    path: &Path,
) -> Result<Scene, SceneError> {
    if models
        .iter()
        .all(|m| m.mesh.triangles.is_empty() && m.mesh.lines.is_empty())
    {
        return Err(SceneError::at(
            path,
            "[[objects]]",
            "the scene has no triangles or lines to draw",
        ));
    }
    let mut scene = Scene {
        image,
        camera: Camera {
            projection: Projection::Perspective { fov_y_deg: 35.0 },
            eye: Vec3::new(0.0, 0.0, 5.0),
            target: Vec3::ZERO,
            up: Vec3::Y,
            near: 0.1,
            far: 100.0,
        },
        shading,
        filter,
        intersection_aa: false,
        classifier,
        lights: Vec::new(),
        models,
    };
    scene.camera = match camera {
        Some((raw, check)) => check.camera(raw, &scene)?,
        None => framing_camera(&scene, Vec3::Y),
    };
    scene.lights = lights.unwrap_or_else(|| default_lights(&scene.camera));
    Ok(scene)
}

/// A perspective camera that frames the scene's bounding sphere, looking from the front,
/// a little from the right and above.
pub fn framing_camera(scene: &Scene, up: Vec3) -> Camera {
    let (lo, hi) = scene
        .bounds()
        .unwrap_or((Vec3::splat(-1.0), Vec3::splat(1.0)));
    let centre = (lo + hi) * 0.5;
    let radius = ((hi - lo).length() * 0.5).max(1e-6);
    let fov_y_deg = 35.0_f32;
    let aspect = scene.image.width as f32 / scene.image.height as f32;
    // The narrower of the vertical and horizontal half-angles must hold the bounding sphere.
    let half_vertical = fov_y_deg.to_radians() * 0.5;
    let half = half_vertical.min((half_vertical.tan() * aspect).atan());
    let distance = radius / half.sin() * 1.05;
    let side = if up.abs_diff_eq(Vec3::Z, 1e-6) {
        Vec3::new(0.35, -1.0, 0.45)
    } else {
        Vec3::new(0.35, 0.45, 1.0)
    };
    let eye = centre + side.normalize() * distance;
    Camera {
        projection: Projection::Perspective { fov_y_deg },
        eye,
        target: centre,
        up,
        near: (distance - radius * 1.5).max(distance * 1e-3),
        far: distance + radius * 1.5,
    }
}

/// A key light over the viewer's right shoulder and a dim fill from the left.
pub fn default_lights(camera: &Camera) -> Vec<Light> {
    let back = (camera.eye - camera.target).normalize_or(Vec3::Z);
    let right = camera.up.cross(back).normalize_or(Vec3::X);
    let up = back.cross(right);
    vec![
        Light::Directional {
            to_light: back + up * 0.8 + right * 0.5,
            intensity: Vec3::splat(1.0),
        },
        Light::Directional {
            to_light: back * 0.5 - right + up * 0.2,
            intensity: Vec3::splat(0.35),
        },
    ]
}

fn default_image() -> ImageSettings {
    ImageSettings {
        width: 512,
        height: 512,
        background: Vec3::ZERO,
        encoding: Encoding::Linear,
    }
}

fn default_shading() -> ShadingSettings {
    ShadingSettings {
        model: ShadingModel::Phong,
        normalize: true,
        ambient: Vec3::splat(0.1),
        two_sided: true,
        viewer_at_infinity: false,
        power: PowerMode::Exact,
        position: ShadingPosition::Centre,
    }
}

fn models_from_parts(
    name: &str,
    parts: Vec<MeshPart>,
    material: &Material,
    explicit: Option<&RawMaterial>,
) -> Vec<Model> {
    parts
        .into_iter()
        .map(|part| {
            let mut material = material.clone();
            // The file's own colour applies unless the scene says otherwise.
            if explicit.is_none_or(|m| m.kd.is_none()) {
                if let Some(kd) = part.kd {
                    material.kd = Vec3::from(kd);
                }
            }
            if explicit.is_none_or(|m| m.opacity.is_none()) {
                if let Some(a) = part.opacity {
                    material.opacity = a.clamp(0.0, 1.0);
                }
            }
            let mut mesh = part.mesh;
            // Derive missing normals once, here, rather than in every frame.
            if mesh.normals.is_none() {
                mesh.normals = Some(mesh.smooth_normals());
            }
            Model {
                name: name.to_string(),
                mesh,
                transform: Mat4::IDENTITY,
                material,
                width_px: 1.0,
                cull_back_faces: false,
            }
        })
        .collect()
}

/// The TOML parser's message, made to say what the scene format means: unknown keys with
/// their table and the nearest valid key ([`hint::unknown_key_message`]), and the
/// untagged colour and scale forms by what they accept.
fn toml_message(message: &str) -> String {
    let message = hint::unknown_key_message(message);
    if message.contains("untagged enum RawColour") {
        "expected a number (grey) or [r, g, b]".to_string()
    } else if message.contains("untagged enum RawScale") {
        "expected a number (uniform scale) or [x, y, z]".to_string()
    } else {
        message
    }
}

fn line_column(text: &str, offset: usize) -> String {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.len() - before.rfind('\n').map_or(0, |i| i + 1) + 1;
    format!("line {line}, column {column}")
}

// ---------------------------------------------------------------------------------------------
// Raw tables, exactly as written.

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScene {
    image: Option<RawImage>,
    camera: Option<RawCamera>,
    shading: Option<RawShading>,
    filter: Option<RawFilter>,
    opp: Option<RawOpp>,
    lights: Option<Vec<RawLight>>,
    #[serde(default)]
    objects: Vec<RawObject>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawImage {
    width: Option<i64>,
    height: Option<i64>,
    background: Option<[f64; 3]>,
    encoding: Option<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCamera {
    projection: Option<String>,
    eye: Option<[f64; 3]>,
    target: Option<[f64; 3]>,
    up: Option<[f64; 3]>,
    fov_y_deg: Option<f64>,
    height: Option<f64>,
    near: Option<f64>,
    far: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawShading {
    model: Option<String>,
    normalize: Option<bool>,
    ambient: Option<[f64; 3]>,
    two_sided: Option<bool>,
    viewer_at_infinity: Option<bool>,
    /// 0: `x^m` exactly; N > 1: from a look-up table of N entries.
    power_lut: Option<i64>,
    /// "centre" or "centroid".
    position: Option<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFilter {
    kind: Option<String>,
    intersection_aa: Option<bool>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawOpp {
    classifier: Option<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawLight {
    kind: String,
    to_light: Option<[f64; 3]>,
    position: Option<[f64; 3]>,
    intensity: Option<RawColour>,
}

#[derive(Deserialize)]
#[serde(untagged)]
enum RawColour {
    Grey(f64),
    Rgb([f64; 3]),
}

#[derive(Deserialize)]
#[serde(untagged)]
enum RawScale {
    Uniform(f64),
    PerAxis([f64; 3]),
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawTransform {
    translate: Option<[f64; 3]>,
    rotate_deg: Option<[f64; 3]>,
    scale: Option<RawScale>,
}

#[derive(Deserialize, Clone)]
#[serde(deny_unknown_fields)]
struct RawMaterial {
    kd: Option<[f64; 3]>,
    ks: Option<f64>,
    m: Option<f64>,
    opacity: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawObject {
    mesh: Option<String>,
    subdivisions: Option<i64>,
    triangles: Option<Vec<[[f64; 3]; 3]>>,
    lines: Option<Vec<[[f64; 3]; 2]>>,
    width_px: Option<f64>,
    cull_back_faces: Option<bool>,
    transform: Option<RawTransform>,
    material: Option<RawMaterial>,
}

// ---------------------------------------------------------------------------------------------
// Validation: raw tables to the scene model, each error naming its key.

#[derive(Clone, Copy)]
struct Checker<'a> {
    path: &'a Path,
}

impl Checker<'_> {
    fn err(&self, key: &str, message: impl Into<String>) -> SceneError {
        SceneError::at(self.path, key, message)
    }

    fn vec3(&self, key: &str, v: [f64; 3]) -> Result<Vec3, SceneError> {
        let f = v.map(|x| x as f32);
        if f.iter().all(|x| x.is_finite()) {
            Ok(Vec3::from(f))
        } else {
            Err(self.err(key, format!("{v:?} is not a finite vector")))
        }
    }

    fn colour(&self, key: &str, v: [f64; 3]) -> Result<Vec3, SceneError> {
        let c = self.vec3(key, v)?;
        if c.min_element() < 0.0 {
            return Err(self.err(
                key,
                format!("{v:?}: colour components must not be negative"),
            ));
        }
        Ok(c)
    }

    fn scalar(&self, key: &str, x: f64, min: f64, max: f64) -> Result<f32, SceneError> {
        if x.is_finite() && x >= min && x <= max {
            Ok(x as f32)
        } else {
            Err(self.err(key, format!("{x} is out of range ({min} to {max})")))
        }
    }

    fn choice<T: Copy>(
        &self,
        key: &str,
        value: &str,
        options: &[(&str, T)],
    ) -> Result<T, SceneError> {
        options
            .iter()
            .find(|(name, _)| *name == value)
            .map(|&(_, v)| v)
            .ok_or_else(|| {
                let names: Vec<&str> = options.iter().map(|&(n, _)| n).collect();
                self.err(key, unknown_value(value, &names))
            })
    }

    fn image(&self, raw: Option<RawImage>) -> Result<ImageSettings, SceneError> {
        let mut image = default_image();
        let Some(raw) = raw else { return Ok(image) };
        const MAX: i64 = 16384;
        if let Some(w) = raw.width {
            if !(1..=MAX).contains(&w) {
                return Err(self.err("[image] width", format!("{w} is out of range (1 to {MAX})")));
            }
            image.width = w as u32;
        }
        if let Some(h) = raw.height {
            if !(1..=MAX).contains(&h) {
                return Err(self.err(
                    "[image] height",
                    format!("{h} is out of range (1 to {MAX})"),
                ));
            }
            image.height = h as u32;
        }
        if let Some(bg) = raw.background {
            image.background = self.colour("[image] background", bg)?;
        }
        if let Some(enc) = raw.encoding {
            image.encoding = self.choice(
                "[image] encoding",
                &enc,
                &[("linear", Encoding::Linear), ("srgb", Encoding::Srgb)],
            )?;
        }
        Ok(image)
    }

    fn shading(&self, raw: Option<RawShading>) -> Result<ShadingSettings, SceneError> {
        let mut s = default_shading();
        let Some(raw) = raw else { return Ok(s) };
        if let Some(model) = raw.model {
            let options: Vec<_> = ShadingModel::ALL.iter().map(|m| (m.name(), *m)).collect();
            s.model = self.choice("[shading] model", &model, &options)?;
        }
        s.normalize = raw.normalize.unwrap_or(s.normalize);
        if let Some(a) = raw.ambient {
            s.ambient = self.colour("[shading] ambient", a)?;
        }
        s.two_sided = raw.two_sided.unwrap_or(s.two_sided);
        s.viewer_at_infinity = raw.viewer_at_infinity.unwrap_or(s.viewer_at_infinity);
        if let Some(p) = raw.position {
            s.position = self.choice(
                "[shading] position",
                &p,
                &[
                    ("centre", ShadingPosition::Centre),
                    ("center", ShadingPosition::Centre),
                    ("centroid", ShadingPosition::Centroid),
                ],
            )?;
        }
        if let Some(n) = raw.power_lut {
            s.power = match n {
                0 => PowerMode::Exact,
                2..=1_048_576 => PowerMode::Table(n as u32),
                _ => {
                    return Err(self.err(
                        "[shading] power_lut",
                        format!("{n}: 0 (exact) or a table size from 2 to 1048576"),
                    ))
                }
            };
        }
        Ok(s)
    }

    fn filter(&self, raw: RawFilter) -> Result<FilterKind, SceneError> {
        let options: Vec<_> = FilterKind::ALL.iter().map(|f| (f.name(), *f)).collect();
        match raw.kind {
            Some(kind) => self.choice("[filter] kind", &kind, &options),
            None => Ok(FilterKind::Tent),
        }
    }

    fn classifier(&self, raw: RawOpp) -> Result<ClassifierKind, SceneError> {
        let options: Vec<_> = ClassifierKind::ALL.iter().map(|c| (c.name(), *c)).collect();
        match raw.classifier {
            Some(c) => self.choice("[opp] classifier", &c, &options),
            None => Ok(ClassifierKind::Refined),
        }
    }

    fn light(&self, i: usize, raw: RawLight) -> Result<Light, SceneError> {
        let key = |k: &str| format!("lights[{i}].{k}");
        let intensity = match raw.intensity {
            Some(RawColour::Grey(g)) => self.colour(&key("intensity"), [g; 3])?,
            Some(RawColour::Rgb(c)) => self.colour(&key("intensity"), c)?,
            None => return Err(self.err(&key("intensity"), "missing (a number or [r, g, b])")),
        };
        match raw.kind.as_str() {
            "directional" => {
                if raw.position.is_some() {
                    return Err(self.err(
                        &key("position"),
                        "a directional light has `to_light`, not `position`",
                    ));
                }
                let d = raw
                    .to_light
                    .ok_or_else(|| self.err(&key("to_light"), "missing"))?;
                let to_light = self.vec3(&key("to_light"), d)?;
                if to_light.length_squared() == 0.0 {
                    return Err(self.err(&key("to_light"), "must not be the zero vector"));
                }
                Ok(Light::Directional {
                    to_light,
                    intensity,
                })
            }
            "point" => {
                if raw.to_light.is_some() {
                    return Err(self.err(
                        &key("to_light"),
                        "a point light has `position`, not `to_light`",
                    ));
                }
                let p = raw
                    .position
                    .ok_or_else(|| self.err(&key("position"), "missing"))?;
                Ok(Light::Point {
                    position: self.vec3(&key("position"), p)?,
                    intensity,
                })
            }
            other => Err(self.err(
                &key("kind"),
                unknown_value(other, &["directional", "point"]),
            )),
        }
    }

    fn camera(&self, raw: RawCamera, scene: &Scene) -> Result<Camera, SceneError> {
        let projection = raw.projection.as_deref().unwrap_or("perspective");
        let projection = match projection {
            "perspective" => {
                if raw.height.is_some() {
                    return Err(self.err(
                        "[camera] height",
                        "only an orthographic camera has `height`; use `fov_y_deg`",
                    ));
                }
                let fov = raw
                    .fov_y_deg
                    .map(|f| self.scalar("[camera] fov_y_deg", f, 1e-3, 179.0))
                    .transpose()?;
                Projection::Perspective {
                    fov_y_deg: fov.unwrap_or(35.0),
                }
            }
            "orthographic" => {
                if raw.fov_y_deg.is_some() {
                    return Err(self.err(
                        "[camera] fov_y_deg",
                        "an orthographic camera has `height`, not `fov_y_deg`",
                    ));
                }
                let h = raw.height.ok_or_else(|| {
                    self.err("[camera] height", "missing (visible height in world units)")
                })?;
                Projection::Orthographic {
                    height: self.scalar("[camera] height", h, 1e-30, 1e30)?,
                }
            }
            "pixels" => Projection::Pixels,
            other => {
                return Err(self.err(
                    "[camera] projection",
                    unknown_value(other, &["perspective", "orthographic", "pixels"]),
                ))
            }
        };
        let up = raw
            .up
            .map(|u| self.vec3("[camera] up", u))
            .transpose()?
            .unwrap_or(Vec3::Y);
        let mut camera = match projection {
            Projection::Pixels => Camera {
                projection,
                eye: Vec3::ZERO,
                target: Vec3::Z,
                up: Vec3::NEG_Y,
                near: 0.0,
                far: 1.0,
            },
            _ => {
                let framed = framing_camera(scene, up);
                Camera {
                    projection,
                    ..framed
                }
            }
        };
        if projection != Projection::Pixels {
            if let Some(e) = raw.eye {
                camera.eye = self.vec3("[camera] eye", e)?;
            }
            if let Some(t) = raw.target {
                camera.target = self.vec3("[camera] target", t)?;
            }
            if (camera.eye - camera.target).length_squared() == 0.0 {
                return Err(self.err("[camera] target", "must differ from `eye`"));
            }
            if up.cross(camera.eye - camera.target).length_squared()
                <= 1e-12 * up.length_squared() * (camera.eye - camera.target).length_squared()
            {
                return Err(self.err(
                    "[camera] up",
                    "must not be zero or parallel to the view direction",
                ));
            }
            if raw.eye.is_some() || raw.target.is_some() {
                // An explicit view keeps the default clip range only if none is given.
                let d = (camera.eye - camera.target).length();
                camera.near = (d * 0.01).min(0.1);
                camera.far = d * 20.0 + 100.0;
            }
            if let Some(n) = raw.near {
                camera.near = self.scalar("[camera] near", n, 1e-30, 1e30)?;
            }
            if let Some(f) = raw.far {
                camera.far = self.scalar("[camera] far", f, 1e-30, 1e30)?;
            }
            if camera.far <= camera.near {
                return Err(self.err(
                    "[camera] far",
                    format!("{} must be greater than near ({})", camera.far, camera.near),
                ));
            }
        } else if raw.eye.is_some()
            || raw.target.is_some()
            || raw.fov_y_deg.is_some()
            || raw.near.is_some()
            || raw.far.is_some()
        {
            return Err(self.err(
                "[camera] projection",
                "a \"pixels\" camera takes no eye, target, fov_y_deg, near or far",
            ));
        }
        Ok(camera)
    }

    fn object(&self, i: usize, raw: RawObject, base: &Path) -> Result<Vec<Model>, SceneError> {
        let key = |k: &str| format!("objects[{i}].{k}");
        let material = self.material(i, raw.material.as_ref())?;
        let transform = match &raw.transform {
            Some(t) => self.transform(i, t)?,
            None => Mat4::IDENTITY,
        };
        let width_px = match raw.width_px {
            Some(w) => self.scalar(&key("width_px"), w, 1e-3, 1024.0)?,
            None => 1.0,
        };
        let subdivisions = match raw.subdivisions {
            Some(s) if !(1..=256).contains(&s) => {
                return Err(self.err(
                    &key("subdivisions"),
                    format!("{s} is out of range (1 to 256)"),
                ))
            }
            Some(s) => Some(s as u32),
            None => None,
        };
        let mut parts = Vec::new();
        let mut name = format!("objects[{i}]");
        if let Some(mesh) = &raw.mesh {
            if raw.triangles.is_some() || raw.lines.is_some() {
                return Err(self.err(
                    &key("mesh"),
                    "an object has either `mesh` or inline `triangles`/`lines`, not both",
                ));
            }
            name = mesh.clone();
            if let Some(builtin_name) = mesh.strip_prefix("builtin:") {
                let mesh = builtin::builtin_mesh(builtin_name, subdivisions)
                    .map_err(|m| self.err(&key("mesh"), m))?;
                parts.push(MeshPart {
                    mesh,
                    kd: None,
                    opacity: None,
                });
            } else {
                if subdivisions.is_some() {
                    return Err(self.err(
                        &key("subdivisions"),
                        "only built-in meshes take `subdivisions`",
                    ));
                }
                // The scene and its key come first, then the mesh file's own error (which
                // names that file and its line or element).
                parts = load::load_mesh_file(&resolve(base, mesh))
                    .map_err(|e| self.err(&key("mesh"), e.to_string()))?;
            }
        } else {
            if subdivisions.is_some() {
                return Err(self.err(
                    &key("subdivisions"),
                    "only built-in meshes take `subdivisions`",
                ));
            }
            let mut mesh = Mesh::default();
            for tri in raw.triangles.iter().flatten() {
                let base = mesh.positions.len() as u32;
                mesh.positions
                    .extend(tri.iter().map(|p| Vec3::from(p.map(|x| x as f32))));
                mesh.triangles.push([base, base + 1, base + 2]);
            }
            for seg in raw.lines.iter().flatten() {
                let base = mesh.positions.len() as u32;
                mesh.positions
                    .extend(seg.iter().map(|p| Vec3::from(p.map(|x| x as f32))));
                mesh.lines.push([base, base + 1]);
            }
            if mesh.triangles.is_empty() && mesh.lines.is_empty() {
                return Err(self.err(
                    &format!("objects[{i}]"),
                    "needs `mesh`, `triangles` or `lines`",
                ));
            }
            // Inline triangles are flat: no vertex normals, each object gets its face normal.
            parts.push(MeshPart {
                mesh,
                kd: None,
                opacity: None,
            });
        }
        let mut models = models_from_parts(&name, parts, &material, raw.material.as_ref());
        for model in &mut models {
            model.transform = transform;
            model.width_px = width_px;
            model.cull_back_faces = raw.cull_back_faces.unwrap_or(false);
        }
        Ok(models)
    }

    fn material(&self, i: usize, raw: Option<&RawMaterial>) -> Result<Material, SceneError> {
        let key = |k: &str| format!("objects[{i}].material.{k}");
        let mut m = Material::default();
        let Some(raw) = raw else { return Ok(m) };
        if let Some(kd) = raw.kd {
            m.kd = self.colour(&key("kd"), kd)?;
        }
        if let Some(ks) = raw.ks {
            m.ks = self.scalar(&key("ks"), ks, 0.0, 1e6)?;
        }
        if let Some(e) = raw.m {
            m.m = self.scalar(&key("m"), e, 0.0, 1e6)?;
        }
        if let Some(o) = raw.opacity {
            m.opacity = self.scalar(&key("opacity"), o, 0.0, 1.0)?;
        }
        Ok(m)
    }

    fn transform(&self, i: usize, raw: &RawTransform) -> Result<Mat4, SceneError> {
        let key = |k: &str| format!("objects[{i}].transform.{k}");
        let translate = raw
            .translate
            .map(|t| self.vec3(&key("translate"), t))
            .transpose()?
            .unwrap_or(Vec3::ZERO);
        let rotate = raw
            .rotate_deg
            .map(|r| self.vec3(&key("rotate_deg"), r))
            .transpose()?
            .unwrap_or(Vec3::ZERO);
        let scale = match raw.scale {
            Some(RawScale::Uniform(s)) => self.vec3(&key("scale"), [s; 3])?,
            Some(RawScale::PerAxis(s)) => self.vec3(&key("scale"), s)?,
            None => Vec3::ONE,
        };
        if scale.abs().min_element() == 0.0 {
            return Err(self.err(&key("scale"), "must not be zero"));
        }
        // p' = T · Rz · Ry · Rx · S · p, the llvmpipe peer's order.
        let r = rotate * (std::f32::consts::PI / 180.0);
        let rotation = Quat::from_euler(EulerRot::ZYX, r.z, r.y, r.x);
        Ok(Mat4::from_scale_rotation_translation(
            scale, rotation, translate,
        ))
    }
}

/// `unknown value "X", expected one of "a", "b"; did you mean "a"?` (the hint when a valid
/// value is near, [`hint::nearest`]).
fn unknown_value(value: &str, valid: &[&str]) -> String {
    let names: Vec<String> = valid.iter().map(|n| format!("\"{n}\"")).collect();
    let expected = match names.as_slice() {
        [a, b] => format!("{a} or {b}"),
        _ => format!("one of {}", names.join(", ")),
    };
    format!(
        "unknown value \"{value}\", expected {expected}{}",
        hint::suggestion(value, valid.iter().copied(), "\"")
    )
}

fn resolve(base: &Path, mesh: &str) -> PathBuf {
    let p = Path::new(mesh);
    if p.is_absolute() {
        p.to_path_buf()
    } else {
        base.join(p)
    }
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use super::parse_scene;
    use crate::scene::hint::TABLES;

    /// The hint's table of keys must match the raw structs' fields: an unknown key in every
    /// table is placed in that table (a table that fell out of sync would say "this table").
    #[test]
    fn every_table_names_itself_in_unknown_key_errors() {
        let object = "[[objects]]\nmesh = \"builtin:cube\"\n";
        let cases = [
            ("the top level", "zzzzzz = 1\n".to_string()),
            ("[image]", "[image]\nzzzzzz = 1\n".into()),
            ("[camera]", "[camera]\nzzzzzz = 1\n".into()),
            ("[shading]", "[shading]\nzzzzzz = 1\n".into()),
            ("[filter]", "[filter]\nzzzzzz = 1\n".into()),
            ("[opp]", "[opp]\nzzzzzz = 1\n".into()),
            (
                "[[lights]]",
                "[[lights]]\nkind = \"point\"\nzzzzzz = 1\n".into(),
            ),
            ("[[objects]]", format!("{object}zzzzzz = 1\n")),
            (
                "an object's transform",
                format!("{object}transform = {{ zzzzzz = 1 }}\n"),
            ),
            (
                "an object's material",
                format!("{object}material = {{ zzzzzz = 1 }}\n"),
            ),
        ];
        assert_eq!(cases.len(), TABLES.len());
        for (table, text) in cases {
            let e = parse_scene(&text, Path::new("t.toml")).unwrap_err();
            let expected = format!("unknown key `zzzzzz` in {table} (valid keys: ");
            assert!(e.message.starts_with(&expected), "{table}: {e}");
        }
    }

    #[test]
    fn cull_back_faces_is_an_objects_switch() {
        let text = "[[objects]]\nmesh = \"builtin:cube\"\n[[objects]]\nmesh = \"builtin:cube\"\n\
                    cull_back_faces = true\n";
        let scene = parse_scene(text, Path::new("t.toml")).unwrap_or_else(|e| panic!("{e}"));
        let culls: Vec<bool> = scene.models.iter().map(|m| m.cull_back_faces).collect();
        assert_eq!(culls, [false, true]);
        let text = "[[objects]]\nmesh = \"builtin:cube\"\ncull_back_faces = 1\n";
        let e = parse_scene(text, Path::new("t.toml"))
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("t.toml:line 3, column 19: "), "{e}");
        assert!(e.contains("expected a boolean"), "{e}");
    }

    #[test]
    fn hints_for_values_and_keys() {
        let text = "[filter]\nkind = \"tnt\"\n[[objects]]\nmesh = \"builtin:cube\"\n";
        let e = parse_scene(text, Path::new("t.toml")).unwrap_err();
        assert_eq!(
            e.to_string(),
            "t.toml:[filter] kind: unknown value \"tnt\", expected one of \"box\", \"tent\", \
             \"center\"; did you mean \"tent\"?"
        );
        let text = "[[objects]]\nmesh = \"builtin:teapot\"\nsubdivison = 4\n";
        let e = parse_scene(text, Path::new("scene.toml")).unwrap_err();
        assert_eq!(
            e.to_string(),
            "scene.toml:line 3, column 1: unknown key `subdivison` in [[objects]]; did you \
             mean `subdivisions`?"
        );
    }
}
