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
//!
//! **Batches.** The stage works on a batch of entries held as a structure of arrays:
//! [`shade_pixels`] shades a tile's visible entries [`BATCH`] at a time, and a single entry
//! ([`shade_visible`], [`illuminate`]) is a batch of one. Each step of the chain is a loop
//! over the lanes of one scalar function (world position, `V`, `H`, a light-source
//! processor), which the compiler vectorises, for the widest [`VectorUnit`] the CPU has
//! (16-lane AVX-512 or 8-lane AVX2, chosen at run time);
//! IEEE-754 add, multiply, divide and square root are exactly rounded and no step is fused
//! or reordered, so every lane gives the bits the scalar function gives. `x^m` is glibc's
//! `powf` written out ([`power::powf`]), run over the lanes in a loop of its own (lanes off
//! its main path call `f32::powf`), and a batch of [`BATCH`] leaves out the
//! specular terms too small to change the colour's bits (see `negligible_specular`); the
//! batch of one raises every term, so the renderer and `frame_from_lists` (the
//! simulator's frame) compare the two. Fast-Phong lanes take each light's inputs from their
//! object's quadratics ([`fast_phong::FastPhongSetup::light_inputs_at`]) instead of from a
//! normal, and then run the same processors.

pub mod fast_phong;
pub mod power;

use glam::{DMat4, DVec4, Vec3};

use crate::geometry::lut::{AttrKind, Luts, ObjectLut};
use crate::geometry::FrameSetup;
use crate::opp::{pixel_centre, Entry, PixelRect, ShadingEntry, SubpixelMask};
use crate::scene::{
    Light, Material, Projection, Scene, ShadingModel, ShadingPosition, ShadingSettings,
};
use fast_phong::FastPhongSetup;
use power::Power;

/// Entries per batch of [`shade_pixels`].
pub const BATCH: usize = 64;

use crate::vector_unit::Lanes3;
/// The vector units a batch runs on (chosen at run time, the widest the CPU has).
pub use crate::vector_unit::VectorUnit;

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
    pub fn intensity(&self) -> Vec3 {
        match *self {
            PreparedLight::Directional { intensity, .. }
            | PreparedLight::Point { intensity, .. } => intensity,
        }
    }

    /// The unit vector from world point `p` towards the light.
    #[inline]
    pub fn to_light(&self, p: Vec3) -> Vec3 {
        match *self {
            PreparedLight::Directional { l, .. } => l,
            PreparedLight::Point { position, .. } => towards(position, p),
        }
    }

    /// At world point `p`, seen from direction `v`: the unit vector towards the light, the
    /// highlight vector `H = normalize(L + V)`, and the intensity.
    #[inline]
    pub fn at(&self, p: Vec3, v: Vec3) -> (Vec3, Vec3, Vec3) {
        let l = self.to_light(p);
        (l, highlight(l, v), self.intensity())
    }
}

/// The unit vector from `p` towards `target` (zero if they coincide).
#[inline]
fn towards(target: Vec3, p: Vec3) -> Vec3 {
    (target - p).normalize_or_zero()
}

/// The highlight vector `H = normalize(L + V)`.
#[inline]
pub fn highlight(l: Vec3, v: Vec3) -> Vec3 {
    (l + v).normalize_or_zero()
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
    #[inline]
    pub fn world_position(&self, x: f32, y: f32, depth: f32) -> Vec3 {
        let p = self.screen_to_world * DVec4::new(x as f64, y as f64, depth as f64, 1.0);
        (p.truncate() / p.w).as_vec3()
    }

    /// Whether the light-source processors need each point's world position: for `V`
    /// unless the viewer is at infinity, and for `L` of a point light. Else the shading
    /// batch skips the transform back to world space.
    #[inline]
    pub fn needs_positions(&self) -> bool {
        self.view_dir.is_none()
            || self
                .lights
                .iter()
                .any(|l| matches!(l, PreparedLight::Point { .. }))
    }

    /// The unit vector from world point `p` towards the viewer, `V`.
    #[inline]
    pub fn view_at(&self, p: Vec3) -> Vec3 {
        self.view_dir.unwrap_or_else(|| towards(self.eye, p))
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
    if adds_nothing(x, m) {
        return acc;
    }
    add_term(acc, k_times_intensity, power.pow(x, m))
}

/// Whether a light-source processor with clamped input `x` leaves its input as it is:
/// `0^m = 0` for `m > 0` and `k·0 + I = I` (all terms are finite and non-negative), so a
/// surface turned away needs no power at all.
#[inline]
fn adds_nothing(x: f32, m: f32) -> bool {
    // `&`, not `&&`: no branch, so that a loop over lanes can select instead.
    (x == 0.0) & (m > 0.0)
}

/// A bit per lane of `x` (at most 64) where `test` holds, found eight lanes at a time so
/// that the compiler can compare them side by side.
#[inline(always)]
fn lanes_where(x: &[f32], test: impl Fn(f32) -> bool) -> u64 {
    debug_assert!(x.len() <= 64, "{} lanes for a 64-bit mask", x.len());
    let mut bits = 0u64;
    let mut groups = x.chunks_exact(8);
    for (g, group) in groups.by_ref().enumerate() {
        let group: &[f32; 8] = group.try_into().unwrap();
        let mut byte = 0u8;
        for (i, &x) in group.iter().enumerate() {
            byte |= u8::from(test(x)) << i;
        }
        bits |= u64::from(byte) << (8 * g);
    }
    let at = x.len() - groups.remainder().len();
    for (i, &x) in groups.remainder().iter().enumerate() {
        bits |= u64::from(test(x)) << (at + i);
    }
    bits
}

/// The light-source processor's sum, once `x^m` is known.
#[inline]
fn add_term(acc: Vec3, k_times_intensity: Vec3, x_pow_m: f32) -> Vec3 {
    k_times_intensity * x_pow_m + acc
}

/// Per material and light, the [`negligible_specular`] `N·H`, computed when first asked;
/// or never anything, which raises every specular term to the power.
struct Negligible {
    /// `[material * lights + light]`, NaN until computed.
    table: Vec<f32>,
    lights: usize,
}

impl Negligible {
    fn new(materials: usize, lights: usize) -> Negligible {
        Negligible {
            table: vec![f32::NAN; materials * lights],
            lights,
        }
    }

    fn never() -> Negligible {
        Negligible {
            table: Vec::new(),
            lights: 0,
        }
    }

    /// The value for `material` and `light`, from `compute` the first time; `-1` (no
    /// `N·H` is that small) if the table keeps none.
    #[inline]
    fn get(&mut self, material: u32, light: usize, compute: impl FnOnce() -> f32) -> f32 {
        match self.table.get_mut(material as usize * self.lights + light) {
            Some(t) if t.is_nan() => {
                *t = compute();
                *t
            }
            Some(t) => *t,
            None => -1.0,
        }
    }
}

/// The largest `x` (`-1` if none) at or below which light `light`'s specular processor
/// cannot change the sum it adds to, for a material `k_d`, `k_s`, `m` with exact powers:
/// there `0` may stand in for `x^m` and `powf` need not be called.
///
/// Why. Every term of the chain is `≥ 0` (`k_d`, `k_s`, the intensities are, `x` is
/// clamped, `x^m ≥ 0`), and rounding is monotone, so the running sum `I_t` of each
/// component never falls below the ambient term `a = k_d·I_a` (a NaN stays NaN either
/// way). Let `h` be half the gap from `a` to the next `f32` up: a sum `I ≥ a` gains nothing
/// from any `t < h`, as `h ≤` half its own gap and `I + t` rounds back to `I`, exactly as
/// `I + k·0` does. `powf` is assumed within a factor 2 of `x^m` (glibc's error is below
/// one ulp, `2^-23` relative), plus one subnormal step: `powf(x, m) ≤ 2·T^m + 2^-149`
/// for all `x ≤ T`. `T` is chosen (and checked in `f64`, with slack for `f64`'s own
/// rounding) so that `k·(2·T^m + 2^-149) ≤ h/2` for each component; then the rounded
/// term `fl(k·powf(x, m)) ≤ h/2 < h`. Anything unusual (a table power, `m ≤ 0`, a sum
/// that may start below `2^-100`, a non-finite or negative factor) gets `-1`.
fn negligible_specular(
    ctx: &ShadingContext,
    power: &Power,
    kd: Vec3,
    ks: f32,
    m: f32,
    light: usize,
) -> f32 {
    const NEVER: f32 = -1.0;
    let intensity = ctx.lights[light].intensity();
    let non_negative = |v: Vec3| v.is_finite() && v.min_element() >= 0.0;
    if *power != Power::Exact
        || !(m.is_finite() && m > 0.0)
        || !ctx
            .lights
            .iter()
            .all(|l| non_negative(kd * l.intensity()) && non_negative(ks * l.intensity()))
    {
        return NEVER;
    }
    let (floor, k) = (kd * ctx.settings.ambient, ks * intensity);
    let mut limit = f64::INFINITY;
    for c in 0..3 {
        let a = floor[c];
        let next = f32::from_bits(a.to_bits() + 1);
        if !(a >= 2f32.powi(-100) && next.is_finite()) {
            return NEVER;
        }
        let h = (next - a) as f64 / 2.0;
        if k[c] > 0.0 {
            limit = limit.min(h / 2.0 / k[c] as f64);
        }
    }
    let tiny = 2f64.powi(-149);
    if !limit.is_finite() || limit <= tiny {
        return NEVER;
    }
    // At most 1: the assumption is checked there (and `N·H ≤ 1` for unit vectors).
    let t = (((limit - tiny) / 4.0).powf(1.0 / m as f64) as f32).min(1.0);
    let bound = 2.0 * (t as f64).powf(m as f64) * (1.0 + 1e-6) + tiny;
    if t.is_finite() && bound <= limit {
        t
    } else {
        NEVER
    }
}

/// `negligible` for light `light`: the [`negligible_specular`] `N·H` of a material,
/// computed once per material and light.
fn negligible_of<'a>(
    negligible: &'a mut Negligible,
    ctx: &'a ShadingContext,
    powers: &'a [Power],
    light: usize,
) -> impl FnMut(u32, Vec3, f32, f32) -> f32 + 'a {
    move |material, kd, ks, m| {
        negligible.get(material, light, || {
            negligible_specular(ctx, &powers[material as usize], kd, ks, m, light)
        })
    }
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
    let mut batch = Batch::<1>::default();
    batch.push_lane(p, n, material, 0);
    batch.illuminate(ctx, std::slice::from_ref(power), &mut Negligible::never());
    batch.acc.get(0)
}

/// [`illuminate`] of each `(p, n)` of `points`, all of one material, into `out`, [`BATCH`]
/// at a time: the same colours, side by side in vector lanes, with the negligible specular
/// terms left out (as the shading stage's batches do).
pub fn illuminate_all(
    ctx: &ShadingContext,
    material: &Material,
    power: &Power,
    points: &[(Vec3, Vec3)],
    out: &mut Vec<Vec3>,
) {
    out.clear();
    let powers = std::slice::from_ref(power);
    let mut negligible = Negligible::new(1, ctx.lights.len());
    let mut batch = Batch::<BATCH>::default();
    for chunk in points.chunks(BATCH) {
        batch.len = 0;
        for &(p, n) in chunk {
            batch.push_lane(p, n, material, 0);
        }
        // Lanes past `len` keep the last batch's values, which nobody reads.
        batch.illuminate(ctx, powers, &mut negligible);
        out.extend((0..chunk.len()).map(|k| batch.acc.get(k)));
    }
}

/// The normal a two-sided scene's model uses with viewing direction `v`: `-n` where `n`
/// faces away from the viewer. Negation is a flip of the sign bits, and taken so, the
/// lanes turned away are an `xor`, not a select of `n` written back where `n` came from,
/// which LLVM would make a masked store (microcoded, and slow on AMD's Zen).
#[inline(always)]
fn turned_towards(n: Vec3, v: Vec3) -> Vec3 {
    let sign = ((n.dot(v) < 0.0) as u32) << 31;
    let flip = |c: f32| f32::from_bits(c.to_bits() ^ sign);
    Vec3::new(flip(n.x), flip(n.y), flip(n.z))
}

/// Whether `apart(k)` is zero for every lane `k` below `len` of `N`: folded over all `N`
/// lanes without an early exit, so that it is a few vector steps rather than a compare and
/// branch per lane.
#[inline(always)]
fn zero_in_lanes<const N: usize>(len: usize, apart: impl Fn(usize) -> usize) -> bool {
    (0..N).fold(0, |d, k| d | if k < len { apart(k) } else { 0 }) == 0
}

/// `if c { a } else { b }` without a branch, so that a loop over lanes vectorises.
#[inline(always)]
fn select(c: bool, a: Vec3, b: Vec3) -> Vec3 {
    let mask = (c as u32).wrapping_neg();
    let pick = |a: f32, b: f32| f32::from_bits((a.to_bits() & mask) | (b.to_bits() & !mask));
    Vec3::new(pick(a.x, b.x), pick(a.y, b.y), pick(a.z, b.z))
}

/// Up to `N` entries in the light-source processors, lane by lane.
struct Batch<const N: usize> {
    len: usize,
    /// Screen `(x, y, depth)` when pushed (only the depth where the lanes are [at their
    /// pixels' centres](Batch::at_centres)), then the world position (left as it was pushed
    /// where no processor needs it: [`ShadingContext::needs_positions`]).
    p: Lanes3<Vec3, N>,
    /// The normal: as interpolated when pushed, then as the model uses it.
    n: Lanes3<Vec3, N>,
    /// `V`, towards the viewer.
    v: Lanes3<Vec3, N>,
    /// The material: `k_d`, `k_s`, `m`, and which of the powers raises to `m` (lanes with
    /// the same `material` have the same `m`).
    kd: Lanes3<Vec3, N>,
    ks: [f32; N],
    m: [f32; N],
    material: [u32; N],
    /// Whether the first `len` lanes are all of one material, as [`Batch::fill_materials`]
    /// found (most batches are): the specular processors then take them as one run. Left
    /// `false` where that has not run, the specular processors count the runs themselves.
    one_material: bool,
    /// The light-source processors' running sum `I_t`.
    acc: Lanes3<Vec3, N>,
    /// A specular processor's clamped `N·H`, and `(N·H)^m` where it is needed.
    x: [f32; N],
    x_pow_m: [f32; N],
    /// The slot each lane's colour goes to.
    slot: [usize; N],
    /// Whether every lane's screen point is its pixel's centre, the pixel given in `pixel`:
    /// `p`'s `x` and `y` are then formed when the batch runs, in vector lanes (the same
    /// [`pixel_centre`]; one by one, as each entry was pushed, the conversions were 0.6 %
    /// of a fine teapot frame's instructions).
    at_centres: bool,
    pixel: ([i32; N], [i32; N]),
    /// Per light, the inputs of its processors where they come ready (fast Phong), not from
    /// the normals: empty otherwise.
    given: Vec<LightInputs<N>>,
    /// What the batch runs on (which the CPU must have, else the portable unit serves): its
    /// lanes' steps ([`Stage::flush`]) and its specular powers ([`Power::pow_lanes`]).
    unit: VectorUnit,
}

/// One light's processors' inputs for the lanes of a [`Batch`]: `N·L` and (before it is
/// clamped) `N·H`.
#[derive(Clone, Copy)]
struct LightInputs<const N: usize> {
    diffuse: [f32; N],
    specular: [f32; N],
}

impl<const N: usize> Default for Batch<N> {
    fn default() -> Self {
        Batch {
            len: 0,
            p: Lanes3::default(),
            n: Lanes3::default(),
            v: Lanes3::default(),
            kd: Lanes3::default(),
            ks: [0.0; N],
            m: [0.0; N],
            material: [0; N],
            one_material: false,
            acc: Lanes3::default(),
            x: [0.0; N],
            x_pow_m: [0.0; N],
            slot: [0; N],
            at_centres: false,
            pixel: ([0; N], [0; N]),
            given: Vec::new(),
            unit: VectorUnit::best(),
        }
    }
}

impl<const N: usize> Batch<N> {
    /// A lane is a bit of a `u64` where the specular processors pick the lanes to raise.
    const FITS: () = assert!(N <= 64);

    /// A lane of `material`, which is `index` in the LUTs' materials.
    fn push_lane(&mut self, p: Vec3, n: Vec3, material: &Material, index: u32) {
        let k = self.len;
        self.push_lane_of(p, n, index);
        self.set_material(k, material);
    }

    /// A lane whose material is `index` in the LUTs' materials: its `k_d`, `k_s` and `m`
    /// are filled in for the whole batch by [`Batch::fill_materials`] before it runs.
    #[inline(always)]
    fn push_lane_of(&mut self, p: Vec3, n: Vec3, index: u32) {
        let () = Self::FITS;
        let k = self.len;
        self.p.set(k, p);
        self.n.set(k, n);
        self.material[k] = index;
        self.len += 1;
    }

    /// Every lane's `k_d`, `k_s` and `m` from `materials` by its material's index. Lanes
    /// past `len` take the first lane's, so that a batch of one material (most are) is one
    /// material broadcast, not a lookup per lane.
    #[inline(always)]
    fn fill_materials(&mut self, materials: &[Material]) {
        if self.len == 0 {
            return;
        }
        let len = self.len.min(N);
        let first = self.material[0];
        self.one_material = zero_in_lanes::<N>(len, |k| (self.material[k] ^ first) as usize);
        if self.one_material {
            let material = &materials[first as usize];
            (0..N).for_each(|k| self.set_material(k, material));
            return;
        }
        for k in 0..N {
            let index = self.material[if k < len { k } else { 0 }];
            self.set_material(k, &materials[index as usize]);
        }
    }

    #[inline(always)]
    fn set_material(&mut self, k: usize, material: &Material) {
        self.kd.set(k, material.kd);
        self.ks[k] = material.ks;
        self.m[k] = material.m;
    }

    /// Runs the chain of light-source processors on every lane: world positions and
    /// normals in `p` and `n`, colours (unclamped) out in `acc`. `powers` is indexed by
    /// the lanes' `material`.
    #[inline(always)]
    fn illuminate(&mut self, ctx: &ShadingContext, powers: &[Power], negligible: &mut Negligible) {
        // The vector steps run over all `N` lanes, a fixed count the compiler vectorises
        // without bounds checks; lanes past `len` hold stale values nobody reads.
        match ctx.view_dir {
            Some(v) => (0..N).for_each(|k| self.v.set(k, v)),
            None => (0..N).for_each(|k| self.v.set(k, towards(ctx.eye, self.p.get(k)))),
        }
        if ctx.settings.two_sided {
            for k in 0..N {
                self.n.set(k, turned_towards(self.n.get(k), self.v.get(k)));
            }
        }
        self.ambient(ctx);
        for (index, light) in ctx.lights.iter().enumerate() {
            let mut negligible = negligible_of(negligible, ctx, powers, index);
            match *light {
                PreparedLight::Directional { l, intensity } => match ctx.view_dir {
                    // The viewer at infinity (§5.2.2): `H` is the same at every point, so
                    // it is formed once, from the same `L` and `V` every lane holds.
                    Some(v) => {
                        let h = highlight(l, v);
                        let inputs = Self::phong_inputs(|_| l, |_, _| h);
                        self.light(powers, intensity, inputs, &mut negligible)
                    }
                    None => {
                        let inputs = Self::phong_inputs(|_| l, highlight);
                        self.light(powers, intensity, inputs, &mut negligible)
                    }
                },
                PreparedLight::Point {
                    position,
                    intensity,
                } => self.light(
                    powers,
                    intensity,
                    Self::phong_inputs(|p| towards(position, p), highlight),
                    &mut negligible,
                ),
            }
        }
    }

    /// The ambient processor on every lane: `k_d · I_a + 0`, the chain's first sum.
    #[inline(always)]
    fn ambient(&mut self, ctx: &ShadingContext) {
        for k in 0..N {
            self.acc.set(k, self.kd.get(k) * ctx.settings.ambient);
        }
    }

    /// [`Batch::illuminate`] for lanes whose processors' inputs are [given](Batch::given):
    /// the ambient processor and each light's two, on every lane.
    #[inline(always)]
    fn illuminate_given(
        &mut self,
        ctx: &ShadingContext,
        powers: &[Power],
        negligible: &mut Negligible,
    ) {
        self.ambient(ctx);
        for (index, light) in ctx.lights.iter().enumerate() {
            let mut negligible = negligible_of(negligible, ctx, powers, index);
            let given = |b: &Self, k: usize| {
                let inputs = &b.given[index];
                (inputs.diffuse[k], inputs.specular[k])
            };
            self.light(powers, light.intensity(), given, &mut negligible);
        }
    }

    /// A Phong lane's processors' inputs, `N·L` and `N·H`: `to_light` is
    /// [`PreparedLight::to_light`], matched once for the batch, and `highlight_of(L, V)` is
    /// [`highlight`], or its value where that is the same for every lane.
    #[inline(always)]
    fn phong_inputs(
        to_light: impl Fn(Vec3) -> Vec3,
        highlight_of: impl Fn(Vec3, Vec3) -> Vec3,
    ) -> impl Fn(&Self, usize) -> (f32, f32) {
        move |b, k| {
            let (n, l) = (b.n.get(k), to_light(b.p.get(k)));
            (n.dot(l), n.dot(highlight_of(l, b.v.get(k))))
        }
    }

    /// One light's diffuse and specular processors on every lane, whose inputs (`N·L` and
    /// `N·H`) for lane `k` are `inputs(self, k)`.
    #[inline(always)]
    fn light(
        &mut self,
        powers: &[Power],
        intensity: Vec3,
        inputs: impl Fn(&Self, usize) -> (f32, f32),
        negligible: &mut impl FnMut(u32, Vec3, f32, f32) -> f32,
    ) {
        // The diffuse sums go to their own lanes, and the specular step writes them back:
        // a lane whose term adds nothing keeps its sum, and were that written over the
        // very lanes it came from, LLVM would make it a masked store, microcoded and slow
        // on AMD's Zen (17 % of a teapot frame in `flush` on a Zen 1, against 8 % on Intel).
        let mut diffused = Lanes3::<Vec3, N>::default();
        for k in 0..N {
            let (n_dot_l, n_dot_h) = inputs(self, k);
            let kd = self.kd.get(k) * intensity;
            let acc = light_source_processor(self.acc.get(k), kd, n_dot_l, 1.0, &Power::Exact);
            diffused.set(k, acc);
            self.x[k] = n_dot_h.max(0.0);
        }
        // The specular processors' powers: one call per lane, independent of each other,
        // over runs of lanes with one material (usually the whole batch), so that which
        // power and which `m` is decided once per run. At or below the run's negligible
        // `N·H` the term cannot change the sum, and `0` stands in for `x^m`.
        let len = self.len.min(N);
        let mut k = 0;
        while k < len {
            let material = self.material[k];
            let run = if self.one_material {
                len
            } else {
                k + self.material[k..len]
                    .iter()
                    .take_while(|&&i| i == material)
                    .count()
            };
            let (power, m) = (&powers[material as usize], self.m[k]);
            let negligible = negligible(material, self.kd.get(k), self.ks[k], m);
            // One bit per lane that needs the power, so that the calls follow each other.
            let needs = |x: f32| !adds_nothing(x, m) & (x > negligible);
            let (x, out) = (&self.x[k..run], &mut self.x_pow_m[k..run]);
            let needed = lanes_where(x, needs);
            power.pow_lanes(self.unit, x, m, needed, out);
            k = run;
        }
        for k in 0..N {
            let acc = diffused.get(k);
            let sum = add_term(acc, self.ks[k] * intensity, self.x_pow_m[k]);
            self.acc
                .set(k, select(adds_nothing(self.x[k], self.m[k]), acc, sum));
        }
    }
}

/// The colour of a list entry that the filter stage can see, with `mask` its subpixels:
/// evaluated at the pixel centre, or at the centroid of `mask` if the scene asks for it.
pub fn shade_visible(
    setup: &FrameSetup,
    entry: &ShadingEntry,
    mask: SubpixelMask,
    i: i32,
    j: i32,
) -> Vec3 {
    let mut colour = [Vec3::ZERO];
    let mut stage = Stage::<1>::of_frame(setup);
    stage.shade_visible(setup, entry, mask, i, j, 0, &mut colour);
    stage.flush(&mut colour);
    colour[0]
}

/// [`shade_visible`] for every visible entry of the pixels of `rect`, in batches of
/// [`BATCH`]: pixel `p` (row-major in `rect`) sees `visible[start[p]..start[p + 1]]`, and
/// `colours` becomes the colour of each entry of `visible`.
pub fn shade_pixels(
    setup: &FrameSetup,
    rect: PixelRect,
    visible: &[(ShadingEntry, SubpixelMask)],
    start: &[usize],
    colours: &mut Vec<Vec3>,
) {
    shade_pixels_on(VectorUnit::best(), setup, rect, visible, start, colours)
}

/// [`shade_pixels`] on the vector unit `unit`, which the CPU must have (else the portable
/// one serves): the same colours on every unit.
pub fn shade_pixels_on(
    unit: VectorUnit,
    setup: &FrameSetup,
    rect: PixelRect,
    visible: &[(ShadingEntry, SubpixelMask)],
    start: &[usize],
    colours: &mut Vec<Vec3>,
) {
    // Every entry's colour is written below, so the buffer is not cleared and zeroed first:
    // `resize` cuts it or zeroes only what it grows by, and the last tile's colours are
    // overwritten (zeroing was 0.3 M instructions a fine teapot frame).
    colours.resize(visible.len(), Vec3::ZERO);
    if visible.is_empty() {
        return;
    }
    let mut stage = Stage::<BATCH>::of_frame(setup);
    stage.batch.unit = unit;
    let w = (rect.x1 - rect.x0).max(0) as u32;
    debug_assert!(
        start.len() == rect.area() as usize + 1
            && start[0] == 0
            && start[start.len() - 1] == visible.len(),
        "the starts of every pixel of the rectangle, and the end"
    );
    // Each entry's pixel, so that the entries are shaded in one loop: a loop over pixels
    // and one over each pixel's few entries inside it leave the inner loop at a different
    // count at nearly every pixel, which branch prediction cannot follow. Every pixel `p`
    // but the first adds a mark at `start[p]`, where its entries would begin (several at
    // one entry when pixels before it have none; none at all past the last entry): the
    // running count of marks at an entry is then the number of pixels `p ≥ 1` with
    // `start[p]` at or before it, which is its own pixel (`start` does not decrease).
    // The buffer is taken out of the thread's slot and put back, not used in a closure
    // there: the loop below is the stage's hot loop, and in a closure the stage no longer
    // stays in registers (the shading column +15 %).
    let mut marks = MARKS.take();
    marks.clear();
    marks.resize(visible.len(), 0);
    for &first in &start[1..start.len() - 1] {
        if let Some(mark) = marks.get_mut(first) {
            *mark += 1;
        }
    }
    let pixels = PixelsOfEntries {
        x0: rect.x0,
        y0: rect.y0,
        width: w,
        marks: &marks,
    };
    if !stage.fast_phong && setup.shading.settings.position == ShadingPosition::Centre {
        stage.shade_at_centres(visible, pixels, colours);
    } else {
        pixels.each(|slot, i, j| {
            let (entry, mask) = &visible[slot];
            stage.shade_visible(setup, entry, *mask, i, j, slot, colours);
        });
    }
    MARKS.set(marks);
    stage.flush(colours);
}

/// Where each of a run of visible entries lies: entry `slot`'s pixel is the number of
/// marks at or before it (see [`shade_pixels_on`]), row-major in a rectangle of `width`
/// from `(x0, y0)`.
#[derive(Clone, Copy)]
struct PixelsOfEntries<'a> {
    x0: i32,
    y0: i32,
    width: u32,
    marks: &'a [u32],
}

impl PixelsOfEntries<'_> {
    /// `f(slot, i, j)` for each entry in turn, `(i, j)` its pixel.
    #[inline(always)]
    fn each(self, mut f: impl FnMut(usize, i32, i32)) {
        // The pixel's column and row, carried along: a division per entry (its quotient and
        // remainder) stood between each entry and its shading (perf: the samples of
        // `shade_pixels_on` gathered behind it). A row's end divides once.
        let (mut column, mut row) = (0, 0);
        for (slot, &mark) in self.marks.iter().enumerate() {
            column += mark;
            if column >= self.width {
                row += column / self.width;
                column %= self.width;
            }
            f(slot, self.x0 + column as i32, self.y0 + row as i32);
        }
    }
}

thread_local! {
    /// [`shade_pixels_on`]'s per-entry marks, kept from call to call (it never re-enters).
    static MARKS: std::cell::RefCell<Vec<u32>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// The mean position of a mask's subpixel centres within the pixel, in pixels.
pub fn mask_centroid(mask: SubpixelMask) -> (f32, f32) {
    // Subpixel `k` (column `k % 8`, row `k / 8`) has its centre at `(2·column + 1) / 16`
    // pixel, and so on down. The sum of the columns is the sum, per bit of a column
    // number, of its weight times the number of set subpixels whose column has that bit
    // (in columns 1, 3, 5, 7; 2, 3, 6, 7; 4 to 7): exact integers, however summed.
    const COLUMN_BITS: [u64; 3] = [
        0xaaaa_aaaa_aaaa_aaaa,
        0xcccc_cccc_cccc_cccc,
        0xf0f0_f0f0_f0f0_f0f0,
    ];
    const ROW_BITS: [u64; 3] = [
        0xff00_ff00_ff00_ff00,
        0xffff_0000_ffff_0000,
        0xffff_ffff_0000_0000,
    ];
    let weighted =
        |bits: [u64; 3]| -> u32 { (0..3).map(|b| (mask.0 & bits[b]).count_ones() << b).sum() };
    let count = mask.0.count_ones();
    let (sx, sy) = (
        2 * weighted(COLUMN_BITS) + count,
        2 * weighted(ROW_BITS) + count,
    );
    let n = mask.count() as f32 * 16.0;
    (sx as f32 / n, sy as f32 / n)
}

/// The colour of one list entry at pixel `(i, j)`, evaluated at the pixel centre.
pub fn shade_entry(ctx: &ShadingContext, luts: &Luts, entry: &Entry, i: i32, j: i32) -> Vec3 {
    let mut colour = [Vec3::ZERO];
    let mut stage = Stage::<1>::new(ctx, luts);
    stage.shade_at(
        &entry.for_shading(),
        pixel_centre(i),
        pixel_centre(j),
        0,
        &mut colour,
    );
    stage.flush(&mut colour);
    colour[0]
}

/// The shading stage on a stream of entries: colours pass at once, normals wait in a
/// batch for the light-source processors.
struct Stage<'a, const N: usize> {
    ctx: &'a ShadingContext,
    luts: &'a Luts,
    batch: Batch<N>,
    negligible: Negligible,
    /// Fast Phong: the lanes' processors' inputs come from their objects' quadratics.
    fast_phong: bool,
}

impl<'a, const N: usize> Stage<'a, N> {
    fn new(ctx: &'a ShadingContext, luts: &'a Luts) -> Self {
        Stage {
            ctx,
            luts,
            // A batch of one is the reference path: it raises every term to the power, on the
            // portable unit.
            batch: Batch {
                unit: VectorUnit::Portable,
                ..Batch::default()
            },
            negligible: if N > 1 {
                Negligible::new(luts.materials.len(), ctx.lights.len())
            } else {
                Negligible::never()
            },
            fast_phong: false,
        }
    }

    /// A stage for the entries of `setup`'s objects, which may be fast-Phong ones.
    fn of_frame(setup: &'a FrameSetup) -> Self {
        let mut stage = Stage::new(&setup.shading, &setup.luts);
        if setup.shading.settings.model == ShadingModel::FastPhong {
            stage.fast_phong = true;
            let zero = LightInputs {
                diffuse: [0.0; N],
                specular: [0.0; N],
            };
            stage.batch.given = vec![zero; setup.shading.lights.len()];
        }
        stage
    }

    /// [`shade_visible`] into `colours[slot]`.
    #[allow(clippy::too_many_arguments)]
    #[inline]
    fn shade_visible(
        &mut self,
        setup: &FrameSetup,
        entry: &ShadingEntry,
        mask: SubpixelMask,
        i: i32,
        j: i32,
        slot: usize,
        colours: &mut [Vec3],
    ) {
        let at_centre = setup.shading.settings.position == ShadingPosition::Centre
            || mask.is_full()
            || mask.is_empty();
        if self.fast_phong {
            if let Some(f) = setup.fast_phong(entry.object) {
                let at = if at_centre {
                    fast_phong::pixel_centre_units(i, j)
                } else {
                    let (cx, cy) = mask_centroid(mask);
                    fast_phong::point_units(i as f32 + cx, j as f32 + cy)
                };
                let material = self.luts.objects[entry.object.0 as usize].material;
                return self.shade_fast_phong(f, at, material, slot, colours);
            }
        }
        if at_centre {
            return self.shade_at(entry, pixel_centre(i), pixel_centre(j), slot, colours);
        }
        let (cx, cy) = mask_centroid(mask);
        let (x, y) = (i as f32 + cx, j as f32 + cy);
        let object = &setup.objects[entry.object.0 as usize];
        let at_centroid = ShadingEntry {
            depth: object.depth().eval(x, y),
            attr: object.attr.eval(x, y),
            ..*entry
        };
        self.shade_at(&at_centroid, x, y, slot, colours);
    }

    /// The colour of a fast-Phong object `f` of material `material` at `(x, y)` in 1/16
    /// pixel, into `colours[slot]` when the batch is flushed: its quadratics give each
    /// light's inputs, the batch runs the processors ([`FastPhongSetup::colour_at`]'s).
    #[inline]
    fn shade_fast_phong(
        &mut self,
        f: &FastPhongSetup,
        (x, y): (i64, i64),
        material: u32,
        slot: usize,
        colours: &mut [Vec3],
    ) {
        debug_assert!(!self.batch.at_centres, "a batch of pixel centres alone");
        let k = self.batch.len;
        for (given, (diffuse, specular)) in self.batch.given.iter_mut().zip(f.light_inputs_at(x, y))
        {
            given.diffuse[k] = diffuse;
            given.specular[k] = specular;
        }
        self.batch.slot[k] = slot;
        self.batch.push_lane_of(Vec3::ZERO, Vec3::ZERO, material);
        if self.batch.len == N {
            self.flush(colours);
        }
    }

    /// The colour of an entry whose depth and attribute are those at screen point
    /// `(x, y)`, into `colours[slot]` (now, or when the batch is flushed).
    #[inline]
    fn shade_at(
        &mut self,
        entry: &ShadingEntry,
        x: f32,
        y: f32,
        slot: usize,
        colours: &mut [Vec3],
    ) {
        debug_assert!(!self.batch.at_centres, "a batch of pixel centres alone");
        let lut = &self.luts.objects[entry.object.0 as usize];
        let attr = Vec3::from(entry.attr);
        match lut.attr {
            AttrKind::Colour => colours[slot] = attr.clamp(Vec3::ZERO, Vec3::ONE),
            AttrKind::Normal => {
                let k = self.batch.len;
                self.batch.slot[k] = slot;
                self.batch
                    .push_lane_of(Vec3::new(x, y, entry.depth), attr, lut.material);
                if self.batch.len == N {
                    self.flush(colours);
                }
            }
        }
    }

    /// [`Stage::shade_at`] of each of `visible` at its pixel's centre, `pixels` saying
    /// where each lies, into `colours` by its index: what [`Stage::shade_visible`] does when
    /// the scene shades at pixel centres and no object is fast Phong, in one loop that
    /// keeps the batch's length in a register and decides nothing else per entry. The
    /// batch, empty when it starts, then holds only such lanes, which keep their pixels
    /// ([`Batch::at_centres`]).
    #[inline(always)]
    fn shade_at_centres(
        &mut self,
        visible: &[(ShadingEntry, SubpixelMask)],
        pixels: PixelsOfEntries,
        colours: &mut [Vec3],
    ) {
        let mut k = self.batch.len;
        debug_assert_eq!(k, 0, "a batch of pixel centres alone");
        self.batch.at_centres = true;
        // The rows as a slice of their own: through `self`, which the batch's flushes in
        // the loop may change, the table's address and length were loaded again at every
        // entry.
        let rows: &[ObjectLut] = &self.luts.objects;
        pixels.each(|slot, i, j| {
            let entry = &visible[slot].0;
            let lut = &rows[entry.object.0 as usize];
            let attr = Vec3::from(entry.attr);
            match lut.attr {
                AttrKind::Colour => colours[slot] = attr.clamp(Vec3::ZERO, Vec3::ONE),
                AttrKind::Normal => {
                    let b = &mut self.batch;
                    b.slot[k] = slot;
                    b.pixel.0[k] = i;
                    b.pixel.1[k] = j;
                    b.p.set_z(k, entry.depth);
                    b.n.set(k, attr);
                    b.material[k] = lut.material;
                    k += 1;
                    if k == N {
                        b.len = N;
                        self.flush(colours);
                        k = 0;
                    }
                }
            }
        });
        self.batch.len = k;
    }

    /// Shades the batch's entries into their slots and empties it.
    fn flush(&mut self, colours: &mut [Vec3]) {
        #[cfg(target_arch = "x86_64")]
        if self.batch.unit.is_available() {
            match self.batch.unit {
                // SAFETY: `flush_avx512` only requires AVX-512F, and the CPU has it (just
                // asked).
                VectorUnit::Avx512 => return unsafe { self.flush_avx512(colours) },
                // SAFETY: `flush_avx2` only requires AVX2, and the CPU has it (just asked).
                VectorUnit::Avx2 => return unsafe { self.flush_avx2(colours) },
                VectorUnit::Portable => {}
            }
        }
        self.flush_lanes(colours)
    }

    /// [`Stage::flush`] compiled for 16-lane vectors: the same operations, in the same order.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f")]
    unsafe fn flush_avx512(&mut self, colours: &mut [Vec3]) {
        self.flush_lanes(colours)
    }

    /// [`Stage::flush`] compiled for 8-lane vectors. Same operations, same order: AVX2
    /// adds no fused multiply-add (that is the separate `fma` feature, and Rust never
    /// contracts), so the bits are those of the SSE2 build.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn flush_avx2(&mut self, colours: &mut [Vec3]) {
        self.flush_lanes(colours)
    }

    #[inline(always)]
    fn flush_lanes(&mut self, colours: &mut [Vec3]) {
        let (ctx, b) = (self.ctx, &mut self.batch);
        b.fill_materials(&self.luts.materials);
        if self.fast_phong {
            b.illuminate_given(ctx, &self.luts.powers, &mut self.negligible);
            return self.finish_batch(colours);
        }
        if b.at_centres {
            for k in 0..N {
                let s = b.p.get(k);
                let (x, y) = (pixel_centre(b.pixel.0[k]), pixel_centre(b.pixel.1[k]));
                b.p.set(k, Vec3::new(x, y, s.z));
            }
        }
        if ctx.needs_positions() {
            for k in 0..N {
                let s = b.p.get(k);
                b.p.set(k, ctx.world_position(s.x, s.y, s.z));
            }
        }
        if ctx.settings.normalize {
            for k in 0..N {
                b.n.set(k, b.n.get(k).normalize_or_zero());
            }
        }
        b.illuminate(ctx, &self.luts.powers, &mut self.negligible);
        self.finish_batch(colours);
    }

    /// The batch's colours, clamped, into their slots; the batch emptied.
    #[inline(always)]
    fn finish_batch(&mut self, colours: &mut [Vec3]) {
        let b = &mut self.batch;
        for k in 0..N {
            b.acc.set(k, b.acc.get(k).clamp(Vec3::ZERO, Vec3::ONE));
        }
        let len = b.len.min(N);
        let first = b.slot[0];
        // Most batches' slots follow each other (an entry's slot is its index in the
        // tile's visible entries): then the colours are one run of the slice, written
        // without a bounds check or a slot load per lane.
        let consecutive = zero_in_lanes::<N>(len, |k| b.slot[k] ^ first.wrapping_add(k));
        match colours.get_mut(first..first.wrapping_add(len)) {
            Some(run) if consecutive => {
                for (k, colour) in run.iter_mut().enumerate() {
                    *colour = b.acc.get(k);
                }
            }
            _ => {
                for k in 0..len {
                    colours[b.slot[k]] = b.acc.get(k);
                }
            }
        }
        b.len = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::geometry_processor;
    use crate::opp::{Coverage, ObjectId};
    use crate::scene::{default_scene, PowerMode, Scene};

    /// The batched stage (vector steps, negligible specular terms left out) gives the bits
    /// of the batch of one (every term raised to the power), entry by entry: the first
    /// object of each model (drawn at random, so that batches mix materials when the scene
    /// has several) with normals all around (many near the highlight, many near grazing),
    /// up to `per_pixel` entries in a pixel.
    fn check(scene: &Scene, per_pixel: usize) {
        let setup = geometry_processor(scene);
        let firsts: Vec<ObjectId> = (0..scene.models.len() as u32)
            .filter_map(|m| {
                let k = setup.luts.objects.iter().position(|o| o.model == m)?;
                Some(ObjectId(k as u32))
            })
            .collect();
        let mut rng = crate::test_rng::XorShift(0x2545_f491_4f6c_dd1d);
        let mut next = move || (rng.next_u64() >> 40) as f32 / (1u64 << 24) as f32;
        let screen = setup.screen();
        let (mut visible, mut start) = (Vec::new(), vec![0]);
        for p in 0..screen.area() {
            // Up to `per_pixel` entries a pixel, runs of pixels with none among them, and
            // none in the first and last pixels: the entries' pixels are found from `start`.
            let n = match p {
                0 => 0,
                p if p + 1 == screen.area() => 0,
                _ => (next() * (per_pixel + 1) as f32) as usize % (per_pixel + 1),
            };
            for _ in 0..n {
                let object = if firsts.len() > 1 {
                    firsts[(next() * firsts.len() as f32) as usize % firsts.len()]
                } else {
                    firsts[0]
                };
                let entry = ShadingEntry {
                    object,
                    coverage: Coverage::Full,
                    depth: next(),
                    attr: [next() * 2.0 - 1.0, next() * 2.0 - 1.0, next() * 2.0 - 1.0],
                };
                visible.push((entry, SubpixelMask::FULL));
            }
            start.push(visible.len());
        }
        for unit in VectorUnit::available() {
            // Buffers left from a bigger and a smaller tile: every colour is written over
            // what they held.
            for left in [visible.len() + 7, visible.len() / 2] {
                let mut batched = vec![Vec3::NAN; left];
                shade_pixels_on(unit, &setup, screen, &visible, &start, &mut batched);
                assert_eq!(batched.len(), visible.len());
                compare(&setup, &visible, &start, &batched, unit);
            }
        }
    }

    /// Each entry of a batched shading against the entry shaded alone, bit for bit.
    fn compare(
        setup: &FrameSetup,
        visible: &[(ShadingEntry, SubpixelMask)],
        start: &[usize],
        batched: &[Vec3],
        unit: VectorUnit,
    ) {
        for (p, range) in start.windows(2).enumerate() {
            let (i, j) = (
                (p as u32 % setup.width) as i32,
                (p as u32 / setup.width) as i32,
            );
            for k in range[0]..range[1] {
                let (entry, mask) = &visible[k];
                let single = shade_visible(setup, entry, *mask, i, j);
                assert_eq!(
                    batched[k].to_array().map(f32::to_bits),
                    single.to_array().map(f32::to_bits),
                    "entry {k} at ({i}, {j}) on {unit:?}"
                );
            }
        }
    }

    /// Points lit a batch at a time are lit as one by one: random points and normals of
    /// every length (zero and non-finite too), more than a batch, with the default
    /// scene's two-sided perspective view and a point light besides its own.
    #[test]
    fn points_lit_together_are_points_lit_alone_bit_for_bit() {
        let mut scene = default_scene();
        scene.lights.push(Light::Point {
            position: Vec3::new(2.0, -3.0, 4.0),
            intensity: Vec3::new(0.5, 0.4, 0.3),
        });
        let setup = geometry_processor(&scene);
        let (ctx, material) = (&setup.shading, &scene.models[0].material);
        let mut rng = crate::test_rng::XorShift(0x5851_f42d_4c95_7f2d);
        let mut next = move || (rng.next_u64() >> 40) as f32 / (1u64 << 24) as f32 * 8.0 - 4.0;
        let mut points: Vec<(Vec3, Vec3)> = (0..3 * BATCH + 5)
            .map(|_| {
                let p = Vec3::new(next(), next(), next());
                (p, Vec3::new(next(), next(), next()))
            })
            .collect();
        points[7].1 = Vec3::ZERO;
        points[11].1 = Vec3::new(f32::NAN, 0.0, 1.0);
        points[13].0 = Vec3::splat(f32::INFINITY);
        for power in [Power::Exact, Power::table(material.m, 64)] {
            let mut together = Vec::new();
            illuminate_all(ctx, material, &power, &points, &mut together);
            assert_eq!(together.len(), points.len());
            for (k, (&(p, n), c)) in points.iter().zip(&together).enumerate() {
                let alone = illuminate(ctx, material, &power, p, n);
                assert_eq!(
                    c.to_array().map(f32::to_bits),
                    alone.to_array().map(f32::to_bits),
                    "point {k}"
                );
            }
        }
    }

    /// Eight lanes at a time, the bits are those of the lanes one by one, for every length
    /// (whole groups and every tail).
    #[test]
    fn lanes_where_is_the_test_lane_by_lane() {
        let mut rng = crate::test_rng::XorShift(0x9e37_79b9_7f4a_7c15);
        for len in 0..=64 {
            let x: Vec<f32> = (0..len)
                .map(|_| (rng.next_u64() >> 40) as f32 / (1u64 << 24) as f32)
                .collect();
            let test = |x: f32| x > 0.5;
            let expected = x
                .iter()
                .enumerate()
                .fold(0u64, |bits, (k, &x)| bits | u64::from(test(x)) << k);
            assert_eq!(lanes_where(&x, test), expected, "{len} lanes");
        }
    }

    /// The centroid by counting is the centroid subpixel by subpixel: `Σ (2·column + 1)`
    /// and `Σ (2·row + 1)` over the set subpixels, over 16 times their number.
    #[test]
    fn mask_centroids_are_the_mean_subpixel_centres() {
        let by_definition = |mask: u64| {
            let (mut sx, mut sy) = (0u32, 0u32);
            for k in (0..64).filter(|k| mask >> k & 1 == 1) {
                sx += 2 * (k % 8) + 1;
                sy += 2 * (k / 8) + 1;
            }
            let n = mask.count_ones() as f32 * 16.0;
            (sx as f32 / n, sy as f32 / n)
        };
        let mut rng = crate::test_rng::XorShift(0x1234_5678_9abc_def1);
        let singles = (0..64).map(|k| 1u64 << k);
        let random = (0..20_000).map(|k| {
            // Dense and sparse masks.
            let (a, b) = (rng.next_u64(), rng.next_u64());
            if k % 2 == 0 {
                a & b
            } else {
                a | b
            }
        });
        for mask in singles.chain(random).chain([u64::MAX]).filter(|&m| m != 0) {
            let (x, y) = mask_centroid(SubpixelMask(mask));
            let (ex, ey) = by_definition(mask);
            assert_eq!(
                (x.to_bits(), y.to_bits()),
                (ex.to_bits(), ey.to_bits()),
                "{mask:#x}"
            );
        }
    }

    #[test]
    fn batches_equal_single_entries_bit_for_bit() {
        let variants: [fn(&mut Scene); 11] = [
            |_| {},
            // The entries shaded where their subpixels are, not at the pixel centre: the
            // stage's general loop, not the one for pixel centres.
            |s| s.shading.position = ShadingPosition::Centroid,
            // Colours from the object processors, which pass the batch by.
            |s| s.shading.model = ShadingModel::Gouraud,
            |s| s.shading.normalize = false,
            |s| s.shading.viewer_at_infinity = true,
            |s| s.shading.two_sided = false,
            // A component whose sum starts below 2^-100: nothing is left out there.
            |s| s.shading.ambient = Vec3::new(0.0, 0.3, 1e-3),
            |s| s.shading.power = PowerMode::Table(64),
            |s| s.models[0].material.m = 3.0,
            // Two materials, so that most batches mix them.
            |s| {
                let mut other = s.models[0].clone();
                other.material.kd = Vec3::new(0.1, 0.6, 0.3);
                other.material.ks = 0.9;
                other.material.m = 7.0;
                s.models.push(other);
            },
            // Vectors among the triangles: their entries carry colours, which pass the
            // batch by, so a batch's slots no longer follow each other.
            |s| {
                let mut lines = s.models[0].clone();
                let n = lines.mesh.positions.len() as u32;
                lines.mesh.lines = (0..n.min(64) - 1).map(|k| [k, k + 1]).collect();
                lines.mesh.triangles.clear();
                s.models.push(lines);
            },
        ];
        for variant in variants {
            let mut scene = default_scene();
            (scene.image.width, scene.image.height) = (48, 40);
            variant(&mut scene);
            check(&scene, 3);
        }
    }

    /// A fast-Phong entry's colour from the shading stage, in batches on every vector unit
    /// and one at a time, is the object processor's, bit for bit: at the pixel centre the
    /// colour it emits (clamped), at the centroid of a partly covered entry's subpixels
    /// [`FastPhongSetup::colour_at_point`]'s. The teapot's visible entries, seen in
    /// perspective with a point light beside the directional ones, the switches that change
    /// the light-source processors' inputs or powers, and a second teapot of another material.
    #[test]
    fn fast_phong_batches_give_the_object_processors_colours() {
        let variants: [fn(&mut Scene); 7] = [
            |_| {},
            |s| s.shading.position = ShadingPosition::Centroid,
            |s| s.shading.normalize = false,
            |s| s.shading.two_sided = false,
            |s| s.shading.power = PowerMode::Table(64),
            |s| s.shading.viewer_at_infinity = true,
            // A second teapot of another material, smaller, in front of the first.
            |s| {
                let mut front = s.models[0].clone();
                front.transform = glam::Mat4::from_translation(Vec3::new(1.2, -0.6, 2.2))
                    * glam::Mat4::from_scale(Vec3::splat(0.5))
                    * front.transform;
                front.material.kd = Vec3::new(0.2, 0.5, 0.8);
                front.material.ks = 0.8;
                front.material.m = 8.0;
                s.models.push(front);
            },
        ];
        for variant in variants {
            let mut scene = default_scene();
            (scene.image.width, scene.image.height) = (64, 48);
            scene.shading.model = ShadingModel::FastPhong;
            scene.lights.push(Light::Point {
                position: Vec3::new(2.0, 3.0, 4.0),
                intensity: Vec3::splat(0.4),
            });
            variant(&mut scene);
            let setup = geometry_processor(&scene);
            let screen = setup.screen();
            let (mut visible, mut start) = (Vec::new(), vec![0]);
            for j in screen.y0..screen.y1 {
                for i in screen.x0..screen.x1 {
                    let list = crate::render::pixel_list(&setup, i, j);
                    crate::filter::visible_entries(&setup, &list, i, j, &mut visible);
                    start.push(visible.len());
                }
            }
            let at_centroid = scene.shading.position == ShadingPosition::Centroid;
            let mut centroids = 0;
            for unit in VectorUnit::available() {
                // A buffer left from a bigger tile: every colour is written over it.
                let mut batched = vec![Vec3::NAN; visible.len() + 7];
                shade_pixels_on(unit, &setup, screen, &visible, &start, &mut batched);
                for (p, range) in start.windows(2).enumerate() {
                    let (i, j) = ((p % 64) as i32, (p / 64) as i32);
                    for k in range[0]..range[1] {
                        let (entry, mask) = &visible[k];
                        let f = setup.fast_phong(entry.object);
                        let f = f.expect("the teapot's objects are fast-Phong triangles");
                        let expected = if at_centroid && !mask.is_full() {
                            centroids += 1;
                            let (cx, cy) = mask_centroid(*mask);
                            f.colour_at_point(i as f32 + cx, j as f32 + cy)
                        } else {
                            entry.attr
                        };
                        let expected = Vec3::from(expected).clamp(Vec3::ZERO, Vec3::ONE);
                        let single = shade_visible(&setup, entry, *mask, i, j);
                        for (got, by) in [(batched[k], "batch"), (single, "alone")] {
                            assert_eq!(
                                got.to_array().map(f32::to_bits),
                                expected.to_array().map(f32::to_bits),
                                "entry {k} at ({i}, {j}), {by} on {unit:?}"
                            );
                        }
                    }
                }
            }
            assert!(visible.len() > 1000, "{} entries", visible.len());
            assert!(!at_centroid || centroids > 100, "{centroids} centroids");
        }
    }

    /// The assumption behind [`negligible_specular`], `powf(x, m) ≤ 2·x^m + 2^-149`, for
    /// the exponents of the repository's scenes and tests, on every `step`-th `f32` of
    /// `[0, 1]` (and 1 itself).
    fn check_powf_within_a_factor_two(step: u32) {
        for m in [20.0f32, 30.0, 40.0] {
            let mut worst = 0.0f64;
            let top = 1.0f32.to_bits();
            for bits in (0..=top).step_by(step as usize).chain([top]) {
                let x = f32::from_bits(bits);
                let exact = (x as f64).powi(m as i32);
                let p = x.powf(m) as f64;
                assert!(
                    p <= 2.0 * exact * (1.0 + 1e-12) + 2f64.powi(-149),
                    "{x}^{m}"
                );
                if exact >= f32::MIN_POSITIVE as f64 {
                    worst = worst.max((p - exact).abs() / exact);
                }
            }
            eprintln!("m = {m}: largest relative error of powf {worst:.3e}");
        }
    }

    /// The assumption on one `f32` in 4099 of `[0, 1]` (about 260 000 per exponent).
    #[test]
    fn powf_within_a_factor_two_sampled() {
        check_powf_within_a_factor_two(4099);
    }

    /// The assumption on every `f32` of `[0, 1]`: about 10^9 calls per exponent, 47 s in
    /// release, so run by hand: `cargo test --release -p proof --lib -- --ignored
    /// powf_within_a_factor_two`.
    #[test]
    #[ignore = "exhaustive, 47 s in release; the sampled test runs always"]
    fn powf_within_a_factor_two() {
        check_powf_within_a_factor_two(1);
    }
}
