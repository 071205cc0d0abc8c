//! Fast Phong shading (§5.1; Bishop & Weimer, "Fast Phong Shading", SIGGRAPH 1986): the
//! illumination model developed into a second-order Taylor series in screen `x, y`, so that
//! the object processor evaluates it by itself and no shading stage is needed ("all
//! computations can take place within the object processors").
//!
//! In: from the geometry processor, one triangle's registers ([`ObjectSetup`]: its normal
//! planes — the same screen-linear interpolation of the vertex normals that Phong shading
//! uses — its depth plane and its bounding lines), the shading context and the material.
//! Out: a [`FastPhongSetup`] held by the object processor (in [`FastPhongSetups`], made the
//! first time anything asks for it), which turns a screen position into the entry's linear
//! RGB colour (the entry's attribute is then a colour, like Gouraud's, and the simulator's
//! shading stage passes it through). The renderer computes the same colour later, for the
//! entries its filter stage can see only: the shading stage asks the object for each
//! light's inputs ([`FastPhongSetup::light_inputs_at`]) and runs the light-source processors
//! on a batch of entries side by side, as it does for Phong.
//!
//! **The approximation.** With `N(x, y)` the interpolated normal, each light contributes a
//! diffuse term `L·N/|N|` and a specular base `H·N/|N|` (raised to `m` afterwards, by the
//! material's [`Power`], exactly or by table as §5.2.2 proposes). Both are `B·N/|N|` for a
//! vector `B` held constant over the triangle, and this module expands that function to
//! second order about the triangle's centroid, giving a quadratic
//! `a s² + b s t + c t² + d s + e t + f` per light and term. Held constant per triangle, at
//! the centroid: the view vector `V` (unless the viewer is at infinity, when it is constant
//! anyway), a point light's `L`, and hence `H = normalize(L + V)`. The two-sided flip is per
//! pixel, as Phong's: the sign of `V·N` with the pixel's own `V` is that of a quadratic
//! (see `facing_series`), one more exact fixed-point evaluation, and turning `N` only
//! negates `B·N/|N|`. For directional lights and a viewer at infinity the only approximation
//! is the Taylor series. With `normalize = false` the function is the linear `B·N` and the
//! "series" is exact: the appendix experiment.
//!
//! **Determinism.** A pixel's value must not depend on where a scan starts (tiles, threads,
//! the simulator's time slots). The coefficients are quantised once per object to `i64`
//! fixed point with [`COEFF_BITS`] fractional bits, over integer positions in 1/16 pixel
//! ([`UNITS_PER_PIXEL`]; pixel centres and the 8×8 subpixel centres are all on that grid)
//! relative to the expansion point. In integers the hardware's forward differences
//! ([`Stepper`]: two additions per pixel) and the direct evaluation ([`Quadratic::eval`])
//! give the same number bit for bit, so the object processor evaluates the quadratic
//! directly at each pixel it is asked about, and the result equals the incremental scan from
//! any starting pixel (tested below). Positions are bounded by the guard band (|s|, |t| <
//! 2^21) and the coefficients are clamped to ±2^62, so the `i128` sums cannot overflow.
//! Over the pixels of nearly every object the sums fit 64 bits, which each object checks
//! once ([`FastPhongSetup::narrow`]); there they are formed in `i64`, the same integers.

use std::sync::{Arc, OnceLock};

use glam::{DVec3, DVec4, Vec3};

use super::power::Power;
use super::{light_source_processor, ShadingContext};
use crate::opp::fixed::PIXEL;
use crate::opp::primitive::{ObjectSetup, Plane};
use crate::scene::Material;

/// Fractional bits of the quantised coefficients.
pub const COEFF_BITS: u32 = 40;
/// Positions are integers in units of `1 / UNITS_PER_PIXEL` pixel.
pub const UNITS_PER_PIXEL: i64 = 16;
/// The largest coefficient magnitude kept (a degenerate normal field can ask for more).
const COEFF_LIMIT: f64 = (1u64 << 62) as f64;

/// A quadratic in the position `(s, t)` (1/16 pixel, relative to the expansion point), in
/// fixed point: value = `(ss·s² + st·s·t + tt·t² + s1·s + t1·t + one) / 2^COEFF_BITS`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Hash)]
pub struct Quadratic {
    pub ss: i64,
    pub st: i64,
    pub tt: i64,
    pub s1: i64,
    pub t1: i64,
    pub one: i64,
}

impl Quadratic {
    /// Rounds real coefficients `[ss, st, tt, s, t, 1]` to fixed point, clamped.
    pub fn quantise(c: [f64; 6]) -> Quadratic {
        let q = |v: f64| {
            let x = (v * (1u64 << COEFF_BITS) as f64).round();
            // `as` maps NaN to 0; a non-finite series contributes nothing.
            x.clamp(-COEFF_LIMIT, COEFF_LIMIT) as i64
        };
        Quadratic {
            ss: q(c[0]),
            st: q(c[1]),
            tt: q(c[2]),
            s1: q(c[3]),
            t1: q(c[4]),
            one: q(c[5]),
        }
    }

    /// The exact fixed-point value at `(s, t)`.
    #[inline]
    pub fn eval(&self, s: i64, t: i64) -> i128 {
        let (s, t) = (s as i128, t as i128);
        (self.ss as i128 * s + self.st as i128 * t + self.s1 as i128) * s
            + (self.tt as i128 * t + self.t1 as i128) * t
            + self.one as i128
    }

    /// [`Quadratic::eval`] in `i64` arithmetic: the same value where
    /// [`Quadratic::fits_i64`] holds for a box around `(0, 0)` that holds `(s, t)`.
    #[inline]
    pub fn eval_narrow(&self, s: i64, t: i64) -> i64 {
        (self.ss * s + self.st * t + self.s1) * s + (self.tt * t + self.t1) * t + self.one
    }

    /// The largest magnitude of its coefficients.
    pub fn largest(&self) -> u64 {
        [self.ss, self.st, self.tt, self.s1, self.t1, self.one]
            .map(i64::unsigned_abs)
            .into_iter()
            .max()
            .unwrap_or(0)
    }

    /// Whether [`Quadratic::eval_narrow`] is exact for `|s| ≤ s_max`, `|t| ≤ t_max`.
    pub fn fits_i64(&self, s_max: u64, t_max: u64) -> bool {
        Quadratic::fit_i64(self.largest(), s_max, t_max)
    }

    /// Whether [`Quadratic::eval_narrow`] is exact for `|s| ≤ s_max`, `|t| ≤ t_max` on every
    /// quadratic whose coefficients are at most `largest` in magnitude. With `S, T ≥ 1`,
    /// `largest · (S² + ST + T² + S + T + 1)` bounds the terms' magnitudes summed, which
    /// bounds every partial sum of its products and sums, and it is below `2^63`. The bound
    /// is formed in `f64`: each of its terms is at most 11 roundings (of relative error
    /// `2^-53` each) from exact, all are positive, so it is within a factor `1 + 2^-49` of
    /// the exact one, and below `2^62` the exact one is below `2^63`.
    pub fn fit_i64(largest: u64, s_max: u64, t_max: u64) -> bool {
        // Refused far beyond any object's pixels: the conversions below are then exact.
        if s_max > 1 << 40 || t_max > 1 << 40 {
            return false;
        }
        let (s, t) = (s_max.max(1) as i64 as f64, t_max.max(1) as i64 as f64);
        let reach = s * s + s * t + t * t + s + t + 1.0;
        (largest as f64) * reach < (1u64 << 62) as f64
    }

    /// A fixed-point value as a real number.
    #[inline]
    pub fn to_real(q: i128) -> f32 {
        (to_f64(q) / (1u64 << COEFF_BITS) as f64) as f32
    }

    /// [`Quadratic::to_real`] of a value that fits 64 bits.
    #[inline]
    pub fn to_real_narrow(q: i64) -> f32 {
        (q as f64 / (1u64 << COEFF_BITS) as f64) as f32
    }
}

/// `q as f64`. From 64 bits the conversion is one instruction, from 128 a library call
/// (7 % of a fast-Phong frame's cycles, fine teapot), and the values nearly always fit;
/// both round the same integer to the nearest `f64`, so they agree.
#[inline]
fn to_f64(q: i128) -> f64 {
    match i64::try_from(q) {
        Ok(q) => q as f64,
        Err(_) => wide_to_f64(q),
    }
}

/// `q as f64`, out of line: inlined, LLVM merges the two conversions of [`to_f64`] back
/// into the library call.
#[cold]
#[inline(never)]
fn wide_to_f64(q: i128) -> f64 {
    q as f64
}

/// A light's diffuse and specular quadratics' fixed-point values as the inputs of its
/// processors, negated where the surface is seen from the back.
#[inline]
fn light_inputs(back: bool, diffuse: i128, specular: i128) -> (f32, f32) {
    let (diffuse, specular) = if back {
        (-diffuse, -specular)
    } else {
        (diffuse, specular)
    };
    (Quadratic::to_real(diffuse), Quadratic::to_real(specular))
}

/// The centre of pixel `(i, j)`, in 1/16 pixel.
#[inline]
pub fn pixel_centre_units(i: i32, j: i32) -> (i64, i64) {
    let half = UNITS_PER_PIXEL / 2;
    (
        i as i64 * UNITS_PER_PIXEL + half,
        j as i64 * UNITS_PER_PIXEL + half,
    )
}

/// Screen point `(x, y)` in pixels, rounded to the nearest 1/16 pixel.
#[inline]
pub fn point_units(x: f32, y: f32) -> (i64, i64) {
    let k = UNITS_PER_PIXEL as f64;
    ((x as f64 * k).round() as i64, (y as f64 * k).round() as i64)
}

/// Forward differences of a [`Quadratic`] along `s` in steps of `step` units: what the
/// object processor's adders do from pixel to pixel (`value += first; first += second`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Stepper {
    pub value: i128,
    first: i128,
    second: i128,
}

impl Stepper {
    /// Starts at `(s, t)`.
    pub fn new(q: &Quadratic, s: i64, t: i64, step: i64) -> Stepper {
        let value = q.eval(s, t);
        let h = step as i128;
        Stepper {
            value,
            first: q.eval(s + step, t) - value,
            second: 2 * q.ss as i128 * h * h,
        }
    }

    #[inline]
    pub fn step(&mut self) {
        self.value += self.first;
        self.first += self.second;
    }
}

/// Second-order Taylor coefficients of a function of `(u, v)` (pixels) about `(0, 0)`:
/// `f ≈ f + fu·u + fv·v + ½fuu·u² + fuv·u·v + ½fvv·v²`.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Taylor2 {
    pub f: f64,
    pub fu: f64,
    pub fv: f64,
    pub fuu: f64,
    pub fuv: f64,
    pub fvv: f64,
}

impl Taylor2 {
    /// The series at `(u, v)`, in floating point (for tests and error estimates).
    pub fn eval(&self, u: f64, v: f64) -> f64 {
        self.f
            + self.fu * u
            + self.fv * v
            + 0.5 * self.fuu * u * u
            + self.fuv * u * v
            + 0.5 * self.fvv * v * v
    }

    /// The same polynomial over positions in 1/16 pixel, quantised.
    pub fn quantise(&self) -> Quadratic {
        let k = UNITS_PER_PIXEL as f64;
        Quadratic::quantise([
            0.5 * self.fuu / (k * k),
            self.fuv / (k * k),
            0.5 * self.fvv / (k * k),
            self.fu / k,
            self.fv / k,
            self.f,
        ])
    }
}

/// `B·N/|N|` (or `B·N` when not normalising) for `N(u, v) = n0 + nu·u + nv·v`, to second
/// order about `(0, 0)`: [`NormalSeries::dot`].
pub fn taylor_dot(b: DVec3, n0: DVec3, nu: DVec3, nv: DVec3, normalize: bool) -> Taylor2 {
    NormalSeries::new(n0, nu, nv, normalize).dot(b)
}

/// What [`taylor_dot`] needs of the normal field alone, formed once per triangle for all
/// its lights' `B`s: with `Q = N·N` and `g = Q^(−1/2)`, `g` and its derivatives
/// `g_u = −½Q^(−3/2)Q_u`, `g_uv = ¾Q^(−5/2)Q_uQ_v − ½Q^(−3/2)Q_uv`, … at `(0, 0)`.
#[derive(Clone, Copy, Debug)]
pub struct NormalSeries {
    n0: DVec3,
    nu: DVec3,
    nv: DVec3,
    scale: Scale,
}

/// How [`NormalSeries::dot`] scales `B·N`.
#[derive(Clone, Copy, Debug)]
enum Scale {
    /// Not normalising: the series is `B·N` itself.
    None,
    /// The normal at the expansion point is zero (or NaN): the series is zero.
    Zero,
    /// By `g = Q^(−1/2)`, to second order.
    By(Taylor2),
}

impl NormalSeries {
    pub fn new(n0: DVec3, nu: DVec3, nv: DVec3, normalize: bool) -> NormalSeries {
        let q = n0.dot(n0);
        let scale = if !normalize {
            Scale::None
        } else if q.is_nan() || q <= 1e-24 {
            // Also catches a NaN normal.
            Scale::Zero
        } else {
            let (qu, qv) = (2.0 * n0.dot(nu), 2.0 * n0.dot(nv));
            let (quu, quv, qvv) = (2.0 * nu.dot(nu), 2.0 * nu.dot(nv), 2.0 * nv.dot(nv));
            let g = q.powf(-0.5);
            let (g3, g5) = (g * g * g, g * g * g * g * g);
            Scale::By(Taylor2 {
                f: g,
                fu: -0.5 * g3 * qu,
                fv: -0.5 * g3 * qv,
                fuu: 0.75 * g5 * qu * qu - 0.5 * g3 * quu,
                fuv: 0.75 * g5 * qu * qv - 0.5 * g3 * quv,
                fvv: 0.75 * g5 * qv * qv - 0.5 * g3 * qvv,
            })
        };
        NormalSeries { n0, nu, nv, scale }
    }

    /// `B·N/|N|` (or `B·N`) to second order: `f = (B·N)·g`; a zero normal at the expansion
    /// point gives the zero series (Phong's `normalize_or_zero` gives 0 there too).
    pub fn dot(&self, b: DVec3) -> Taylor2 {
        let (p, pu, pv) = (b.dot(self.n0), b.dot(self.nu), b.dot(self.nv));
        match self.scale {
            Scale::None => Taylor2 {
                f: p,
                fu: pu,
                fv: pv,
                ..Taylor2::default()
            },
            Scale::Zero => Taylor2::default(),
            Scale::By(g) => Taylor2 {
                f: p * g.f,
                fu: pu * g.f + p * g.fu,
                fv: pv * g.f + p * g.fv,
                fuu: 2.0 * pu * g.fu + p * g.fuu,
                fuv: pu * g.fv + pv * g.fu + p * g.fuv,
                fvv: 2.0 * pv * g.fv + p * g.fvv,
            },
        }
    }
}

/// One light's two quadratics and the factors of its two light-source processors.
#[derive(Clone, Debug, PartialEq)]
pub struct FastPhongLight {
    /// `L·N/|N|`.
    pub diffuse: Quadratic,
    /// `H·N/|N|`, before the power.
    pub specular: Quadratic,
    /// `k_d·I_l`.
    pub kd_intensity: Vec3,
    /// `k_s·I_l`.
    pub ks_intensity: Vec3,
}

/// What an object processor holds for a fast-Phong triangle.
#[derive(Clone, Debug, PartialEq)]
pub struct FastPhongSetup {
    /// The expansion point, in 1/16 pixel.
    pub origin: (i64, i64),
    /// `k_d·I_a`: the ambient processor's output.
    pub ambient: Vec3,
    /// Two-sided shading: `V·N` (linear); where it is negative the normal is turned.
    pub facing: Option<Quadratic>,
    pub m: f32,
    /// The material's `x^m` by table (one shared by all of a model's objects), or `None`:
    /// exactly. Exact powers share nothing, so setting an object up touches no count of
    /// references that the other threads' objects touch too.
    pub power: Option<Arc<Power>>,
    pub lights: Vec<FastPhongLight>,
    /// Positions `|s|, |t|` (from the expansion point, in 1/16 pixel) below which every
    /// quadratic here evaluates exactly in `i64` ([`Quadratic::fits_i64`]): just past the
    /// object's pixels, for most objects; `(0, 0)`, none, if not all of those.
    pub narrow: (u64, u64),
}

impl FastPhongSetup {
    /// The colour at the centre of pixel `(i, j)`.
    #[inline]
    pub fn colour_at_pixel(&self, i: i32, j: i32) -> [f32; 3] {
        let (x, y) = pixel_centre_units(i, j);
        self.colour_at(x, y)
    }

    /// The colour at screen point `(x, y)` in pixels, rounded to the 1/16-pixel grid (at most
    /// 1/32 pixel away): for shading at the centroid of an entry's subpixels.
    #[inline]
    pub fn colour_at_point(&self, x: f32, y: f32) -> [f32; 3] {
        let (x, y) = point_units(x, y);
        self.colour_at(x, y)
    }

    /// The colour at screen position `(x, y)` in 1/16 pixel (any pixel or subpixel centre).
    #[inline]
    pub fn colour_at(&self, x: i64, y: i64) -> [f32; 3] {
        self.colour_from(self.light_inputs_at(x, y))
    }

    /// Each light's inputs to its diffuse and specular processors at screen position
    /// `(x, y)` in 1/16 pixel: `L·N/|N|` and `H·N/|N|`, negated where the surface is seen
    /// from the back. The shading stage's batches take these, and run the processors of
    /// `FastPhongSetup::colour_from` on many entries side by side.
    #[inline]
    pub fn light_inputs_at(&self, x: i64, y: i64) -> impl Iterator<Item = (f32, f32)> + '_ {
        let (s, t) = (x - self.origin.0, y - self.origin.1);
        // Within `narrow` in 64 bits (one multiply a product, not four), else in 128: the
        // same values.
        let narrow = s.unsigned_abs() < self.narrow.0 && t.unsigned_abs() < self.narrow.1;
        let back = self.facing.is_some_and(|f| {
            if narrow {
                f.eval_narrow(s, t) < 0
            } else {
                f.eval(s, t) < 0
            }
        });
        self.lights.iter().map(move |l| {
            if narrow {
                let (d, s) = (l.diffuse.eval_narrow(s, t), l.specular.eval_narrow(s, t));
                // `|d|, |s| < 2^63`: negating them cannot overflow.
                let (d, s) = if back { (-d, -s) } else { (d, s) };
                (Quadratic::to_real_narrow(d), Quadratic::to_real_narrow(s))
            } else {
                light_inputs(back, l.diffuse.eval(s, t), l.specular.eval(s, t))
            }
        })
    }

    /// The light-source processor chain of §5.2.1 over each light's
    /// [inputs](FastPhongSetup::light_inputs_at).
    #[inline]
    fn colour_from(&self, inputs: impl Iterator<Item = (f32, f32)>) -> [f32; 3] {
        let mut acc = self.ambient;
        let power = self.power.as_deref().unwrap_or(&Power::Exact);
        for (light, (diffuse, specular)) in self.lights.iter().zip(inputs) {
            acc = light_source_processor(acc, light.kd_intensity, diffuse, 1.0, &Power::Exact);
            acc = light_source_processor(acc, light.ks_intensity, specular, self.m, power);
        }
        acc.to_array()
    }

    /// The colours of pixels `i0..i1` of row `j`, by forward differences: the hardware's
    /// incremental scan, equal bit for bit to [`FastPhongSetup::colour_at_pixel`].
    pub fn scan_row(&self, i0: i32, i1: i32, j: i32) -> Vec<[f32; 3]> {
        let half = UNITS_PER_PIXEL / 2;
        let s = i0 as i64 * UNITS_PER_PIXEL + half - self.origin.0;
        let t = j as i64 * UNITS_PER_PIXEL + half - self.origin.1;
        let mut steppers: Vec<(Stepper, Stepper)> = self
            .lights
            .iter()
            .map(|l| {
                (
                    Stepper::new(&l.diffuse, s, t, UNITS_PER_PIXEL),
                    Stepper::new(&l.specular, s, t, UNITS_PER_PIXEL),
                )
            })
            .collect();
        let mut facing = self.facing.map(|f| Stepper::new(&f, s, t, UNITS_PER_PIXEL));
        let mut out = Vec::with_capacity((i1 - i0).max(0) as usize);
        for _ in i0..i1 {
            let back = facing.is_some_and(|f| f.value < 0);
            out.push(
                self.colour_from(
                    steppers
                        .iter()
                        .map(|(d, s)| light_inputs(back, d.value, s.value)),
                ),
            );
            for (d, s) in &mut steppers {
                d.step();
                s.step();
            }
            if let Some(f) = &mut facing {
                f.step();
            }
        }
        out
    }
}

/// A frame's fast-Phong set-ups, a slot per object, each made when it is first asked for
/// ([`crate::geometry::FrameSetup::fast_phong`]): the geometry processor's per-triangle work
/// for fast Phong ([`setup`]), done only for the triangles whose entries anything looks at
/// (on the fine teapot about half of them: the others lie hidden wherever they are listed),
/// and by whichever thread asks first. A set-up is a function of its object's registers, the
/// material and the shading context, so it is the same whoever makes it.
#[derive(Clone, Debug, Default)]
pub struct FastPhongSetups {
    slots: Vec<OnceLock<FastPhongSetup>>,
    /// Per material, how its set-ups raise to `m`: one power shared by all of them.
    powers: Vec<Arc<Power>>,
}

impl FastPhongSetups {
    /// Empty slots for `objects` objects whose materials raise with `powers`.
    pub fn new(objects: usize, powers: &[Power]) -> FastPhongSetups {
        FastPhongSetups {
            slots: (0..objects).map(|_| OnceLock::new()).collect(),
            powers: powers.iter().cloned().map(Arc::new).collect(),
        }
    }

    /// Whether the frame has none: it is not shaded by fast Phong.
    pub fn is_empty(&self) -> bool {
        self.slots.is_empty()
    }

    /// The slots, for what the memory budget counts.
    pub fn len(&self) -> usize {
        self.slots.len()
    }

    /// The set-up of `object`, the `index`th object, of material `material` of
    /// `materials`: made now by [`setup`] if nobody has yet.
    pub fn get_or_set_up(
        &self,
        index: usize,
        object: &ObjectSetup,
        materials: &[Material],
        material: u32,
        ctx: &ShadingContext,
    ) -> &FastPhongSetup {
        let material = material as usize;
        let power = &self.powers[material];
        self.slots[index].get_or_init(|| setup(ctx, &materials[material], power, object))
    }
}

/// The geometry processor's per-triangle work for fast Phong: expands every light's terms
/// about the triangle's centroid. `object` must be a triangle set up with the vertex normals
/// as its attribute planes.
pub fn setup(
    ctx: &ShadingContext,
    material: &Material,
    power: &Arc<Power>,
    object: &ObjectSetup,
) -> FastPhongSetup {
    let (cx, cy) = centroid(object);
    let origin = (
        (cx * UNITS_PER_PIXEL as f64).round() as i64,
        (cy * UNITS_PER_PIXEL as f64).round() as i64,
    );
    let (x, y) = (
        origin.0 as f64 / UNITS_PER_PIXEL as f64,
        origin.1 as f64 / UNITS_PER_PIXEL as f64,
    );
    let attr = object.attr.planes();
    let n0 = DVec3::from(attr.map(|p| eval64(&p, x, y)));
    let nu = DVec3::from(attr.map(|p| p.dx as f64));
    let nv = DVec3::from(attr.map(|p| p.dy as f64));
    let depth = eval64(&object.depth(), x, y) as f32;
    let p = ctx.world_position(x as f32, y as f32, depth);
    let v = ctx.view_at(p);
    let normalize = ctx.settings.normalize;
    let normals = NormalSeries::new(n0, nu, nv, normalize);
    let series = |b: Vec3| normals.dot(b.as_dvec3()).quantise();
    let facing = ctx
        .settings
        .two_sided
        .then(|| facing_series(ctx, object, (x, y), [n0, nu, nv]).quantise());
    let lights: Vec<FastPhongLight> = ctx
        .lights
        .iter()
        .map(|light| {
            let (l, h, intensity) = light.at(p, v);
            FastPhongLight {
                diffuse: series(l),
                specular: series(h),
                kd_intensity: material.kd * intensity,
                ks_intensity: material.ks * intensity,
            }
        })
        .collect();
    let quadratics = lights.iter().flat_map(|l| [&l.diffuse, &l.specular]);
    let narrow = narrow_box(object, origin, facing.iter().chain(quadratics));
    FastPhongSetup {
        origin,
        ambient: material.kd * ctx.settings.ambient,
        facing,
        m: material.m,
        power: (**power != Power::Exact).then(|| Arc::clone(power)),
        lights,
        narrow,
    }
}

/// [`FastPhongSetup::narrow`]: just past the reach of the object's pixels from `origin`
/// (1/16 pixel), if all of `quadratics` evaluate in `i64` over it, else `(0, 0)`.
fn narrow_box<'a>(
    object: &ObjectSetup,
    origin: (i64, i64),
    quadratics: impl Iterator<Item = &'a Quadratic>,
) -> (u64, u64) {
    let r = object.pixels;
    // Every point asked for lies in a pixel of the box: its centre, or a centroid within it.
    let reach = |lo: i32, hi: i32, o: i64| {
        let (lo, hi) = (lo as i64 * UNITS_PER_PIXEL, hi as i64 * UNITS_PER_PIXEL);
        (lo - o).unsigned_abs().max((hi - o).unsigned_abs())
    };
    let (s, t) = (reach(r.x0, r.x1, origin.0), reach(r.y0, r.y1, origin.1));
    let largest = quadratics.map(Quadratic::largest).max().unwrap_or(0);
    if Quadratic::fit_i64(largest, s, t) {
        (s + 1, t + 1)
    } else {
        (0, 0)
    }
}

/// `V·N` up to a positive factor, as an exact quadratic in screen position: the two-sided
/// flip's sign, per pixel, as Phong decides it. With the viewer at infinity `V` is constant
/// and `V·N` is linear. Otherwise `V ∝ eye − P` (the sign needs no normalising), and the
/// world point `P` seen at a screen position of the triangle is `P̃.xyz / P̃.w` with `P̃`
/// linear in screen `(x, y)` (the inverse viewport-projection applied to `(x, y, depth,
/// 1)`, the depth plane being linear): so `(eye·P̃.w − P̃.xyz)·N`, a product of two linear
/// functions, is `V·N` times `P̃.w`, whose sign is the same over a clipped triangle. The
/// series is scaled to unit size at the expansion point so that quantising keeps its sign.
fn facing_series(
    ctx: &ShadingContext,
    object: &ObjectSetup,
    (x, y): (f64, f64),
    [n0, nu, nv]: [DVec3; 3],
) -> Taylor2 {
    let (e0, eu, ev) = match ctx.view_dir {
        Some(v) => (v.as_dvec3(), DVec3::ZERO, DVec3::ZERO),
        None => {
            let m = ctx.screen_to_world;
            let d = object.depth();
            let p0 = m * DVec4::new(x, y, eval64(&d, x, y), 1.0);
            let pu = m * DVec4::new(1.0, 0.0, d.dx as f64, 0.0);
            let pv = m * DVec4::new(0.0, 1.0, d.dy as f64, 0.0);
            let eye = ctx.eye.as_dvec3();
            let sign = if p0.w < 0.0 { -1.0 } else { 1.0 };
            let e = |p: DVec4| (eye * p.w - p.truncate()) * sign;
            (e(p0), e(pu), e(pv))
        }
    };
    let scale = e0.length() * n0.length();
    let k = if scale > 0.0 && scale.is_finite() {
        1.0 / scale
    } else {
        1.0
    };
    Taylor2 {
        f: k * e0.dot(n0),
        fu: k * (eu.dot(n0) + e0.dot(nu)),
        fv: k * (ev.dot(n0) + e0.dot(nv)),
        fuu: k * 2.0 * eu.dot(nu),
        fuv: k * (eu.dot(nv) + ev.dot(nu)),
        fvv: k * 2.0 * ev.dot(nv),
    }
}

/// A plane's value in `f64` (the registers are `f32`; the expansion wants full precision).
fn eval64(p: &Plane, x: f64, y: f64) -> f64 {
    p.v0 as f64 + p.dx as f64 * (x - p.x0 as f64) + p.dy as f64 * (y - p.y0 as f64)
}

/// The triangle's centroid in pixels, from its three bounding lines (edge `k` runs from
/// vertex `k` to vertex `k + 1`, so vertex `k` is where edges `k − 1` and `k` meet). The
/// fill rule's unit in `c` moves a vertex by at most 1/256 pixel, which does not matter for
/// an expansion point. Falls back to the bounding box's centre should two lines be parallel.
fn centroid(object: &ObjectSetup) -> (f64, f64) {
    let e = object.edges.all();
    let mut sum = (0.0, 0.0);
    for k in 0..3 {
        let (p, q) = (e[(k + 2) % 3], e[k]);
        let det = p.a as i128 * q.b as i128 - q.a as i128 * p.b as i128;
        if det == 0 {
            let (lo, hi) = object.bounds();
            let mid = |a: i64, b: i64| (a + b) as f64 * 0.5 / PIXEL as f64;
            return (mid(lo.x, hi.x), mid(lo.y, hi.y));
        }
        let x = p.b as i128 * q.c as i128 - q.b as i128 * p.c as i128;
        let y = q.a as i128 * p.c as i128 - p.a as i128 * q.c as i128;
        sum.0 += to_f64(x) / to_f64(det);
        sum.1 += to_f64(y) / to_f64(det);
    }
    let scale = 3.0 * PIXEL as f64;
    (sum.0 / scale, sum.1 / scale)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::opp::fixed::FixedPoint;
    use crate::opp::primitive::{PrimitiveProcessor, ScreenVertex, TrianglePrimitive};

    struct Lcg(u64);
    impl Lcg {
        fn next(&mut self) -> f64 {
            self.0 = self
                .0
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    /// The 64-bit conversion of `to_f64` gives what the 128-bit one gives, on values of
    /// every size and at the edges of 64 bits, and so does `to_real`.
    #[test]
    fn reals_from_64_bits_are_reals_from_128() {
        let by_128 = |q: i128| (q as f64 / (1u64 << COEFF_BITS) as f64) as f32;
        let mut rng = crate::test_rng::XorShift(0x9e37_79b9_7f4a_7c15);
        let edges = [i64::MIN as i128, i64::MAX as i128, 0, 1, -1];
        let values = edges.into_iter().flat_map(|e| (-3..=3).map(move |d| e + d));
        let random = (0..100_000)
            .map(|k| ((rng.next_u64() as i128) << 64 | rng.next_u64() as i128) >> (k % 100));
        for q in values.chain(random) {
            assert_eq!(to_f64(q).to_bits(), (q as f64).to_bits(), "{q}");
            assert_eq!(Quadratic::to_real(q).to_bits(), by_128(q).to_bits(), "{q}");
        }
    }

    /// Where [`Quadratic::fits_i64`] admits a box, 64-bit evaluation anywhere in it (its
    /// corners too) is the 128-bit one; the check admits boxes near its limit and refuses
    /// the boxes past it. Coefficients and boxes of every size, up to the largest kept.
    #[test]
    fn narrow_evaluation_is_exact_where_admitted() {
        let mut rng = crate::test_rng::XorShift(0x51a7_e0f1_d2c3_b4a5);
        let mut next = |bits: u32| (rng.next_u64() >> (64 - bits.clamp(1, 63))) as i64;
        let (mut admitted, mut refused) = (0, 0);
        for k in 0..20_000u32 {
            let signed = |v: i64, k: u32| if k & 1 == 0 { v } else { -v };
            let c = [0; 6].map(|_| signed(next(k % 63), k >> 1));
            let q = Quadratic {
                ss: c[0],
                st: c[1],
                tt: c[2],
                s1: c[3],
                t1: c[4],
                one: c[5],
            };
            let (s_max, t_max) = (next(k % 24) as u64, next((k * 7) % 24) as u64);
            if !q.fits_i64(s_max, t_max) {
                refused += 1;
                continue;
            }
            admitted += 1;
            let (s_max, t_max) = (s_max as i64, t_max as i64);
            let corners = [
                (s_max, t_max),
                (-s_max, t_max),
                (s_max, -t_max),
                (-s_max, -t_max),
            ];
            let inside = (0..4).map(|_| (next(63) % (s_max + 1), next(63) % (t_max + 1)));
            for (s, t) in corners.into_iter().chain(inside) {
                assert_eq!(
                    q.eval_narrow(s, t) as i128,
                    q.eval(s, t),
                    "{q:?} at ({s}, {t})"
                );
            }
        }
        assert!(
            admitted > 2000 && refused > 2000,
            "{admitted} admitted, {refused} refused"
        );
        // Near the limit, at `S = T = 1`: six times 2^59 is 3·2^60 < 2^62, admitted; six
        // times 2^60 refused (though below 2^63: the check keeps a factor 2).
        let big = Quadratic {
            ss: 1 << 59,
            ..Quadratic::default()
        };
        assert!(big.fits_i64(1, 1));
        assert!(!Quadratic::fit_i64(1 << 60, 1, 1));
    }

    /// The teapot's objects nearly all evaluate in 64 bits over their pixels, and there the
    /// lights' inputs are those from the 128-bit values, back faces (two-sided) included.
    #[test]
    fn light_inputs_in_64_bits_are_those_in_128() {
        let mut scene = crate::scene::default_scene();
        (scene.image.width, scene.image.height) = (96, 80);
        scene.shading.model = crate::scene::ShadingModel::FastPhong;
        let setup = crate::geometry::geometry_processor(&scene);
        let (mut narrow, mut back, mut checked) = (0, 0, 0);
        for (id, object) in setup.objects.iter().enumerate() {
            let f = setup.fast_phong(crate::opp::ObjectId(id as u32));
            let f = f.expect("fast-Phong triangles");
            narrow += usize::from(f.narrow != (0, 0));
            let r = object.pixels;
            let corners = [(r.x0, r.y0), (r.x1, r.y1), (r.x0, r.y1), (r.x1, r.y0)];
            for (i, j) in corners {
                let (x, y) = (i as i64 * UNITS_PER_PIXEL, j as i64 * UNITS_PER_PIXEL);
                let (s, t) = (x - f.origin.0, y - f.origin.1);
                let turned = f.facing.is_some_and(|q| q.eval(s, t) < 0);
                back += usize::from(turned);
                let wide = f
                    .lights
                    .iter()
                    .map(|l| light_inputs(turned, l.diffuse.eval(s, t), l.specular.eval(s, t)));
                for (got, wide) in f.light_inputs_at(x, y).zip(wide) {
                    assert_eq!(got, wide, "{f:?} at ({x}, {y})");
                    checked += 1;
                }
            }
        }
        let n = setup.objects.len();
        assert!(narrow * 100 >= n * 99, "{narrow} of {n} objects in 64 bits");
        assert!(
            back > 1000 && checked > 10_000,
            "{back} turned, {checked} checked"
        );
    }

    #[test]
    fn forward_differences_equal_direct_evaluation_bit_for_bit() {
        let mut rng = Lcg(7);
        for _ in 0..200 {
            let c = [0; 6].map(|_| (rng.next() - 0.5) * 2f64.powi((rng.next() * 30.0) as i32));
            let q = Quadratic::quantise(c);
            let (s0, t) = (
                ((rng.next() - 0.5) * 1e5) as i64,
                ((rng.next() - 0.5) * 1e5) as i64,
            );
            let step = UNITS_PER_PIXEL;
            let mut st = Stepper::new(&q, s0, t, step);
            for k in 0..300 {
                assert_eq!(st.value, q.eval(s0 + k * step, t), "{q:?} at step {k}");
                st.step();
            }
        }
    }

    #[test]
    fn series_matches_the_function_near_the_expansion_point() {
        let b = DVec3::new(0.3, -0.5, 0.8).normalize();
        let n0 = DVec3::new(0.1, 0.2, 0.9);
        let (nu, nv) = (DVec3::new(0.02, -0.01, 0.0), DVec3::new(0.0, 0.015, -0.01));
        let t = taylor_dot(b, n0, nu, nv, true);
        let exact = |u: f64, v: f64| {
            let n = n0 + nu * u + nv * v;
            b.dot(n) / n.length()
        };
        for (u, v) in [(0.0, 0.0), (0.5, -0.3), (2.0, 1.0), (-3.0, 2.0)] {
            let err = (t.eval(u, v) - exact(u, v)).abs();
            // Third order in the step: |u|³ · |nu|³ / |n0|³ at most, roughly.
            let bound = 1e-12 + 2.0 * (u.abs() + v.abs()).powi(3) * 0.03f64.powi(3);
            assert!(err <= bound, "({u}, {v}): error {err} > {bound}");
        }
        // The quantised polynomial at a pixel equals the series there to ~2^-40.
        let q = t.quantise();
        let k = UNITS_PER_PIXEL;
        let got = Quadratic::to_real(q.eval(2 * k, -k)) as f64;
        assert!((got - t.eval(2.0, -1.0)).abs() < 1e-6);
    }

    #[test]
    fn unnormalised_series_is_the_exact_linear_dot_product() {
        let b = DVec3::new(0.0, 0.6, 0.8);
        let (n0, nu, nv) = (DVec3::Z, DVec3::X * 0.1, DVec3::Y * 0.1);
        let t = taylor_dot(b, n0, nu, nv, false);
        assert_eq!((t.fuu, t.fuv, t.fvv), (0.0, 0.0, 0.0));
        assert!((t.eval(1.0, 2.0) - b.dot(n0 + nu + nv * 2.0)).abs() < 1e-15);
    }

    #[test]
    fn centroid_from_the_bounding_lines() {
        let v = |x: f64, y: f64| ScreenVertex {
            pos: FixedPoint::snap(x, y).unwrap(),
            depth: 0.5,
            attr: [0.0, 0.0, 1.0],
        };
        let tri = TrianglePrimitive {
            vertices: [v(1.0, 1.0), v(10.0, 2.5), v(4.0, 9.0)],
        };
        let (x, y) = centroid(&tri.setup().unwrap());
        assert!(
            (x - 5.0).abs() < 0.01 && (y - 12.5 / 3.0).abs() < 0.01,
            "{x} {y}"
        );
    }
}
