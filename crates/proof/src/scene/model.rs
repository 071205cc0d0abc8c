//! The validated scene: camera, lights, shading and filter settings, and the models to draw.
//!
//! In: built by [`crate::scene::file`] from a TOML scene or a bare mesh file (or by hand, in
//! tests and by library users). Out: everything the geometry processor needs for a frame.
//! Every value here has been checked: sizes are positive, vectors finite, enums known.

use glam::{Mat4, Vec3};

/// The image to produce.
#[derive(Clone, Debug, PartialEq)]
pub struct ImageSettings {
    pub width: u32,
    pub height: u32,
    /// Linear RGB of subpixels no object covers.
    pub background: Vec3,
    pub encoding: Encoding,
}

/// How linear colour becomes 8-bit PNG values.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Encoding {
    /// `round(clamp(c, 0, 1) · 255)`: the values the peer renderer writes.
    Linear,
    /// The sRGB transfer curve, for viewing.
    Srgb,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Projection {
    /// OpenGL-style perspective; the full vertical angle in degrees.
    Perspective { fov_y_deg: f32 },
    /// Orthographic; the visible height in world units.
    Orthographic { height: f32 },
    /// World `x, y` are pixel coordinates (y down) and `z ∈ [0, 1]` is depth: for tests.
    Pixels,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Camera {
    pub projection: Projection,
    pub eye: Vec3,
    pub target: Vec3,
    pub up: Vec3,
    pub near: f32,
    pub far: f32,
}

/// The shading algorithms of §5.1.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ShadingModel {
    /// Colour = `k_d`: for tests.
    Unlit,
    /// One colour per object, the illumination model at its centroid with the face normal.
    Flat,
    /// Vertex colours from the geometry processor, interpolated by the object processors.
    Gouraud,
    /// Normals interpolated by the object processors; the model evaluated per list entry.
    Phong,
    /// Bishop & Weimer's second-order Taylor form of the model, evaluated by the object
    /// processors themselves ([`crate::shade::fast_phong`]).
    FastPhong,
}

impl ShadingModel {
    pub const ALL: [ShadingModel; 5] = [
        ShadingModel::Unlit,
        ShadingModel::Flat,
        ShadingModel::Gouraud,
        ShadingModel::Phong,
        ShadingModel::FastPhong,
    ];

    pub fn name(self) -> &'static str {
        match self {
            ShadingModel::Unlit => "unlit",
            ShadingModel::Flat => "flat",
            ShadingModel::Gouraud => "gouraud",
            ShadingModel::Phong => "phong",
            ShadingModel::FastPhong => "fast-phong",
        }
    }
}

/// How the light-source processors raise `N·B` to the power `m` (§5.2.2).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PowerMode {
    Exact,
    /// A look-up table of this many entries over `x ∈ [0, 1]`, linearly interpolated.
    Table(u32),
}

#[derive(Clone, Debug, PartialEq)]
pub struct ShadingSettings {
    pub model: ShadingModel,
    /// Renormalise the interpolated normal (false: the appendix experiment).
    pub normalize: bool,
    /// `I_a`.
    pub ambient: Vec3,
    /// Flip normals that face away from the viewer.
    pub two_sided: bool,
    /// Put the viewer at infinity, so `V` and, for directional lights, `H` are constant (§5.2.2).
    pub viewer_at_infinity: bool,
    pub power: PowerMode,
    /// Where a partial entry's attributes are evaluated.
    pub position: ShadingPosition,
}

/// Where the shading stage evaluates a list entry (beyond the paper, which shades at the
/// pixel centre).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ShadingPosition {
    /// The pixel centre, as the OPP interpolates it (§4.1). For an entry that covers the
    /// pixel only partly the centre may lie outside the object: its normal is extrapolated.
    Centre,
    /// The centroid of the subpixels the entry covers: always inside (or on) the object.
    Centroid,
}

impl ShadingPosition {
    pub fn name(self) -> &'static str {
        match self {
            ShadingPosition::Centre => "centre",
            ShadingPosition::Centroid => "centroid",
        }
    }
}

/// The filter stage's filter (§6).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum FilterKind {
    /// The pixel's 64 subpixels, equal weights.
    Box,
    /// A 2×2-pixel footprint centred on the pixel (16×16 subpixels), bilinear weights.
    Tent,
    /// The subpixel nearest the pixel centre alone: no anti-aliasing.
    Center,
}

impl FilterKind {
    pub const ALL: [FilterKind; 3] = [FilterKind::Box, FilterKind::Tent, FilterKind::Center];

    pub fn name(self) -> &'static str {
        match self {
            FilterKind::Box => "box",
            FilterKind::Tent => "tent",
            FilterKind::Center => "center",
        }
    }
}

/// The coverage classifier of the primitive processor (§4.5).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ClassifierKind {
    /// The paper's: the triangle grown by half the pixel diagonal, tested at the pixel centre.
    Grown,
    /// Per-edge tests against the pixel's subpixel-centre box, plus the bounding box.
    Refined,
    /// The class read from the exact subpixel mask: the yardstick.
    Exact,
}

impl ClassifierKind {
    pub const ALL: [ClassifierKind; 3] = [
        ClassifierKind::Grown,
        ClassifierKind::Refined,
        ClassifierKind::Exact,
    ];

    pub fn name(self) -> &'static str {
        match self {
            ClassifierKind::Grown => "grown",
            ClassifierKind::Refined => "refined",
            ClassifierKind::Exact => "exact",
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub enum Light {
    /// `to_light`: world-space direction from the surface towards the light (not normalised).
    Directional { to_light: Vec3, intensity: Vec3 },
    /// No distance attenuation.
    Point { position: Vec3, intensity: Vec3 },
}

#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    /// Diffuse reflectance, linear RGB.
    pub kd: Vec3,
    /// Specular reflectance (white highlight).
    pub ks: f32,
    /// Glossiness exponent.
    pub m: f32,
    /// 1 = opaque; below 1 the object is transparent and composited by the filter stage.
    pub opacity: f32,
}

impl Default for Material {
    /// The llvmpipe peer's defaults for an object with only `kd` given (grey here).
    fn default() -> Self {
        Material {
            kd: Vec3::splat(0.8),
            ks: 0.0,
            m: 1.0,
            opacity: 1.0,
        }
    }
}

/// One entry of the scene's `[[objects]]` table: a mesh that contributes many objects
/// (primitives) to the frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Model {
    /// For messages: the mesh path or `builtin:NAME` or `objects[i]`.
    pub name: String,
    pub mesh: super::Mesh,
    /// Model-to-world transform.
    pub transform: Mat4,
    pub material: Material,
    /// Width of the model's line segments, in pixels.
    pub width_px: f32,
    /// Whether the geometry processor drops the model's triangles that face away from the
    /// viewer: those whose corners run clockwise on the screen, as OpenGL's default culls
    /// (a mesh's outside runs counter-clockwise; a mirroring transform turns it over, so
    /// that the front is culled, as in OpenGL). For closed meshes, whose far side the near
    /// side hides; off by default, since the paper's lists hold every primitive.
    pub cull_back_faces: bool,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Scene {
    pub image: ImageSettings,
    pub camera: Camera,
    pub shading: ShadingSettings,
    pub filter: FilterKind,
    /// Resolve visibility per subpixel from each entry's depth plane (beyond the paper,
    /// which resolves it per pixel and so aliases where surfaces intersect).
    pub intersection_aa: bool,
    pub classifier: ClassifierKind,
    pub lights: Vec<Light>,
    pub models: Vec<Model>,
}

impl Scene {
    /// World-space bounding box of all models' vertices (finite ones only), if any.
    pub fn bounds(&self) -> Option<(Vec3, Vec3)> {
        let mut lo = Vec3::splat(f32::INFINITY);
        let mut hi = Vec3::splat(f32::NEG_INFINITY);
        for model in &self.models {
            for &p in &model.mesh.positions {
                let w = model.transform.transform_point3(p);
                if w.is_finite() {
                    lo = lo.min(w);
                    hi = hi.max(w);
                }
            }
        }
        (lo.x <= hi.x).then_some((lo, hi))
    }

    /// Number of triangles and line segments over all models.
    pub fn primitive_count(&self) -> usize {
        self.models
            .iter()
            .map(|m| m.mesh.triangles.len() + m.mesh.lines.len())
            .sum()
    }
}
