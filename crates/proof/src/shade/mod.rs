//! The shading stage (§5): the illumination model, computed by a chain of light-source
//! processors.
//!
//! In: a list entry (object id, depth, interpolated normal or colour) at a pixel, and the
//! per-object LUTs (material). Out: the entry's linear RGB colour, clamped to `[0, 1]`.
//!
//! The model is `I = k_d·I_a + Σ_l [k_d·I_l·(N·L) + k_s·I_l·(N·H)^m]` with negative dot
//! products clamped to zero; the specular term is not gated by `N·L`, as the formula reads.
//! As in §5.2.1 it is evaluated as a pipeline of light-source processors, each computing
//! `I_{t+1} = k·I·(N·B)^m + I_t`: the ambient processor first, then per light a diffuse
//! processor (`B = L`, `m = 1`) and a specular one (`B = H`). The geometry processor uses
//! the same chain for Gouraud vertex colours and flat colours, so the math exists once.

pub mod fast_phong;
pub mod power;

use glam::{DMat4, DVec4, Vec3};

use crate::geometry::lut::{AttrKind, Luts};
use crate::geometry::FrameSetup;
use crate::opp::{Entry, SubpixelMask};
use crate::scene::{Light, Material, Projection, Scene, ShadingPosition, ShadingSettings};
use power::Power;

/// A light prepared for the light-source processors.
#[derive(Clone, Debug, PartialEq)]
pub enum PreparedLight {
    /// Unit vector towards the light.
    Directional {
        l: Vec3,
        intensity: Vec3,
    },
    Point {
        position: Vec3,
        intensity: Vec3,
    },
}

impl PreparedLight {
    /// At world point `p`, seen from direction `v`: the unit vector towards the light, the
    /// highlight vector `H = normalize(L + V)`, and the intensity.
    #[inline]
    pub fn at(&self, p: Vec3, v: Vec3) -> (Vec3, Vec3, Vec3) {
        let (l, intensity) = match *self {
            PreparedLight::Directional { l, intensity } => (l, intensity),
            PreparedLight::Point {
                position,
                intensity,
            } => ((position - p).normalize_or_zero(), intensity),
        };
        (l, (l + v).normalize_or_zero(), intensity)
    }
}

/// Everything the shading stage needs besides the entry and its LUT row.
#[derive(Clone, Debug)]
pub struct ShadingContext {
    pub settings: ShadingSettings,
    pub eye: Vec3,
    /// `Some(V)` when the viewer is at infinity (orthographic and `pixels` cameras always,
    /// perspective with `viewer_at_infinity`): `V` is then the same at every point.
    pub view_dir: Option<Vec3>,
    pub lights: Vec<PreparedLight>,
    /// Screen `(x, y)` in pixels and depth in `[0, 1]` back to world space.
    pub screen_to_world: DMat4,
}

impl ShadingContext {
    /// `world_to_screen` maps world space to homogeneous `(x_px, y_px, depth, 1)`.
    pub fn new(scene: &Scene, world_to_screen: DMat4) -> ShadingContext {
        let camera = &scene.camera;
        let back = (camera.eye - camera.target).normalize_or(Vec3::NEG_Z);
        let at_infinity = scene.shading.viewer_at_infinity
            || !matches!(camera.projection, Projection::Perspective { .. });
        let lights = scene
            .lights
            .iter()
            .map(|l| match *l {
                Light::Directional {
                    to_light,
                    intensity,
                } => PreparedLight::Directional {
                    l: to_light.normalize(),
                    intensity,
                },
                Light::Point {
                    position,
                    intensity,
                } => PreparedLight::Point {
                    position,
                    intensity,
                },
            })
            .collect();
        ShadingContext {
            settings: scene.shading.clone(),
            eye: camera.eye,
            view_dir: at_infinity.then_some(back),
            lights,
            screen_to_world: world_to_screen.inverse(),
        }
    }

    /// The world-space point seen at screen `(x, y)` at `depth`: the paper's light-source
    /// processors receive `x, y, z` (§5.2.2), and this is exact on the object's plane.
    pub fn world_position(&self, x: f32, y: f32, depth: f32) -> Vec3 {
        let p = self.screen_to_world * DVec4::new(x as f64, y as f64, depth as f64, 1.0);
        (p.truncate() / p.w).as_vec3()
    }
}

/// One light-source processor: `I_{t+1} = k·I·(N·B)^m + I_t`, with `N·B` clamped at zero.
/// `k·I` arrives premultiplied as `k_times_intensity`.
#[inline]
pub fn light_source_processor(
    acc: Vec3,
    k_times_intensity: Vec3,
    n_dot_b: f32,
    m: f32,
    power: &Power,
) -> Vec3 {
    let x = n_dot_b.max(0.0);
    // 0^m = 0 for m > 0 and k·0 + I = I (all terms are finite and non-negative), so a
    // surface turned away needs no power at all.
    if x == 0.0 && m > 0.0 {
        return acc;
    }
    k_times_intensity * power.pow(x, m) + acc
}

/// The illumination model at world point `p` with normal `n` (used as given: the caller
/// decides about normalisation), by the chain of light-source processors.
pub fn illuminate(
    ctx: &ShadingContext,
    material: &Material,
    power: &Power,
    p: Vec3,
    n: Vec3,
) -> Vec3 {
    let v = ctx
        .view_dir
        .unwrap_or_else(|| (ctx.eye - p).normalize_or_zero());
    let n = if ctx.settings.two_sided && n.dot(v) < 0.0 {
        -n
    } else {
        n
    };
    // Ambient processor: k_d · I_a + 0.
    let mut i = material.kd * ctx.settings.ambient;
    for light in &ctx.lights {
        let (l, h, intensity) = light.at(p, v);
        i = light_source_processor(i, material.kd * intensity, n.dot(l), 1.0, &Power::Exact);
        i = light_source_processor(i, material.ks * intensity, n.dot(h), material.m, power);
    }
    i
}

/// The colour of a list entry that the filter stage can see, with `mask` its subpixels:
/// evaluated at the pixel centre, or at the centroid of `mask` if the scene asks for it.
pub fn shade_visible(
    setup: &FrameSetup,
    entry: &Entry,
    mask: SubpixelMask,
    i: i32,
    j: i32,
) -> Vec3 {
    if setup.shading.settings.position == ShadingPosition::Centre
        || mask.is_full()
        || mask.is_empty()
    {
        return shade_entry(&setup.shading, &setup.luts, entry, i, j);
    }
    let (cx, cy) = mask_centroid(mask);
    let (x, y) = (i as f32 + cx, j as f32 + cy);
    let object = &setup.objects[entry.object.0 as usize];
    let at_centroid = Entry {
        depth: object.depth.eval(x, y),
        // A fast-Phong object's attribute is its colour, from its own quadratics.
        attr: match &object.fast_phong {
            Some(f) => f.colour_at_point(x, y),
            None => object.attr.map(|p| p.eval(x, y)),
        },
        ..*entry
    };
    shade_at(&setup.shading, &setup.luts, &at_centroid, x, y)
}

/// The mean position of a mask's subpixel centres within the pixel, in pixels.
pub fn mask_centroid(mask: SubpixelMask) -> (f32, f32) {
    let (mut sx, mut sy) = (0u32, 0u32);
    let mut bits = mask.0;
    while bits != 0 {
        let k = bits.trailing_zeros();
        sx += 2 * (k % 8) + 1;
        sy += 2 * (k / 8) + 1;
        bits &= bits - 1;
    }
    let n = mask.count() as f32 * 16.0;
    (sx as f32 / n, sy as f32 / n)
}

/// The colour of one list entry at pixel `(i, j)`, evaluated at the pixel centre.
pub fn shade_entry(ctx: &ShadingContext, luts: &Luts, entry: &Entry, i: i32, j: i32) -> Vec3 {
    shade_at(ctx, luts, entry, i as f32 + 0.5, j as f32 + 0.5)
}

/// The colour of an entry whose depth and attribute are those at screen point `(x, y)`.
fn shade_at(ctx: &ShadingContext, luts: &Luts, entry: &Entry, x: f32, y: f32) -> Vec3 {
    let lut = &luts.objects[entry.object.0 as usize];
    let attr = Vec3::from(entry.attr);
    let colour = match lut.attr {
        AttrKind::Colour => attr,
        AttrKind::Normal => {
            let material = &luts.materials[lut.material as usize];
            let power = &luts.powers[lut.material as usize];
            let p = ctx.world_position(x, y, entry.depth);
            let n = if ctx.settings.normalize {
                attr.normalize_or_zero()
            } else {
                attr
            };
            illuminate(ctx, material, power, p, n)
        }
    };
    colour.clamp(Vec3::ZERO, Vec3::ONE)
}
