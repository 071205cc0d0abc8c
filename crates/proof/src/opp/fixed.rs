//! Fixed-point screen coordinates, edges in normal form, and subpixel masks.
//!
//! In: screen-space vertices snapped by the geometry processor. Out: exact integer edge
//! functions whose signs decide every coverage question (§4.4, §4.5, §6.1).
//!
//! Screen coordinates are integers in units of 1/256 pixel (`FRAC_BITS = 8`). Pixel `(i, j)`
//! spans `[256 i, 256 i + 256)`; its centre is at `256 i + 128`, and the centre of subpixel
//! `(a, b)` is at `(256 i + 32 a + 16, 256 j + 32 b + 16)` — on the grid, so every
//! subpixel decision is exact.

/// Fractional bits of a snapped screen coordinate.
pub const FRAC_BITS: u32 = 8;
/// One pixel in fixed-point units.
pub const PIXEL: i64 = 1 << FRAC_BITS;
/// Half a pixel: the offset of the pixel centre from its corner.
pub const HALF_PIXEL: i64 = PIXEL / 2;
/// One subpixel (8 per pixel side).
pub const SUBPIXEL: i64 = PIXEL / 8;
/// The largest offset of a subpixel centre from the pixel centre, per axis (3.5 subpixels).
pub const SUBPIXEL_REACH: i64 = HALF_PIXEL - SUBPIXEL / 2;

/// Largest magnitude of a snapped coordinate the geometry processor may hand on; clipping
/// against the guard band keeps every vertex inside it, so edge arithmetic never overflows
/// `i64` (coefficients < 2^25, products < 2^50).
pub const MAX_COORD: i64 = 1 << 23;

/// A screen-space vertex on the fixed-point grid.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct FixedPoint {
    pub x: i64,
    pub y: i64,
}

impl FixedPoint {
    /// Snaps a screen position (in pixels) to the grid; `None` if it is not finite or lies
    /// outside `±MAX_COORD`.
    pub fn snap(x: f64, y: f64) -> Option<FixedPoint> {
        let (fx, fy) = FixedPoint::grid_units(x, y);
        FixedPoint::fits(fx, fy).then(|| FixedPoint::from_grid_units(fx, fy))
    }

    /// [`FixedPoint::snap`]'s first step: the position in grid units, rounded (half away
    /// from zero), still as floats.
    #[inline(always)]
    pub(crate) fn grid_units(x: f64, y: f64) -> (f64, f64) {
        ((x * PIXEL as f64).round(), (y * PIXEL as f64).round())
    }

    /// Whether rounded grid units lie on the grid (within `±MAX_COORD`; NaN does not).
    #[inline(always)]
    pub(crate) fn fits(fx: f64, fy: f64) -> bool {
        let limit = MAX_COORD as f64;
        fx.abs() <= limit && fy.abs() <= limit
    }

    /// The point of grid units that [`FixedPoint::fits`].
    #[inline(always)]
    pub(crate) fn from_grid_units(fx: f64, fy: f64) -> FixedPoint {
        debug_assert!(FixedPoint::fits(fx, fy));
        FixedPoint {
            x: fx as i64,
            y: fy as i64,
        }
    }

    /// The position in pixels.
    pub fn to_pixels(self) -> (f64, f64) {
        (self.x as f64 / PIXEL as f64, self.y as f64 / PIXEL as f64)
    }
}

/// Twice the signed area of a triangle in fixed-point units²; positive when the vertices
/// run so that every edge function (below) is positive inside.
pub fn doubled_area(v: [FixedPoint; 3]) -> i64 {
    (v[1].x - v[0].x) * (v[2].y - v[0].y) - (v[1].y - v[0].y) * (v[2].x - v[0].x)
}

/// One bounding line in the paper's normal form, scaled to integers:
/// `E(x, y) = a·x + b·y + c`, with `(a, b)` proportional to `(cos α, sin α)` and `E ≥ 0`
/// inside. The fill rule is folded into `c`, so `E ≥ 0` is the whole inside test.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub struct Edge {
    pub a: i64,
    pub b: i64,
    pub c: i64,
}

impl Edge {
    /// The edge through `p` with inside direction `(a, b)`: `E = a (x − p.x) + b (y − p.y)`,
    /// then the top-left fill rule. A point exactly on the line is inside only if the edge
    /// is a "top-left" one (`a > 0`, or `a = 0` and `b > 0`); this is the same as testing
    /// the point nudged by `(ε, ε²)`, so two triangles sharing an edge, or a fan around a
    /// vertex, claim every grid point exactly once.
    pub fn through(p: FixedPoint, a: i64, b: i64, offset: i64) -> Edge {
        let top_left = a > 0 || (a == 0 && b > 0);
        let c = offset - a * p.x - b * p.y - i64::from(!top_left);
        Edge { a, b, c }
    }

    /// The edge from `p` to `q`; inside is on the left of `p → q` in (x right, y down)
    /// coordinates when the triangle's `doubled_area` is positive.
    pub fn from_to(p: FixedPoint, q: FixedPoint) -> Edge {
        Edge::through(p, p.y - q.y, q.x - p.x, 0)
    }

    /// `E` at a fixed-point position.
    #[inline]
    pub fn eval(&self, x: i64, y: i64) -> i64 {
        self.a * x + self.b * y + self.c
    }

    /// `E` at the centre of pixel `(i, j)`: the distance `d` the OPP hands on (§6.1), scaled.
    #[inline]
    pub fn at_pixel_centre(&self, i: i32, j: i32) -> i64 {
        self.eval(i as i64 * PIXEL + HALF_PIXEL, j as i64 * PIXEL + HALF_PIXEL)
    }

    /// How far `E` can move from the pixel centre to any subpixel centre of the pixel.
    #[inline]
    pub fn subpixel_reach(&self) -> i64 {
        (self.a.abs() + self.b.abs()) * SUBPIXEL_REACH
    }
}

/// The 8×8 subpixel mask of one pixel: bit `b·8 + a` is subpixel `(a, b)`, `a` to the right,
/// `b` down.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub struct SubpixelMask(pub u64);

impl SubpixelMask {
    pub const EMPTY: SubpixelMask = SubpixelMask(0);
    pub const FULL: SubpixelMask = SubpixelMask(u64::MAX);

    #[inline]
    pub fn count(self) -> u32 {
        self.0.count_ones()
    }

    #[inline]
    pub fn is_empty(self) -> bool {
        self.0 == 0
    }

    #[inline]
    pub fn is_full(self) -> bool {
        self.0 == u64::MAX
    }

    #[inline]
    pub fn contains(self, a: u32, b: u32) -> bool {
        self.0 >> (b * 8 + a) & 1 == 1
    }

    /// The mask as an 8×8 picture, `#` for a set bit, rows top to bottom.
    pub fn picture(self) -> String {
        (0..8)
            .map(|b| {
                (0..8)
                    .map(|a| if self.contains(a, b) { '#' } else { '.' })
                    .collect::<String>()
            })
            .collect::<Vec<_>>()
            .join("\n")
    }
}

impl std::ops::BitAnd for SubpixelMask {
    type Output = SubpixelMask;
    fn bitand(self, rhs: Self) -> Self {
        SubpixelMask(self.0 & rhs.0)
    }
}

impl std::ops::BitOr for SubpixelMask {
    type Output = SubpixelMask;
    fn bitor(self, rhs: Self) -> Self {
        SubpixelMask(self.0 | rhs.0)
    }
}

impl std::ops::Not for SubpixelMask {
    type Output = SubpixelMask;
    fn not(self) -> Self {
        SubpixelMask(!self.0)
    }
}
