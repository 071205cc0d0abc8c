//! Primitive processors: the part of an object processor that depends on the primitive type
//! (§4.3). Each loads the OP's registers — bounding lines in normal form, the depth plane,
//! the attribute planes and the bounding box — from one snapped screen-space primitive.
//!
//! In: a [`TrianglePrimitive`] or [`VectorPrimitive`] from the geometry processor. Out: an
//! [`ObjectSetup`]. Everything after setup — scan conversion by incremental edge distances,
//! classification, interpolation, the comparator — is the same for every primitive type,
//! because every primitive is described by up to [`MAX_EDGES`] bounding lines (§4.4: "vectors
//! are described like triangles"). A new primitive type is a new processor here and nothing
//! else.

use super::fixed::{doubled_area, Edge, FixedPoint, HALF_PIXEL, PIXEL};
use super::lanes::triangle_edges;

/// Bounding lines per object. Triangles use three; the fourth is `E ≡ 0` (always inside).
pub const MAX_EDGES: usize = 4;

/// The kinds of primitive an object processor can hold.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum PrimitiveKind {
    Triangle,
    Vector,
}

/// A linear function of the screen position in pixels, kept relative to a reference point
/// so that large coordinates do not cost precision: `v(x, y) = v0 + dx (x − x0) + dy (y − y0)`.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Plane {
    pub x0: f32,
    pub y0: f32,
    pub v0: f32,
    pub dx: f32,
    pub dy: f32,
}

/// A [`Plane`] along one row: `v(x) = v0 + dx (x − x0) + y_term`, the same operations in
/// the same order as [`Plane::eval`], so the same bits.
#[derive(Clone, Copy, Debug, Default)]
pub struct PlaneRow {
    x0: f32,
    v0: f32,
    dx: f32,
    /// `dy (y − y0)` for the row's `y`.
    y_term: f32,
}

impl PlaneRow {
    /// The value at `x` on the row.
    #[inline(always)]
    pub fn eval(&self, x: f32) -> f32 {
        self.column_term(x) + self.y_term
    }

    /// `v0 + dx (x − x0)`: the part of [`PlaneRow::eval`] that every row of the plane
    /// shares at `x`, to which it adds its `y` term.
    #[inline(always)]
    pub fn column_term(&self, x: f32) -> f32 {
        self.v0 + self.dx * (x - self.x0)
    }

    /// The row's `y` term, the last addend of [`PlaneRow::eval`].
    #[inline(always)]
    pub fn y_term(&self) -> f32 {
        self.y_term
    }
}

impl Plane {
    pub fn constant(v: f32) -> Plane {
        Plane {
            v0: v,
            ..Plane::default()
        }
    }

    /// The value at screen position `(x, y)` (pixels).
    #[inline]
    pub fn eval(&self, x: f32, y: f32) -> f32 {
        self.along_row(y).eval(x)
    }

    /// The plane along the row at `y`, its `y` term formed once for the row's pixels.
    #[inline(always)]
    pub fn along_row(&self, y: f32) -> PlaneRow {
        PlaneRow {
            x0: self.x0,
            v0: self.v0,
            dx: self.dx,
            y_term: self.dy * (y - self.y0),
        }
    }

    /// The plane through three points `(x, y, v)`; `None` if they are collinear in `(x, y)`.
    pub fn through(p: [(f64, f64, f64); 3]) -> Option<Plane> {
        let (x0, y0, v0) = p[0];
        let (ux, uy, uv) = (p[1].0 - x0, p[1].1 - y0, p[1].2 - v0);
        let (wx, wy, wv) = (p[2].0 - x0, p[2].1 - y0, p[2].2 - v0);
        let det = ux * wy - uy * wx;
        if det == 0.0 {
            return None;
        }
        let dx = (uv * wy - uy * wv) / det;
        let dy = (ux * wv - uv * wx) / det;
        Some(Plane {
            x0: x0 as f32,
            y0: y0 as f32,
            v0: v0 as f32,
            dx: dx as f32,
            dy: dy as f32,
        })
    }

    /// Whether [`Plane::eval`] stays finite (and far from overflow) everywhere in `r`, one
    /// pixel of margin included: `|v0| + |dx|·max|x − x0| + |dy|·max|y − y0|` must be finite
    /// and below `f32::MAX / 4`, which bounds the `f32` sum of the three terms with room for
    /// its rounding.
    pub fn bounded_over(&self, r: &PixelRect) -> bool {
        let (sx, sy) = spans(r, self.x0, self.y0);
        self.bounded_by_spans(sx, sy)
    }

    /// [`Plane::bounded_over`], with its spans ([`spans`]) given.
    #[inline]
    fn bounded_by_spans(&self, sx: f64, sy: f64) -> bool {
        let bound =
            (self.v0 as f64).abs() + (self.dx as f64).abs() * sx + (self.dy as f64).abs() * sy;
        bound <= f32::MAX as f64 / 4.0
    }

    /// The plane that is `v0` at `(x0, y0)` and changes only along `(ux, uy)`, reaching
    /// `v1` at the other end of that vector.
    pub fn along(x0: f64, y0: f64, v0: f64, ux: f64, uy: f64, v1: f64) -> Plane {
        let len2 = ux * ux + uy * uy;
        let k = if len2 > 0.0 { (v1 - v0) / len2 } else { 0.0 };
        Plane {
            x0: x0 as f32,
            y0: y0 as f32,
            v0: v0 as f32,
            dx: (k * ux) as f32,
            dy: (k * uy) as f32,
        }
    }
}

/// An object's bounding lines side by side: lane `k` of each array is edge `k`'s
/// coefficient. The four distances of a pixel centre are then one vector evaluation
/// ([`super::distances_at`]), which the visibility pass asks for every entry it walks.
/// Every `|a|` and `|b|` is below [`EdgeLanes::MAX_DIRECTION`], so that they multiply as
/// 32-bit factors.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub struct EdgeLanes {
    /// The directions, below [`EdgeLanes::MAX_DIRECTION`] in magnitude: 32 bits hold them.
    pub(crate) a: [i32; MAX_EDGES],
    pub(crate) b: [i32; MAX_EDGES],
    pub(crate) c: [i64; MAX_EDGES],
}

impl EdgeLanes {
    /// The bound on the directions' magnitudes. A snapped primitive's are differences of
    /// two coordinates within ±[`MAX_COORD`](super::fixed::MAX_COORD), at most `2^24`.
    pub const MAX_DIRECTION: i64 = 1 << 30;

    /// # Panics
    /// If an edge's `|a|` or `|b|` is [`EdgeLanes::MAX_DIRECTION`] or more, which no
    /// snapped primitive's edge is.
    pub fn new(edges: [Edge; MAX_EDGES]) -> EdgeLanes {
        assert!(
            edges
                .iter()
                .all(|e| e.a.abs() < Self::MAX_DIRECTION && e.b.abs() < Self::MAX_DIRECTION),
            "edge directions beyond the snapped grid's: {edges:?}"
        );
        EdgeLanes {
            a: edges.map(|e| e.a as i32),
            b: edges.map(|e| e.b as i32),
            c: edges.map(|e| e.c),
        }
    }

    /// Edge `k`.
    #[inline(always)]
    pub fn get(&self, k: usize) -> Edge {
        Edge {
            a: self.a[k].into(),
            b: self.b[k].into(),
            c: self.c[k],
        }
    }

    /// The edges, one by one.
    #[inline]
    pub fn all(&self) -> [Edge; MAX_EDGES] {
        std::array::from_fn(|k| self.get(k))
    }
}

/// An object's planes side by side: the depth's in lane 0, the attribute's three in lanes 1
/// to 3, so that the visibility pass interpolates an entry's attribute in one vector
/// evaluation ([`AttrPlanes::eval`]) instead of three scalar ones. Each lane's operations
/// are [`Plane::eval`]'s, so each value has the same bits. Callgrind, per frame, against
/// three scalar planes: fine teapot 135.5 → 134.2 M instructions, bunny 311.4 → 309.4 M.
/// The scan reads the depth plane alone ([`ObjectSetup::depth`]), as five scalars (it
/// evaluated as a lane here, the scan ran 3.6 M more instructions a bunny frame).
///
/// All four planes have one reference point `(x0, y0)`: each object's are set up through
/// the same vertex (a triangle's first corner, a vector's start). Kept once, not per lane,
/// it saves 24 bytes, without which an object's registers would not fit 192.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct AttrPlanes {
    x0: f32,
    y0: f32,
    v0: [f32; 4],
    dx: [f32; 4],
    dy: [f32; 4],
}

impl AttrPlanes {
    /// The planes of an object's depth (lane 0) and attribute (lanes 1 to 3).
    ///
    /// # Panics
    /// If the planes' reference points are not all the depth plane's (bit for bit).
    pub fn new(depth: Plane, planes: [Plane; 3]) -> AttrPlanes {
        let point = |p: &Plane| (p.x0.to_bits(), p.y0.to_bits());
        assert!(
            planes.iter().all(|p| point(p) == point(&depth)),
            "an object's planes share one reference point: {depth:?} {planes:?}"
        );
        let [p0, p1, p2] = planes;
        let lanes = |f: fn(&Plane) -> f32| [f(&depth), f(&p0), f(&p1), f(&p2)];
        AttrPlanes {
            x0: depth.x0,
            y0: depth.y0,
            v0: lanes(|p| p.v0),
            dx: lanes(|p| p.dx),
            dy: lanes(|p| p.dy),
        }
    }

    /// The attribute's three planes.
    #[inline]
    pub fn planes(&self) -> [Plane; 3] {
        [1, 2, 3].map(|k| self.lane(k))
    }

    /// The plane in lane `k`.
    #[inline(always)]
    fn lane(&self, k: usize) -> Plane {
        Plane {
            x0: self.x0,
            y0: self.y0,
            v0: self.v0[k],
            dx: self.dx[k],
            dy: self.dy[k],
        }
    }

    /// Each plane's [`Plane::eval`] at `(x, y)`, the three side by side.
    #[inline(always)]
    pub fn eval(&self, x: f32, y: f32) -> [f32; 3] {
        use glam::Vec4;
        // Each field whole, as one load: built from its four values (`from_array`), when
        // lane 0 was unused, the compiler loaded each in two pieces.
        let lanes = |v: &[f32; 4]| Vec4::from(vector_load(v));
        let value = lanes(&self.v0)
            + lanes(&self.dx) * (Vec4::splat(x) - Vec4::splat(self.x0))
            + lanes(&self.dy) * (Vec4::splat(y) - Vec4::splat(self.y0));
        let [_, a0, a1, a2] = value.to_array();
        [a0, a1, a2]
    }
}

/// Four `f32` as one vector load.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn vector_load(v: &[f32; 4]) -> std::arch::x86_64::__m128 {
    // SAFETY: an unaligned 16-byte load of a `[f32; 4]`, which is 16 bytes; SSE is part
    // of every x86-64 CPU.
    unsafe { std::arch::x86_64::_mm_loadu_ps(v.as_ptr()) }
}

#[cfg(not(target_arch = "x86_64"))]
#[inline(always)]
fn vector_load(v: &[f32; 4]) -> [f32; 4] {
    *v
}

/// The largest distance, in x and in y, from `(x0, y0)` to a point of `r` widened by a pixel:
/// the spans of [`Plane::bounded_over`].
#[inline]
fn spans(r: &PixelRect, x0: f32, y0: f32) -> (f64, f64) {
    let span = |lo: i32, hi: i32, at: f32| {
        let (lo, hi, at) = (lo as f64 - 1.0, hi as f64 + 1.0, at as f64);
        (at - lo).abs().max((hi - at).abs())
    };
    (span(r.x0, r.x1, x0), span(r.y0, r.y1, y0))
}

/// A rectangle of pixels, `x0..x1 × y0..y1` (exclusive ends).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub struct PixelRect {
    pub x0: i32,
    pub y0: i32,
    pub x1: i32,
    pub y1: i32,
}

impl PixelRect {
    pub fn is_empty(&self) -> bool {
        self.x0 >= self.x1 || self.y0 >= self.y1
    }

    pub fn intersect(&self, o: &PixelRect) -> PixelRect {
        PixelRect {
            x0: self.x0.max(o.x0),
            y0: self.y0.max(o.y0),
            x1: self.x1.min(o.x1),
            y1: self.y1.min(o.y1),
        }
    }

    /// Whether pixel `(i, j)` lies in the rectangle.
    pub fn contains(&self, i: i32, j: i32) -> bool {
        i >= self.x0 && i < self.x1 && j >= self.y0 && j < self.y1
    }

    pub fn area(&self) -> u64 {
        if self.is_empty() {
            0
        } else {
            (self.x1 - self.x0) as u64 * (self.y1 - self.y0) as u64
        }
    }
}

/// The registers of an object processor holding one object: 192 bytes, three cache lines
/// exactly. The frame's objects are written by the geometry processor and read by binning,
/// the scan and the visibility pass, each object in turn (13 MB of them for the bunny), so
/// the lines an object takes are what those passes wait for: at 280 bytes, unaligned, an
/// object lay across five or six. Four lines (256 bytes) made the bunny's one-thread frames
/// 8 % faster (geometry, object processor pipeline and filter columns all less; the fine
/// teapot's frames 2 %); three, with the directions in 32 bits and the planes' one
/// reference point kept once, about 0.5 % more (within the noise), and 64 MB less to write
/// and read for a million triangles.
#[derive(Clone, Debug, PartialEq)]
#[repr(align(64))]
pub struct ObjectSetup {
    pub kind: PrimitiveKind,
    /// Bounding lines; `E ≥ 0` on all of them is inside.
    pub edges: EdgeLanes,
    /// Per edge, how far its value moves from the pixel centre to the farthest subpixel
    /// centre ([`Edge::subpixel_reach`]), kept because every classification needs it.
    pub reach: [i64; MAX_EDGES],
    /// Fixed-point bounding box of the primitive ([`ObjectSetup::bounds`]): `x` and `y` of
    /// the min corner, then of the max corner. Within the grid (±2^23) and a vector's half
    /// width (at most half of `MAX_VECTOR_WIDTH_PX`, 2^22 units) past it, so 32 bits hold
    /// them.
    bounds: [i32; 4],
    /// Pixels whose area meets the bounding box (not clipped to the screen).
    pub pixels: PixelRect,
    /// The interpolated attribute's planes, the normal (Phong) or the colour (Gouraud and
    /// the rest), in lanes 1 to 3, and in lane 0 the depth's, `z/w` in `[0, 1]` over the
    /// screen ([`ObjectSetup::depth`]).
    pub attr: AttrPlanes,
}

const _: () = assert!(std::mem::size_of::<ObjectSetup>() == 192);

impl ObjectSetup {
    /// Registers holding no object (no edges, no area): a slot to set an object up in.
    pub fn vacant() -> ObjectSetup {
        let plane = Plane::default();
        ObjectSetup {
            kind: PrimitiveKind::Triangle,
            edges: EdgeLanes::default(),
            reach: [0; MAX_EDGES],
            bounds: [0; 4],
            pixels: PixelRect::default(),
            attr: AttrPlanes::new(plane, [plane; 3]),
        }
    }

    /// The depth plane: `z/w` in `[0, 1]` over the screen.
    #[inline(always)]
    pub fn depth(&self) -> Plane {
        self.attr.lane(0)
    }

    /// Fixed-point bounding box of the primitive (min and max corner).
    #[inline]
    pub fn bounds(&self) -> (FixedPoint, FixedPoint) {
        let [x0, y0, x1, y1] = self.bounds.map(i64::from);
        (FixedPoint { x: x0, y: y0 }, FixedPoint { x: x1, y: y1 })
    }

    /// Sets the bounding box.
    ///
    /// # Panics
    /// If a coordinate is beyond 32 bits, which none of a primitive set up by the geometry
    /// processor is (its corners are snapped to the grid, a vector's sides reach at most
    /// half of `MAX_VECTOR_WIDTH_PX` past it): only a primitive built by hand far off the
    /// grid.
    #[inline]
    fn set_bounds(&mut self, (lo, hi): (FixedPoint, FixedPoint)) {
        let narrow =
            |v: i64| i32::try_from(v).unwrap_or_else(|_| panic!("a bound beyond 32 bits: {v}"));
        // Spelled out: as an array's `map` with this panicking closure, the four were a
        // call per primitive, out of line (0.12 M instructions a fine teapot frame).
        self.bounds = [narrow(lo.x), narrow(lo.y), narrow(hi.x), narrow(hi.y)];
    }

    /// Asks the CPU to bring the registers into the cache, for a scan that will soon read
    /// or write them.
    #[inline(always)]
    pub fn prefetch(&self) {
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
            let base = (self as *const ObjectSetup).cast::<i8>();
            for line in (0..std::mem::size_of::<ObjectSetup>()).step_by(64) {
                // SAFETY: a prefetch is only a hint: it never faults and reads nothing the
                // program sees, and the address is inside a live object.
                unsafe { _mm_prefetch::<_MM_HINT_T0>(base.add(line)) };
            }
        }
    }

    /// Per edge, how far the paper's grown-triangle classifier pushes the line out: half the
    /// pixel diagonal, in the edge's scaled units, rounded up (`half_diagonal`).
    ///
    /// Computed when asked, not kept in the registers: its square roots, in the set-up of
    /// every triangle, were 2.9 % of a bunny frame's cycles (perf, one thread) under the
    /// default classifier, which never reads it, and the 32 bytes it took were written and
    /// read with every object. Without them the geometry processor takes 4.3 ms instead of
    /// 5.1 ms of a one-thread bunny frame (fine teapot 0.93 instead of 1.1). The grown
    /// classifier's scan asks once per object and tile.
    #[inline]
    pub fn grow(&self) -> [i64; MAX_EDGES] {
        grow_all(&self.edges.all())
    }

    /// [`ObjectSetup::prefetch`] for the pixel box alone.
    #[inline(always)]
    pub fn prefetch_pixels(&self) {
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
            let at = (&self.pixels as *const PixelRect).cast::<i8>();
            // SAFETY: a prefetch is only a hint: it never faults and reads nothing the
            // program sees, and the address is inside a live object.
            unsafe { _mm_prefetch::<_MM_HINT_T0>(at) };
        }
    }

    /// Whether the depth and attribute planes evaluate to finite values over the object's
    /// pixels ([`Plane::bounded_over`]). For depth in `[0, 1]` and unit normals this always
    /// holds (with vertices within ±`MAX_COORD` and the smallest non-zero doubled area of
    /// 1 unit², `|dx|, |dy| < 2^34` and the value stays below 2^51); only attribute
    /// values beyond ~2^77 (a Gouraud colour of an absurd light) can fail it.
    pub fn planes_representable(&self) -> bool {
        surely_bounded(&self.attr, &self.pixels) || self.planes_bounded()
    }

    /// [`ObjectSetup::planes_representable`] without its cheap sufficient test: each plane's
    /// bound computed.
    #[cold]
    fn planes_bounded(&self) -> bool {
        // The planes share their reference point, so their spans are the same: computed
        // once.
        let (sx, sy) = spans(&self.pixels, self.attr.x0, self.attr.y0);
        (0..4).all(|k| self.attr.lane(k).bounded_by_spans(sx, sy))
    }
}

/// The largest value and slope, and the largest reference point and pixel box coordinate,
/// that [`surely_bounded`] accepts without computing the bound.
const SURE_VALUE: f32 = (1u64 << 60) as f32;
const SURE_REACH: i32 = 1 << 30;

/// A sufficient condition for [`Plane::bounded_over`] on every plane, cheap enough for every
/// triangle: with `|v0|, |dx|, |dy| ≤ 2^60` and the reference point and the box within
/// ±2^30 pixels, each span is at most `2^30 + 2^30 + 1` and the bound at most
/// `2^60 + 2·2^60·(2^31 + 1) < 2^93`, far below `f32::MAX / 4 ≈ 2^126` (rounding
/// included). A NaN fails every comparison, so it is left to the full check. The usual
/// triangle (depth in `[0, 1]`, unit normals, `|dx| < 2^34`) passes it.
#[inline]
fn surely_bounded(planes: &AttrPlanes, r: &PixelRect) -> bool {
    // The magnitude's bits order as the magnitude, and a NaN's lie above every finite
    // value's: a maximum of integers, which has no branch and cannot lose a NaN.
    let magnitude = |v: f32| v.to_bits() & !(1 << 31);
    let most = |v: &[f32]| v.iter().fold(0, |m, &v| m.max(magnitude(v)));
    let values = most(&planes.v0).max(most(&planes.dx)).max(most(&planes.dy));
    let points = most(&[planes.x0, planes.y0]);
    let pixels = [r.x0, r.y0, r.x1, r.y1].map(i32::unsigned_abs);
    values <= SURE_VALUE.to_bits()
        && points <= (SURE_REACH as f32).to_bits()
        && pixels.iter().all(|&c| c <= SURE_REACH as u32)
}

/// A screen-space vertex as the geometry processor hands it on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScreenVertex {
    pub pos: FixedPoint,
    /// `z/w` mapped to `[0, 1]`.
    pub depth: f32,
    pub attr: [f32; 3],
}

/// What every primitive processor does: load the OP's registers, or refuse a primitive that
/// covers no area on the grid.
pub trait PrimitiveProcessor {
    fn setup(&self) -> Option<ObjectSetup>;
}

/// A triangle (§4.4).
pub struct TrianglePrimitive {
    pub vertices: [ScreenVertex; 3],
}

/// A vector (line segment) of a given width in pixels: a thin rectangle with butt ends, so
/// it covers `width × length`.
pub struct VectorPrimitive {
    pub ends: [ScreenVertex; 2],
    pub width_px: f32,
}

/// Half the pixel diagonal in the scaled units of edge `(a, b)`: `|(a, b)| · 128 · √2`,
/// rounded up with a unit to spare, so the grown classifier is never malicious.
fn half_diagonal(e: &Edge) -> i64 {
    let norm = ((e.a as f64).powi(2) + (e.b as f64).powi(2)).sqrt();
    (norm * HALF_PIXEL as f64 * std::f64::consts::SQRT_2).ceil() as i64 + 1
}

fn pixel_rect(lo: FixedPoint, hi: FixedPoint) -> PixelRect {
    PixelRect {
        x0: lo.x.div_euclid(PIXEL) as i32,
        y0: lo.y.div_euclid(PIXEL) as i32,
        x1: hi.x.div_euclid(PIXEL) as i32 + 1,
        y1: hi.y.div_euclid(PIXEL) as i32 + 1,
    }
}

fn bounds_of(points: &[FixedPoint]) -> (FixedPoint, FixedPoint) {
    let lo = FixedPoint {
        x: points.iter().map(|p| p.x).min().unwrap_or(0),
        y: points.iter().map(|p| p.y).min().unwrap_or(0),
    };
    let hi = FixedPoint {
        x: points.iter().map(|p| p.x).max().unwrap_or(0),
        y: points.iter().map(|p| p.y).max().unwrap_or(0),
    };
    (lo, hi)
}

fn grow_all(edges: &[Edge; MAX_EDGES]) -> [i64; MAX_EDGES] {
    edges.map(|e| {
        if e.a == 0 && e.b == 0 {
            0
        } else {
            half_diagonal(&e)
        }
    })
}

fn px(v: &ScreenVertex) -> (f64, f64) {
    v.pos.to_pixels()
}

/// [`Plane::through`] a triangle's corners `xy` of its depth and of each attribute
/// component, `values[k]` being corner `k`'s depth and attribute: the [`AttrPlanes`], the
/// depth's in lane 0. The four share the corners' positions, and so the determinant;
/// where the build targets AVX2 they are formed side by side in four `f64` lanes, each
/// lane the operations of [`Plane::through`] in its order, so the same bits. `None` where
/// the corners are collinear.
#[inline(always)]
fn triangle_planes(xy: [(f64, f64); 3], values: [[f32; 4]; 3]) -> Option<AttrPlanes> {
    #[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
    {
        triangle_planes_avx2(xy, values)
    }
    #[cfg(not(all(target_arch = "x86_64", target_feature = "avx2")))]
    {
        triangle_planes_one_by_one(xy, values)
    }
}

/// [`triangle_planes`] plane by plane: the definition.
#[cfg_attr(
    all(target_arch = "x86_64", target_feature = "avx2", not(test)),
    allow(dead_code)
)]
fn triangle_planes_one_by_one(xy: [(f64, f64); 3], values: [[f32; 4]; 3]) -> Option<AttrPlanes> {
    let plane =
        |c: usize| Plane::through([0, 1, 2].map(|k| (xy[k].0, xy[k].1, values[k][c] as f64)));
    let (Some(depth), Some(a0), Some(a1), Some(a2)) = (plane(0), plane(1), plane(2), plane(3))
    else {
        return None;
    };
    Some(AttrPlanes::new(depth, [a0, a1, a2]))
}

/// [`triangle_planes`] in AVX2 lanes: lane `c` is plane `c` (the depth, then the
/// attribute's components), the corners' differences and the determinant formed once.
#[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
#[inline(always)]
fn triangle_planes_avx2(xy: [(f64, f64); 3], values: [[f32; 4]; 3]) -> Option<AttrPlanes> {
    use std::arch::x86_64::*;
    let (x0, y0) = xy[0];
    let (ux, uy) = (xy[1].0 - x0, xy[1].1 - y0);
    let (wx, wy) = (xy[2].0 - x0, xy[2].1 - y0);
    let det = ux * wy - uy * wx;
    if det == 0.0 {
        return None;
    }
    // SAFETY: the build targets AVX2 (this function's `cfg`); the loads read three
    // `[f32; 4]`, 16 bytes each, and the rest computes on registers.
    let [dx, dy] = unsafe {
        let corner = |k: usize| _mm256_cvtps_pd(_mm_loadu_ps(values[k].as_ptr()));
        let (v0, v1, v2) = (corner(0), corner(1), corner(2));
        let (uv, wv) = (_mm256_sub_pd(v1, v0), _mm256_sub_pd(v2, v0));
        let all = |x: f64| _mm256_set1_pd(x);
        let dx = _mm256_div_pd(
            _mm256_sub_pd(_mm256_mul_pd(uv, all(wy)), _mm256_mul_pd(all(uy), wv)),
            all(det),
        );
        let dy = _mm256_div_pd(
            _mm256_sub_pd(_mm256_mul_pd(all(ux), wv), _mm256_mul_pd(uv, all(wx))),
            all(det),
        );
        // The `as f32` of each lane (round to nearest).
        let narrow = |v: __m256d| std::mem::transmute::<__m128, [f32; 4]>(_mm256_cvtpd_ps(v));
        [narrow(dx), narrow(dy)]
    };
    // Through `f64` and back, a value is itself (a NaN stays a NaN, its payload as the
    // compiler pleases either way).
    let v0 = values[0];
    let (x0, y0) = (x0 as f32, y0 as f32);
    // Lane 0 of the planes is the depth's.
    Some(AttrPlanes { x0, y0, v0, dx, dy })
}

impl TrianglePrimitive {
    /// [`PrimitiveProcessor::setup`] into `out`, whatever it held, and then whether its
    /// planes are representable ([`ObjectSetup::planes_representable`]); `None` (with `out`
    /// partly overwritten) where `setup` gives `None`. The geometry processor sets up each
    /// triangle in its slot of the frame's objects, so the registers are written once, not
    /// built and then moved. Inlined into the geometry processor's loop (see
    /// `emit_screen_triangle`).
    #[inline(always)]
    pub fn setup_into(&self, out: &mut ObjectSetup) -> Option<bool> {
        let mut v = self.vertices;
        let area = doubled_area(v.map(|v| v.pos));
        if area == 0 {
            return None;
        }
        // Orient so that every edge function is positive inside.
        if area < 0 {
            v.swap(1, 2);
        }
        let p = v.map(|v| v.pos);
        // The corners in pixels, converted once for the four planes.
        let xy = v.map(|v| px(&v));
        let values = v.map(|v| [v.depth, v.attr[0], v.attr[1], v.attr[2]]);
        let attr = triangle_planes(xy, values)?;
        let (edges, reach) = triangle_edges(p);
        let bounds = bounds_of(&p);
        let pixels = pixel_rect(bounds.0, bounds.1);
        // Asked of the values at hand: read back from `out`, the check's wide loads waited
        // for the narrower stores that had just written them (a failed store forwarding,
        // 5 % of a bunny frame's cycles, perf).
        let surely = surely_bounded(&attr, &pixels);
        out.kind = PrimitiveKind::Triangle;
        out.edges = edges;
        out.reach = reach;
        out.set_bounds(bounds);
        out.pixels = pixels;
        out.attr = attr;
        Some(surely || out.planes_bounded())
    }
}

impl PrimitiveProcessor for TrianglePrimitive {
    fn setup(&self) -> Option<ObjectSetup> {
        let mut out = ObjectSetup::vacant();
        self.setup_into(&mut out).map(|_| out)
    }
}

impl PrimitiveProcessor for VectorPrimitive {
    fn setup(&self) -> Option<ObjectSetup> {
        let [s, e] = self.ends;
        let (p, q) = (s.pos, e.pos);
        let (dx, dy) = (q.x - p.x, q.y - p.y);
        if dx == 0 && dy == 0 {
            return None;
        }
        let length = ((dx as f64).powi(2) + (dy as f64).powi(2)).sqrt();
        // Side lines at ±width/2: E_side = ±cross(D, X − P) + (width/2)·|D|, in units.
        let half = (self.width_px as f64 * 0.5 * PIXEL as f64 * length).round() as i64;
        if half <= 0 {
            return None;
        }
        let edges = [
            Edge::through(p, -dy, dx, half),
            Edge::through(p, dy, -dx, half),
            Edge::through(p, dx, dy, 0),
            Edge::through(q, -dx, -dy, 0),
        ];
        // The rectangle's corners bound it; half-width offset perpendicular to D.
        let (nx, ny) = (-(dy as f64) / length, dx as f64 / length);
        let w = self.width_px as f64 * 0.5 * PIXEL as f64;
        let corners: Vec<FixedPoint> = [p, q]
            .iter()
            .flat_map(|c| {
                [-1.0, 1.0].map(|sgn| FixedPoint {
                    x: (c.x as f64 + sgn * w * nx).round() as i64,
                    y: (c.y as f64 + sgn * w * ny).round() as i64,
                })
            })
            .collect();
        let (lo, hi) = bounds_of(&corners);
        // Rounding the corners may lose a unit: widen the box by one.
        let bounds = (
            FixedPoint {
                x: lo.x - 1,
                y: lo.y - 1,
            },
            FixedPoint {
                x: hi.x + 1,
                y: hi.y + 1,
            },
        );
        let (x0, y0) = px(&s);
        let (x1, y1) = px(&e);
        let along = |a: f32, b: f32| Plane::along(x0, y0, a as f64, x1 - x0, y1 - y0, b as f64);
        let mut out = ObjectSetup {
            kind: PrimitiveKind::Vector,
            edges: EdgeLanes::new(edges),
            reach: edges.map(|e| e.subpixel_reach()),
            bounds: [0; 4],
            pixels: pixel_rect(bounds.0, bounds.1),
            attr: AttrPlanes::new(
                along(s.depth, e.depth),
                [0, 1, 2].map(|k| along(s.attr[k], e.attr[k])),
            ),
        };
        out.set_bounds(bounds);
        Some(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_rng::XorShift;

    /// The three lanes of an [`AttrPlanes`] evaluation are the three planes' scalar
    /// [`Plane::eval`]s, bit for bit, and [`AttrPlanes::planes`] gives back the planes it
    /// was made of: on random bit patterns of every field and point, and on planes of the
    /// usual sizes. A NaN is only asked to be a NaN: which operand's payload an `x86`
    /// operation keeps depends on the order the compiler gives commutative operands, and
    /// the renderer never evaluates a plane that `planes_representable` refuses.
    #[test]
    fn attribute_lanes_are_the_planes_one_by_one() {
        let mut rng = XorShift(0x2545_f491_4f6c_dd1d);
        let mut any = || f32::from_bits(rng.next_u64() as u32);
        let mut usual = XorShift(77);
        let mut small = move |scale: f32| (usual.next_u64() % 2001) as f32 / 1000.0 * scale - scale;
        for k in 0..20_000 {
            let (planes, x, y) = if k % 2 == 0 {
                let mut plane = || Plane {
                    x0: any(),
                    y0: any(),
                    v0: any(),
                    dx: any(),
                    dy: any(),
                };
                ([plane(), plane(), plane()], any(), any())
            } else {
                let mut plane = || Plane {
                    x0: small(512.0),
                    y0: small(512.0),
                    v0: small(1.0),
                    dx: small(0.5),
                    dy: small(0.5),
                };
                ([plane(), plane(), plane()], small(512.0), small(512.0))
            };
            // An object's planes share their reference point.
            let mut planes = planes;
            let (x0, y0) = (planes[0].x0, planes[0].y0);
            for p in &mut planes[1..] {
                (p.x0, p.y0) = (x0, y0);
            }
            let lanes = AttrPlanes::new(planes[1], planes);
            let bits = |v: f32| {
                if v.is_nan() {
                    f32::NAN.to_bits()
                } else {
                    v.to_bits()
                }
            };
            let one_by_one = planes.map(|p| bits(p.eval(x, y)));
            assert_eq!(lanes.eval(x, y).map(bits), one_by_one, "{planes:?} {x} {y}");
            assert_eq!(
                lanes.lane(0).eval(x, y).to_bits(),
                planes[1].eval(x, y).to_bits()
            );
            assert_eq!(
                lanes
                    .planes()
                    .map(|p| [p.x0, p.y0, p.v0, p.dx, p.dy].map(f32::to_bits)),
                planes.map(|p| [p.x0, p.y0, p.v0, p.dx, p.dy].map(f32::to_bits))
            );
        }
    }

    /// What `surely_bounded` accepts, `bounded_over` accepts: planes at its limits (values,
    /// slopes, reference points and box corners at ±the largest it takes) are bounded over
    /// the box; one step past a limit, or a NaN anywhere, and it leaves the answer to the
    /// full check.
    #[test]
    fn surely_bounded_planes_are_bounded() {
        let reach = SURE_REACH as f32;
        let at_limits = |sign: f32| Plane {
            x0: sign * reach,
            y0: -sign * reach,
            v0: sign * SURE_VALUE,
            dx: SURE_VALUE,
            dy: -SURE_VALUE,
        };
        let boxes = [
            PixelRect {
                x0: -SURE_REACH,
                y0: -SURE_REACH,
                x1: SURE_REACH,
                y1: SURE_REACH,
            },
            PixelRect {
                x0: 3,
                y0: -2,
                x1: 9,
                y1: 4,
            },
        ];
        for r in boxes {
            for sign in [1.0, -1.0] {
                let p = at_limits(sign);
                assert!(surely_bounded(&AttrPlanes::new(p, [p; 3]), &r));
                assert!(p.bounded_over(&r));
                // `q` past a limit, as the depth or one of the attribute's planes (the others
                // `p` at `q`'s reference point, which the planes share).
                let past = |f: &dyn Fn(&mut Plane)| {
                    let mut q = p;
                    f(&mut q);
                    let other = Plane {
                        x0: q.x0,
                        y0: q.y0,
                        ..p
                    };
                    !surely_bounded(&AttrPlanes::new(other, [other, q, other]), &r)
                        && !surely_bounded(&AttrPlanes::new(q, [other; 3]), &r)
                };
                let above = |v: f32| v * (1.0 + f32::EPSILON);
                assert!(past(&|q| q.v0 = above(q.v0)));
                assert!(past(&|q| q.dy = above(q.dy)));
                assert!(past(&|q| q.x0 = above(q.x0)));
                assert!(past(&|q| q.dx = f32::NAN));
                assert!(past(&|q| q.y0 = f32::NAN));
            }
            let mut wide = r;
            wide.x1 = SURE_REACH + 1;
            let p = Plane::constant(0.5);
            assert!(!surely_bounded(&AttrPlanes::new(p, [p; 3]), &wide));
        }
    }

    /// An object's registers give back the box and the depth plane they were set with, at
    /// the ends of the range of coordinates a primitive's box can have (the grid's, and the
    /// widest vector's half width past it).
    #[test]
    fn an_objects_bounds_and_depth_are_what_it_was_set_up_with() {
        use crate::geometry::MAX_VECTOR_WIDTH_PX;
        use crate::opp::fixed::{MAX_COORD, PIXEL};
        let far = MAX_COORD + (MAX_VECTOR_WIDTH_PX as i64 / 2) * PIXEL + 2;
        let mut o = ObjectSetup::vacant();
        for (lo, hi) in [(-far, far), (far, -far), (0, 1), (-3, 5)] {
            let bounds = (
                FixedPoint { x: lo, y: hi },
                FixedPoint {
                    x: hi - 1,
                    y: lo + 1,
                },
            );
            o.set_bounds(bounds);
            assert_eq!(o.bounds(), bounds);
        }
        let depth = Plane {
            x0: 1.5,
            y0: -2.0,
            v0: 0.25,
            dx: 1e-3,
            dy: -4e-4,
        };
        let attr = [0.1, 0.2, 0.3].map(|v| Plane {
            v0: v,
            dx: -v,
            ..depth
        });
        o.attr = AttrPlanes::new(depth, attr);
        assert_eq!(o.depth(), depth);
        assert_eq!(o.attr.planes(), attr);
    }

    /// A triangle's four planes side by side are [`Plane::through`] plane by plane, bit for
    /// bit (a NaN only asked to be a NaN: its payload is the compiler's to choose on either
    /// path), and collinear corners give none: over corners on the pixel grid and off it,
    /// and values from the usual to the extreme (zeros of both signs, subnormals, the
    /// largest, infinities, NaNs).
    #[test]
    fn triangle_planes_are_each_planes_own() {
        let mut rng = XorShift(0x3c6e_f372_fe94_f82b);
        let specials = [
            0.0f32,
            -0.0,
            1e-40,
            f32::MAX,
            -f32::MAX,
            f32::INFINITY,
            f32::NAN,
            f32::from_bits(0x7f80_0001),
            1.0,
        ];
        let value = |rng: &mut XorShift| match rng.next_u64() % 6 {
            0 => specials[(rng.next_u64() % specials.len() as u64) as usize],
            _ => (rng.next_u64() >> 40) as f32 / (1u64 << 20) as f32 - 8.0,
        };
        let bits = |p: &Plane| {
            [p.x0, p.y0, p.v0, p.dx, p.dy].map(|v| if v.is_nan() { u32::MAX } else { v.to_bits() })
        };
        let (mut planes, mut collinear) = (0, 0);
        for round in 0..20_000 {
            let scale = [4.0, 600.0, 1e6][round % 3];
            let mut corner = || {
                let mut c = || (rng.next_u64() % 100_000) as f64 / 100_000.0 * scale;
                (c(), c())
            };
            let mut xy = [corner(), corner(), corner()];
            if round % 11 == 0 {
                xy[2] = (2.0 * xy[1].0 - xy[0].0, 2.0 * xy[1].1 - xy[0].1);
            }
            let values: [[f32; 4]; 3] =
                std::array::from_fn(|_| std::array::from_fn(|_| value(&mut rng)));
            let expected = triangle_planes_one_by_one(xy, values);
            let got = triangle_planes(xy, values);
            match (got, expected) {
                (None, None) => collinear += 1,
                (Some(attr), Some(a)) => {
                    // The depth's plane in lane 0, the attribute's in lanes 1 to 3.
                    assert_eq!(bits(&attr.lane(0)), bits(&a.lane(0)), "{xy:?} {values:?}");
                    for (p, q) in attr.planes().iter().zip(&a.planes()) {
                        assert_eq!(bits(p), bits(q), "{xy:?} {values:?}");
                    }
                    planes += 1;
                }
                (got, expected) => panic!("{xy:?} {values:?}: {got:?} against {expected:?}"),
            }
        }
        assert!(planes > 15_000 && collinear > 500, "{planes} {collinear}");
    }

    /// `planes_representable` must answer as `bounded_over` plane by plane, whether the planes
    /// share their reference point (the shortcut) or not.
    #[test]
    fn planes_representable_is_bounded_over_for_every_plane() {
        let mut o = ObjectSetup::vacant();
        o.pixels = PixelRect {
            x0: -3,
            y0: 2,
            x1: 40,
            y1: 9,
        };
        let big = f32::MAX / 64.0;
        for (x0, y0) in [(7.5, 3.25), (-1e30, 2.0)] {
            for (k, dx) in [(0, 1.0), (2, big), (3, -big), (1, f32::NAN)] {
                let mut planes = [Plane::constant(0.5); 4];
                for p in &mut planes {
                    (p.x0, p.y0) = (x0, y0);
                }
                planes[k].dx = dx;
                o.attr = AttrPlanes::new(planes[0], [planes[1], planes[2], planes[3]]);
                let one_by_one = planes.iter().all(|p| p.bounded_over(&o.pixels));
                assert_eq!(o.planes_representable(), one_by_one, "{x0} {k} {dx}");
            }
        }
    }

    /// A box beyond 32 bits, which no primitive the geometry processor sets up has, is
    /// refused rather than wrapped.
    #[test]
    #[should_panic(expected = "a bound beyond 32 bits")]
    fn a_box_beyond_32_bits_is_refused() {
        let far = FixedPoint { x: 1 << 31, y: 0 };
        ObjectSetup::vacant().set_bounds((FixedPoint { x: 0, y: 0 }, far));
    }

    /// The planes of one object share one reference point: planes that do not are refused.
    #[test]
    #[should_panic(expected = "share one reference point")]
    fn planes_of_different_reference_points_are_refused() {
        let depth = Plane::constant(0.5);
        let attr = Plane { y0: 1.0, ..depth };
        AttrPlanes::new(depth, [depth, attr, depth]);
    }
}
