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
use crate::opp::Entry;
use crate::scene::{Light, Material, Projection, Scene, ShadingSettings};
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
    k_times_intensity * power.pow(n_dot_b.max(0.0), m) + acc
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
        let (l, intensity) = match *light {
            PreparedLight::Directional { l, intensity } => (l, intensity),
            PreparedLight::Point {
                position,
                intensity,
            } => ((position - p).normalize_or_zero(), intensity),
        };
        let h = (l + v).normalize_or_zero();
        i = light_source_processor(i, material.kd * intensity, n.dot(l), 1.0, &Power::Exact);
        i = light_source_processor(i, material.ks * intensity, n.dot(h), material.m, power);
    }
    i
}

/// The colour of one list entry at pixel `(i, j)`.
pub fn shade_entry(ctx: &ShadingContext, luts: &Luts, entry: &Entry, i: i32, j: i32) -> Vec3 {
    let lut = &luts.objects[entry.object.0 as usize];
    let attr = Vec3::from(entry.attr);
    let colour = match lut.attr {
        AttrKind::Colour => attr,
        AttrKind::Normal => {
            let material = &luts.materials[lut.material as usize];
            let power = &luts.powers[lut.material as usize];
            let p = ctx.world_position(i as f32 + 0.5, j as f32 + 0.5, entry.depth);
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
