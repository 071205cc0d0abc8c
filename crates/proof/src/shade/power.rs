//! `x^m` for the specular light-source processor (§5.2.2): exactly, or from a look-up
//! table, which is how the paper proposes to realise it in hardware.
//!
//! In: `x ∈ [0, 1]` (a clamped dot product) and the exponent. Out: `x^m`.
//!
//! "Exactly" is [`powf`]: glibc's `powf` (the algorithm of Arm's optimized-routines, as
//! glibc 2.36's FMA variant computes it, which is what `f32::powf` calls on x86-64 Linux),
//! written out so that a batch of lanes can run it side by side ([`powf_main_path`]), and
//! so that its bits no longer depend on which `libm` the program meets.

use crate::vector_unit::VectorUnit;

/// How one material's light-source processors raise to the power `m`.
#[derive(Clone, Debug, PartialEq)]
pub enum Power {
    Exact,
    /// `table[k] = (k / (n − 1))^m`, linearly interpolated between entries.
    Table(Vec<f32>),
}

impl Power {
    pub fn table(m: f32, entries: u32) -> Power {
        let n = entries.max(2);
        Power::Table(
            (0..n)
                .map(|k| (k as f32 / (n - 1) as f32).powf(m))
                .collect(),
        )
    }

    #[inline]
    pub fn pow(&self, x: f32, m: f32) -> f32 {
        // The diffuse processors are the `m = 1` case: no power at all.
        if m == 1.0 {
            return x;
        }
        match self {
            Power::Exact => powf(x, m),
            Power::Table(t) => table_lookup(t, x),
        }
    }

    /// Into each lane of `out`, [`Power::pow`] of the same lane of `x` if its bit in
    /// `wanted` is set, else 0. Exact powers run [`powf_main_path`] side by side over each
    /// group of eight lanes with a wanted one, the last, short one padded (a select, not a
    /// branch, so that the loop vectorises), and call `f32::powf` only for the wanted lanes
    /// off its path; tables, and `m = 1`, go lane by lane. `x` and `out` are as long as each
    /// other, at most 64 lanes, and `wanted` has no bit at or past their length.
    ///
    /// On the AVX-512 and AVX2 `unit`s (where the CPU has them), exact powers take the main
    /// path in explicit vector steps, the same operations with the tables in registers
    /// (looked up by permutes, not loaded lane by lane as the compiler's loop does).
    #[inline(always)]
    pub fn pow_lanes(&self, unit: VectorUnit, x: &[f32], m: f32, wanted: u64, out: &mut [f32]) {
        #[cfg(target_arch = "x86_64")]
        if unit == VectorUnit::Avx512 && *self == Power::Exact && m != 1.0 && unit.is_available() {
            // SAFETY: `pow_lanes_avx512` requires AVX-512F alone, which the CPU has (just
            // asked).
            return unsafe { pow_lanes_avx512(x, m, wanted, out) };
        }
        #[cfg(target_arch = "x86_64")]
        if unit == VectorUnit::Avx2 && *self == Power::Exact && m != 1.0 && unit.is_available() {
            // SAFETY: `pow_lanes_avx2` requires AVX2 and FMA, which the CPU has (just
            // asked: the unit is both).
            return unsafe { pow_lanes_avx2(x, m, wanted, out) };
        }
        self.pow_lanes_by_lane(x, m, wanted, out)
    }

    /// [`Power::pow_lanes`] as a loop over lanes, which the compiler vectorises.
    #[inline(always)]
    fn pow_lanes_by_lane(&self, x: &[f32], m: f32, wanted: u64, out: &mut [f32]) {
        if *self == Power::Exact && m != 1.0 {
            return pow_lanes_in_groups(x, m, wanted, out, powf_main_path_group);
        }
        let mut one_by_one = wanted;
        if let (Power::Table(t), false) = (self, m == 1.0) {
            // Every lane looks its value up, without a branch per wanted lane.
            for (k, (&x, out)) in x.iter().zip(out.iter_mut()).enumerate() {
                let value = table_lookup(t, x);
                *out = if wanted >> k & 1 == 1 { value } else { 0.0 };
            }
            one_by_one = 0;
        } else {
            out.fill(0.0);
        }
        while one_by_one != 0 {
            let k = one_by_one.trailing_zeros() as usize;
            out[k] = self.pow(x[k], m);
            one_by_one &= one_by_one - 1;
        }
    }
}

/// `(k / (n − 1))^m` interpolated linearly at `x` (clamped to `[0, 1]`) in a table of
/// `n ≥ 2` entries.
#[inline(always)]
fn table_lookup(t: &[f32], x: f32) -> f32 {
    let pos = x.clamp(0.0, 1.0) * (t.len() - 1) as f32;
    let k = (pos as usize).min(t.len() - 2);
    let f = pos - k as f32;
    t[k] + (t[k + 1] - t[k]) * f
}

/// The lanes [`pow_lanes_in_groups`] raises at a time, on every path.
const GROUP: usize = 8;

/// [`powf_main_path`] of a group's lanes into `out`, each wanted one (its bit in `wanted`)
/// its value and the others 0, as the compiler vectorises it; returns the lanes on the path.
#[inline(always)]
fn powf_main_path_group(x: &[f32; GROUP], y: f32, wanted: u8, out: &mut [f32; GROUP]) -> u8 {
    let mut on_path = 0u8;
    for k in 0..GROUP {
        let (value, on) = powf_main_path(x[k], y);
        out[k] = if wanted >> k & 1 == 1 { value } else { 0.0 };
        on_path |= u8::from(on) << k;
    }
    on_path
}

/// `x^y`, bit for bit what glibc's `powf` returns: its main path ([`powf_main_path`]) where
/// that applies, else `f32::powf` (zero, subnormal, negative or non-finite `x`, a zero or
/// non-finite `y`, and results near or beyond the range of `f32`).
#[inline]
pub fn powf(x: f32, y: f32) -> f32 {
    match powf_main_path(x, y) {
        (value, true) => value,
        (_, false) => x.powf(y),
    }
}

/// glibc's `powf` on its main path: `x` positive and normal, `y` non-zero and finite, and
/// `|y·log2 x| < 126`. Returns the value and whether the inputs are on that path (if not,
/// the value means nothing). Without branches, so that a loop over lanes vectorises.
///
/// The same operations in the same order as glibc 2.36's `__powf_fma` (disassembled),
/// with its tables: `log2 x` from a 16-entry table and a degree-5 polynomial in `f64`,
/// then `2^(y·log2 x)` from a 32-entry table and a degree-3 polynomial. `mul_add` is a
/// fused multiply-add, one rounding, wherever glibc's compiler fused one.
#[inline(always)]
pub fn powf_main_path(x: f32, y: f32) -> (f32, bool) {
    let ix = x.to_bits();
    let x_normal = ix.wrapping_sub(0x0080_0000) < 0x7f80_0000 - 0x0080_0000;
    let y_zero_inf_nan = zero_or_not_finite(y);

    // log2(x) = k + log2(c) + log2(z/c), with z in [0x1.6p-1, 0x1.6p0) and 1/c from a
    // table indexed by z's leading mantissa bits.
    let tmp = ix.wrapping_sub(0x3f33_0000);
    let (invc, logc) = LOG2_TABLE[((tmp >> 19) & 15) as usize];
    let top = tmp & 0xff80_0000;
    let z = f32::from_bits(ix.wrapping_sub(top)) as f64;
    let k = ((top as i32) >> 23) as f64;
    let r = z.mul_add(f64::from_bits(invc), -1.0);
    let y0 = f64::from_bits(logc) + k;
    let [a0, a1, a2, a3, a4] = LOG2_POLY.map(f64::from_bits);
    let r2 = r * r;
    let p_hi = r.mul_add(a0, a1);
    let p_mid = r.mul_add(a2, a3);
    let r4 = r2 * r2;
    let q = r.mul_add(a4, y0);
    let q = r2.mul_add(p_mid, q);
    let log2_x = p_hi.mul_add(r4, q);

    let y_log2_x = y as f64 * log2_x;
    let in_range = (y_log2_x.to_bits() >> 47) & 0xffff <= 0x80be;

    // 2^t = 2^(ki/32) · 2^r with |r| ≤ 1/64.
    let shift = f64::from_bits(EXP2_SHIFT);
    let kd = y_log2_x + shift;
    let ki = kd.to_bits();
    let r = y_log2_x - (kd - shift);
    let scale = f64::from_bits(EXP2_TABLE[(ki & 31) as usize].wrapping_add(ki << 47));
    let [c0, c1, c2] = EXP2_POLY.map(f64::from_bits);
    let p = r.mul_add(c0, c1);
    let r2 = r * r;
    let q = r.mul_add(c2, 1.0);
    let value = (p.mul_add(r2, q) * scale) as f32;
    (value, x_normal & !y_zero_inf_nan & in_range)
}

/// Whether `y` is ±0, ±∞ or NaN (off [`powf_main_path`] for every `x`), as glibc asks it:
/// `2·bits − 1` wraps for zero and reaches the exponent's all-ones for the others.
#[inline(always)]
fn zero_or_not_finite(y: f32) -> bool {
    y.to_bits().wrapping_mul(2).wrapping_sub(1) >= 2 * 0x7f80_0000 - 1
}

/// [`powf_main_path`]'s [`LOG2_TABLE`] as its two columns, `1/c` and `log2 c`, formed when
/// compiled, for the vector paths' lookups.
#[cfg(target_arch = "x86_64")]
const LOG2_COLUMNS: [[u64; 16]; 2] = {
    let mut columns = [[0; 16]; 2];
    let mut k = 0;
    while k < 16 {
        (columns[0][k], columns[1][k]) = LOG2_TABLE[k];
        k += 1;
    }
    columns
};

/// [`Power::pow_lanes`] of [`Power::Exact`] with `m ≠ 1`, eight lanes at a time by `group`,
/// which writes each wanted lane's [`powf_main_path`] value (its bit in the `u8`) and 0 in
/// the others, and returns the lanes on the path. A group with no wanted lane is skipped,
/// the last, short one padded, and the wanted lanes off the main path go to `f32::powf`.
#[inline(always)]
fn pow_lanes_in_groups(
    x: &[f32],
    m: f32,
    wanted: u64,
    out: &mut [f32],
    mut group: impl FnMut(&[f32; GROUP], f32, u8, &mut [f32; GROUP]) -> u8,
) {
    debug_assert_eq!(x.len(), out.len(), "a lane of `out` for each of `x`");
    // The short last group's padding lanes are never wanted.
    debug_assert!(
        x.len() >= 64 || wanted >> x.len() == 0,
        "wanted lanes past `x`"
    );
    // By groups, so that a group with no wanted lane (a third or so of a batch's lanes
    // want no power, and they come in runs: a batch's entries are neighbouring pixels')
    // costs no power at all.
    let n = x.len().min(out.len());
    let mut off_path = 0u64;
    let mut at = 0;
    while at + GROUP <= n {
        let lanes_wanted = (wanted >> at) as u8;
        let (lanes, values) = (&x[at..at + GROUP], &mut out[at..at + GROUP]);
        if lanes_wanted == 0 {
            values.fill(0.0);
        } else {
            let (lanes, values) = (lanes.try_into().unwrap(), values.try_into().unwrap());
            let on_path = group(lanes, m, lanes_wanted, values);
            off_path |= u64::from(lanes_wanted & !on_path) << at;
        }
        at += GROUP;
    }
    let lanes_wanted = if at < n { (wanted >> at) as u8 } else { 0 };
    if lanes_wanted == 0 {
        out[at..n].fill(0.0);
    } else {
        // The last, short group, padded (only its own lanes are wanted).
        let (mut padded, mut raised) = ([1.0; GROUP], [0.0; GROUP]);
        padded[..n - at].copy_from_slice(&x[at..n]);
        let on_path = group(&padded, m, lanes_wanted, &mut raised);
        out[at..n].copy_from_slice(&raised[..n - at]);
        off_path |= u64::from(lanes_wanted & !on_path) << at;
    }
    while off_path != 0 {
        let k = off_path.trailing_zeros() as usize;
        out[k] = powf(x[k], m);
        off_path &= off_path - 1;
    }
}

/// [`pow_lanes_in_groups`] by [`powf_main_path_x8`].
///
/// # Safety
/// The CPU must have AVX-512F.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn pow_lanes_avx512(x: &[f32], m: f32, wanted: u64, out: &mut [f32]) {
    use std::arch::x86_64::*;
    let tables = Tables::load();
    pow_lanes_in_groups(x, m, wanted, out, |lanes, m, lanes_wanted, values| {
        // SAFETY: the load takes the eight `f32` of an array of eight.
        let lanes = unsafe { _mm256_loadu_ps(lanes.as_ptr()) };
        let (value, on_path) = powf_main_path_x8(&tables, lanes, m);
        let value = _mm512_cvtpd_ps(_mm512_maskz_mov_pd(lanes_wanted, value));
        // SAFETY: as the load.
        unsafe { _mm256_storeu_ps(values.as_mut_ptr(), value) };
        on_path
    })
}

/// [`pow_lanes_in_groups`] by [`powf_main_path_avx2`].
///
/// # Safety
/// The CPU must have AVX2 and FMA.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn pow_lanes_avx2(x: &[f32], m: f32, wanted: u64, out: &mut [f32]) {
    use std::arch::x86_64::*;
    let tables = Tables2::load();
    let bits = _mm256_setr_epi32(1, 2, 4, 8, 16, 32, 64, 128);
    pow_lanes_in_groups(x, m, wanted, out, |lanes, m, lanes_wanted, values| {
        // SAFETY: the load takes the eight `f32` of an array of eight.
        let lanes = unsafe { _mm256_loadu_ps(lanes.as_ptr()) };
        let (value, on_path) = powf_main_path_avx2(&tables, lanes, m);
        // All ones in the wanted lanes, so that the others become +0.
        let wanted = _mm256_and_si256(_mm256_set1_epi32(i32::from(lanes_wanted)), bits);
        let keep = _mm256_cmpgt_epi32(wanted, _mm256_setzero_si256());
        let value = _mm256_and_ps(value, _mm256_castsi256_ps(keep));
        // SAFETY: as the load.
        unsafe { _mm256_storeu_ps(values.as_mut_ptr(), value) };
        on_path
    })
}

/// [`powf_main_path`]'s tables for AVX2's 32-bit permutes: each `u64` column split into
/// its low and high halves, eight entries a register.
#[cfg(target_arch = "x86_64")]
struct Tables2 {
    invc: [[std::arch::x86_64::__m256i; 2]; 2],
    logc: [[std::arch::x86_64::__m256i; 2]; 2],
    exp2: [[std::arch::x86_64::__m256i; 4]; 2],
}

#[cfg(target_arch = "x86_64")]
impl Tables2 {
    #[target_feature(enable = "avx2")]
    fn load() -> Tables2 {
        use std::arch::x86_64::*;
        /// The tables' columns as `[low halves, high halves]`, formed when compiled.
        const fn halves<const N: usize>(column: [u64; N]) -> [[u32; N]; 2] {
            let mut out = [[0; N]; 2];
            let mut k = 0;
            while k < N {
                out[0][k] = column[k] as u32;
                out[1][k] = (column[k] >> 32) as u32;
                k += 1;
            }
            out
        }
        const INVC: [[u32; 16]; 2] = halves(LOG2_COLUMNS[0]);
        const LOGC: [[u32; 16]; 2] = halves(LOG2_COLUMNS[1]);
        const EXP2: [[u32; 32]; 2] = halves(EXP2_TABLE);
        // SAFETY: each load reads eight `u32` of a 16- or 32-entry array, from a multiple
        // of eight.
        let eight =
            |t: &[u32], at: usize| unsafe { _mm256_loadu_si256(t[at..at + 8].as_ptr().cast()) };
        Tables2 {
            invc: INVC.map(|h| [0, 8].map(|at| eight(&h, at))),
            logc: LOGC.map(|h| [0, 8].map(|at| eight(&h, at))),
            exp2: EXP2.map(|h| [0, 8, 16, 24].map(|at| eight(&h, at))),
        }
    }
}

/// Eight `u32` entries of a 16-entry column half, by the indices `i` (`0..16`) and `high`,
/// `i`'s bit 3 in each lane's sign.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
fn look_up_16(
    t: &[std::arch::x86_64::__m256i; 2],
    i: std::arch::x86_64::__m256i,
    high: std::arch::x86_64::__m256,
) -> std::arch::x86_64::__m256 {
    use std::arch::x86_64::*;
    let low = _mm256_castsi256_ps(_mm256_permutevar8x32_epi32(t[0], i));
    let top = _mm256_castsi256_ps(_mm256_permutevar8x32_epi32(t[1], i));
    _mm256_blendv_ps(low, top, high)
}

/// Eight `u64` lanes, as two registers of four in lane order, from their low and high
/// halves, eight `u32` lanes each.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
fn join_halves(
    low: std::arch::x86_64::__m256,
    high: std::arch::x86_64::__m256,
) -> [std::arch::x86_64::__m256d; 2] {
    use std::arch::x86_64::*;
    let (low, high) = (_mm256_castps_si256(low), _mm256_castps_si256(high));
    // Within each 128-bit half: lanes 0, 1 and 4, 5; then 2, 3 and 6, 7.
    let a = _mm256_unpacklo_epi32(low, high);
    let b = _mm256_unpackhi_epi32(low, high);
    [
        _mm256_castsi256_pd(_mm256_permute2x128_si256::<0x20>(a, b)),
        _mm256_castsi256_pd(_mm256_permute2x128_si256::<0x31>(a, b)),
    ]
}

/// [`powf_main_path`] of eight lanes `x` (and the one exponent `y`) on AVX2, in two
/// registers of four `f64` lanes: the same operations in the same order (`mul_add` as
/// `vfmadd`, the conversions as `as` rounds), so the same bits. Returns the values rounded
/// to `f32` and a bit per lane on the path.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[inline]
fn powf_main_path_avx2(
    t: &Tables2,
    x: std::arch::x86_64::__m256,
    y: f32,
) -> (std::arch::x86_64::__m256, u8) {
    use std::arch::x86_64::*;
    let int = |v: u32| _mm256_set1_epi32(v as i32);
    let float = |bits: u64| _mm256_set1_pd(f64::from_bits(bits));
    let ix = _mm256_castps_si256(x);
    // Unsigned `a < b` as a signed compare of both with their top bits flipped.
    let flip = int(0x8000_0000);
    let x_normal = _mm256_cmpgt_epi32(
        _mm256_xor_si256(int(0x7f80_0000 - 0x0080_0000), flip),
        _mm256_xor_si256(_mm256_sub_epi32(ix, int(0x0080_0000)), flip),
    );
    let x_normal = _mm256_movemask_ps(_mm256_castsi256_ps(x_normal)) as u8;
    let y_zero_inf_nan = zero_or_not_finite(y);

    let tmp = _mm256_sub_epi32(ix, int(0x3f33_0000));
    let i = _mm256_and_si256(_mm256_srli_epi32::<19>(tmp), int(15));
    let high = _mm256_castsi256_ps(_mm256_slli_epi32::<28>(i));
    let invc = join_halves(
        look_up_16(&t.invc[0], i, high),
        look_up_16(&t.invc[1], i, high),
    );
    let logc = join_halves(
        look_up_16(&t.logc[0], i, high),
        look_up_16(&t.logc[1], i, high),
    );
    let top = _mm256_and_si256(tmp, int(0xff80_0000));
    let z_f32 = _mm256_castsi256_ps(_mm256_sub_epi32(ix, top));
    let k_i32 = _mm256_srai_epi32::<23>(top);
    let z = [
        _mm256_cvtps_pd(_mm256_castps256_ps128(z_f32)),
        _mm256_cvtps_pd(_mm256_extractf128_ps::<1>(z_f32)),
    ];
    let k = [
        _mm256_cvtepi32_pd(_mm256_castsi256_si128(k_i32)),
        _mm256_cvtepi32_pd(_mm256_extracti128_si256::<1>(k_i32)),
    ];
    let [a0, a1, a2, a3, a4] = LOG2_POLY.map(float);
    let shift = float(EXP2_SHIFT);
    let yd = _mm256_set1_pd(y as f64);
    let mut y_log2_x = [_mm256_setzero_pd(); 2];
    let mut in_range = 0u8;
    for h in 0..2 {
        let r = _mm256_fmadd_pd(z[h], invc[h], _mm256_set1_pd(-1.0));
        let y0 = _mm256_add_pd(logc[h], k[h]);
        let r2 = _mm256_mul_pd(r, r);
        let p_hi = _mm256_fmadd_pd(r, a0, a1);
        let p_mid = _mm256_fmadd_pd(r, a2, a3);
        let r4 = _mm256_mul_pd(r2, r2);
        let q = _mm256_fmadd_pd(r, a4, y0);
        let q = _mm256_fmadd_pd(r2, p_mid, q);
        let log2_x = _mm256_fmadd_pd(p_hi, r4, q);
        y_log2_x[h] = _mm256_mul_pd(yd, log2_x);
        let exponent = _mm256_and_si256(
            _mm256_srli_epi64::<47>(_mm256_castpd_si256(y_log2_x[h])),
            _mm256_set1_epi64x(0xffff),
        );
        let beyond = _mm256_cmpgt_epi64(exponent, _mm256_set1_epi64x(0x80be));
        in_range |= ((!_mm256_movemask_pd(_mm256_castsi256_pd(beyond)) & 15) as u8) << (4 * h);
    }
    let kd = y_log2_x.map(|v| _mm256_add_pd(v, shift));
    // The eight lanes' `ki & 31` as `u32` lanes: the low halves of both registers.
    let evens = _mm256_setr_epi32(0, 2, 4, 6, 0, 2, 4, 6);
    let low = kd.map(|v| _mm256_permutevar8x32_epi32(_mm256_castpd_si256(v), evens));
    let j = _mm256_and_si256(_mm256_blend_epi32::<0xf0>(low[0], low[1]), int(31));
    let bit3 = _mm256_castsi256_ps(_mm256_slli_epi32::<28>(j));
    let bit4 = _mm256_castsi256_ps(_mm256_slli_epi32::<27>(j));
    let look_up_32 = |t: &[__m256i; 4]| {
        let first = look_up_16(&[t[0], t[1]], j, bit3);
        let second = look_up_16(&[t[2], t[3]], j, bit3);
        _mm256_blendv_ps(first, second, bit4)
    };
    let entry = join_halves(look_up_32(&t.exp2[0]), look_up_32(&t.exp2[1]));
    let [c0, c1, c2] = EXP2_POLY.map(float);
    let mut value = [_mm_setzero_ps(); 2];
    for h in 0..2 {
        let ki = _mm256_castpd_si256(kd[h]);
        let r = _mm256_sub_pd(y_log2_x[h], _mm256_sub_pd(kd[h], shift));
        let scale = _mm256_castsi256_pd(_mm256_add_epi64(
            _mm256_castpd_si256(entry[h]),
            _mm256_slli_epi64::<47>(ki),
        ));
        let p = _mm256_fmadd_pd(r, c0, c1);
        let r2 = _mm256_mul_pd(r, r);
        let q = _mm256_fmadd_pd(r, c2, _mm256_set1_pd(1.0));
        value[h] = _mm256_cvtpd_ps(_mm256_mul_pd(_mm256_fmadd_pd(p, r2, q), scale));
    }
    let on_path = if y_zero_inf_nan {
        0
    } else {
        x_normal & in_range
    };
    (_mm256_set_m128(value[1], value[0]), on_path)
}

/// [`powf_main_path`]'s tables in 512-bit registers, eight entries each: a lookup is a
/// permute of two of them (four for the 32 entries of `2^(i/32)`), not a gather from memory.
#[cfg(target_arch = "x86_64")]
struct Tables {
    invc: [std::arch::x86_64::__m512d; 2],
    logc: [std::arch::x86_64::__m512d; 2],
    exp2: [std::arch::x86_64::__m512i; 4],
}

#[cfg(target_arch = "x86_64")]
impl Tables {
    #[target_feature(enable = "avx512f")]
    fn load() -> Tables {
        use std::arch::x86_64::*;
        // SAFETY: each load reads eight `u64` of a 16- or 32-entry array, from a multiple
        // of eight.
        let eight =
            |t: &[u64], at: usize| unsafe { _mm512_loadu_si512(t[at..at + 8].as_ptr().cast()) };
        let [invc, logc] = &LOG2_COLUMNS;
        Tables {
            invc: [0, 8].map(|at| _mm512_castsi512_pd(eight(invc, at))),
            logc: [0, 8].map(|at| _mm512_castsi512_pd(eight(logc, at))),
            exp2: [0, 8, 16, 24].map(|at| eight(&EXP2_TABLE, at)),
        }
    }
}

/// [`powf_main_path`] of eight lanes `x` (and the one exponent `y`), in `f64` lanes: the
/// same operations in the same order (`mul_add` as `vfmadd`, the conversions as `as`
/// rounds), so the same bits. Returns the values before the final rounding to `f32` and
/// a bit per lane on the path.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
#[inline]
fn powf_main_path_x8(
    t: &Tables,
    x: std::arch::x86_64::__m256,
    y: f32,
) -> (std::arch::x86_64::__m512d, u8) {
    use std::arch::x86_64::*;
    let int = |v: u32| _mm256_set1_epi32(v as i32);
    let wide = |v: u64| _mm512_set1_epi64(v as i64);
    let float = |bits: u64| _mm512_set1_pd(f64::from_bits(bits));
    let ix = _mm256_castps_si256(x);
    let x_normal = _mm512_cmplt_epu64_mask(
        _mm512_cvtepu32_epi64(_mm256_sub_epi32(ix, int(0x0080_0000))),
        wide(0x7f80_0000 - 0x0080_0000),
    );
    let y_zero_inf_nan = zero_or_not_finite(y);

    let tmp = _mm256_sub_epi32(ix, int(0x3f33_0000));
    let i = _mm512_cvtepu32_epi64(_mm256_and_si256(_mm256_srli_epi32::<19>(tmp), int(15)));
    let invc = _mm512_permutex2var_pd(t.invc[0], i, t.invc[1]);
    let logc = _mm512_permutex2var_pd(t.logc[0], i, t.logc[1]);
    let top = _mm256_and_si256(tmp, int(0xff80_0000));
    let z = _mm512_cvtps_pd(_mm256_castsi256_ps(_mm256_sub_epi32(ix, top)));
    let k = _mm512_cvtepi32_pd(_mm256_srai_epi32::<23>(top));
    let r = _mm512_fmadd_pd(z, invc, _mm512_set1_pd(-1.0));
    let y0 = _mm512_add_pd(logc, k);
    let [a0, a1, a2, a3, a4] = LOG2_POLY.map(float);
    let r2 = _mm512_mul_pd(r, r);
    let p_hi = _mm512_fmadd_pd(r, a0, a1);
    let p_mid = _mm512_fmadd_pd(r, a2, a3);
    let r4 = _mm512_mul_pd(r2, r2);
    let q = _mm512_fmadd_pd(r, a4, y0);
    let q = _mm512_fmadd_pd(r2, p_mid, q);
    let log2_x = _mm512_fmadd_pd(p_hi, r4, q);

    let y_log2_x = _mm512_mul_pd(_mm512_set1_pd(y as f64), log2_x);
    let exponent = _mm512_and_si512(
        _mm512_srli_epi64::<47>(_mm512_castpd_si512(y_log2_x)),
        wide(0xffff),
    );
    let in_range = _mm512_cmple_epu64_mask(exponent, wide(0x80be));

    let shift = float(EXP2_SHIFT);
    let kd = _mm512_add_pd(y_log2_x, shift);
    let ki = _mm512_castpd_si512(kd);
    let r = _mm512_sub_pd(y_log2_x, _mm512_sub_pd(kd, shift));
    let j = _mm512_and_si512(ki, wide(31));
    let low = _mm512_permutex2var_epi64(t.exp2[0], j, t.exp2[1]);
    let high = _mm512_permutex2var_epi64(t.exp2[2], j, t.exp2[3]);
    let entry = _mm512_mask_blend_epi64(_mm512_test_epi64_mask(j, wide(16)), low, high);
    let scale = _mm512_castsi512_pd(_mm512_add_epi64(entry, _mm512_slli_epi64::<47>(ki)));
    let [c0, c1, c2] = EXP2_POLY.map(float);
    let p = _mm512_fmadd_pd(r, c0, c1);
    let r2 = _mm512_mul_pd(r, r);
    let q = _mm512_fmadd_pd(r, c2, _mm512_set1_pd(1.0));
    let value = _mm512_mul_pd(_mm512_fmadd_pd(p, r2, q), scale);
    let on_path = if y_zero_inf_nan {
        0
    } else {
        x_normal & in_range
    };
    (value, on_path)
}

/// glibc's `__powf_log2_data`: `(1/c, log2 c)` as bits, for the 16 subintervals of `z`.
const LOG2_TABLE: [(u64, u64); 16] = [
    (0x3ff661ec79f8f3be, 0xbfdefec65b963019),
    (0x3ff571ed4aaf883d, 0xbfdb0b6832d4fca4),
    (0x3ff49539f0f010b0, 0xbfd7418b0a1fb77b),
    (0x3ff3c995b0b80385, 0xbfd39de91a6dcf7b),
    (0x3ff30d190c8864a5, 0xbfd01d9bf3f2b631),
    (0x3ff25e227b0b8ea0, 0xbfc97c1d1b3b7af0),
    (0x3ff1bb4a4a1a343f, 0xbfc2f9e393af3c9f),
    (0x3ff12358f08ae5ba, 0xbfb960cbbf788d5c),
    (0x3ff0953f419900a7, 0xbfaa6f9db6475fce),
    (0x3ff0000000000000, 0x0000000000000000),
    (0x3fee608cfd9a47ac, 0x3fb338ca9f24f53d),
    (0x3feca4b31f026aa0, 0x3fc476a9543891ba),
    (0x3feb2036576afce6, 0x3fce840b4ac4e4d2),
    (0x3fe9c2d163a1aa2d, 0x3fd40645f0c6651c),
    (0x3fe886e6037841ed, 0x3fd88e9c2c1b9ff8),
    (0x3fe767dcf5534862, 0x3fdce0a44eb17bcc),
];

/// The coefficients of `log2(1 + r)`'s polynomial, highest first, as bits.
const LOG2_POLY: [u64; 5] = [
    0x3fd27616c9496e0b,
    0xbfd71969a075c67a,
    0x3fdec70a6ca7badd,
    0xbfe7154748bef6c8,
    0x3ff71547652ab82b,
];

/// glibc's `__exp2f_data.tab`: `2^(i/32)` as bits, less `i/32` in the exponent field.
const EXP2_TABLE: [u64; 32] = [
    0x3ff0000000000000,
    0x3fefd9b0d3158574,
    0x3fefb5586cf9890f,
    0x3fef9301d0125b51,
    0x3fef72b83c7d517b,
    0x3fef54873168b9aa,
    0x3fef387a6e756238,
    0x3fef1e9df51fdee1,
    0x3fef06fe0a31b715,
    0x3feef1a7373aa9cb,
    0x3feedea64c123422,
    0x3feece086061892d,
    0x3feebfdad5362a27,
    0x3feeb42b569d4f82,
    0x3feeab07dd485429,
    0x3feea47eb03a5585,
    0x3feea09e667f3bcd,
    0x3fee9f75e8ec5f74,
    0x3feea11473eb0187,
    0x3feea589994cce13,
    0x3feeace5422aa0db,
    0x3feeb737b0cdc5e5,
    0x3feec49182a3f090,
    0x3feed503b23e255d,
    0x3feee89f995ad3ad,
    0x3feeff76f2fb5e47,
    0x3fef199bdd85529c,
    0x3fef3720dcef9069,
    0x3fef5818dcfba487,
    0x3fef7c97337b9b5f,
    0x3fefa4afa2a490da,
    0x3fefd0765b6e4540,
];

/// `0x1.8p52 / 32`: adding it rounds to a multiple of 1/32 and leaves that in the low bits.
const EXP2_SHIFT: u64 = 0x42e8000000000000;

/// The coefficients of `2^r`'s polynomial (after the constant 1), as bits.
const EXP2_POLY: [u64; 3] = [0x3fac6af84b912394, 0x3fcebfce50fac4f3, 0x3fe62e42ff0c52d6];

#[cfg(test)]
mod tests {
    use super::*;

    /// Lanes raised together are [`Power::pow`] lane by lane where wanted and zero
    /// elsewhere, for exact and table powers, the diffuse `m = 1` and any `x` (negative,
    /// above 1, NaN, infinite, subnormal).
    #[test]
    fn lanes_are_powers_one_by_one() {
        let mut rng = crate::test_rng::XorShift(0x6a09_e667_f3bc_c909);
        let specials = [0.0f32, -0.0, 1.0, -0.5, 1.5, f32::NAN, f32::INFINITY, 1e-40];
        for round in 0..2000 {
            let x: Vec<f32> = (0..64)
                .map(|k| match rng.next_u64() % 8 {
                    0 => specials[k % specials.len()],
                    _ => (rng.next_u64() >> 40) as f32 / (1u64 << 24) as f32,
                })
                .collect();
            // Some rounds want few lanes, or none of some groups of eight, as batches do.
            let wanted = match round % 3 {
                0 => rng.next_u64(),
                1 => rng.next_u64() & rng.next_u64() & rng.next_u64(),
                _ => {
                    let groups = rng.next_u64();
                    let kept = (0..8)
                        .filter(|g| groups >> g & 1 == 1)
                        .fold(0u64, |kept, g| kept | 0xff << (8 * g));
                    rng.next_u64() & kept
                }
            };
            // The scenes' exponents, and those off the main path for every `x` (zero,
            // non-finite) or for some (negative, huge: results beyond the range).
            let m = [
                1.0,
                3.0,
                30.0,
                0.5,
                -3.0,
                0.0,
                1e30,
                f32::INFINITY,
                f32::NAN,
                100.0,
            ][round % 10];
            // Runs of every length, so that the eight-lane path meets every tail.
            let len = [64, 63, 9, 8, 7, 1, 0][round % 7];
            let x = &x[..len];
            // Only lanes of the run are ever wanted.
            let wanted = wanted & u64::MAX.checked_shr(64 - len as u32).unwrap_or(0);
            for power in [Power::Exact, Power::table(m, 17), Power::table(m, 2)] {
                let mut by_lane = vec![f32::NAN; len];
                power.pow_lanes_by_lane(x, m, wanted, &mut by_lane);
                // Each unit the CPU has: eight lanes at a time on AVX-512.
                for unit in VectorUnit::available() {
                    let mut out = vec![f32::NAN; len];
                    power.pow_lanes(unit, x, m, wanted, &mut out);
                    for (k, (&x, &got)) in x.iter().zip(&out).enumerate() {
                        let expected = if wanted >> k & 1 == 1 {
                            power.pow(x, m)
                        } else {
                            0.0
                        };
                        let at = format!("x {x}, m {m}, lane {k} of {len} on {unit:?}");
                        assert_eq!(got.to_bits(), expected.to_bits(), "{at}");
                        assert_eq!(by_lane[k].to_bits(), expected.to_bits(), "{at}");
                    }
                }
            }
        }
    }

    /// Bit for bit `f32::powf` (glibc's, on the x86-64 Linux this is built for) on every
    /// `step`-th `f32` in `[0, top]` and around the path's edges, for exponents `ms`.
    fn check_powf_is_libms(step: usize, top: f32, ms: &[f32]) {
        let edges = [
            0.0f32,
            -0.0,
            1e-45,
            1.1754942e-38,
            f32::MIN_POSITIVE,
            1.0,
            f32::MAX,
        ];
        let odd = [-1.0, -0.5, f32::INFINITY, f32::NAN];
        for &m in ms {
            let xs = (0..=top.to_bits()).step_by(step).map(f32::from_bits);
            for x in xs.chain(edges).chain(odd) {
                assert_eq!(powf(x, m).to_bits(), x.powf(m).to_bits(), "{x:e}^{m:e}");
            }
        }
    }

    /// One `f32` in 997 of `[0, 2]`, for exponents of scenes and awkward ones (tiny, huge,
    /// negative, fractional, non-finite).
    #[cfg(all(target_arch = "x86_64", target_os = "linux", target_env = "gnu"))]
    #[test]
    fn powf_is_libms_sampled() {
        let exponents = [
            30.0f32,
            20.0,
            40.0,
            2.0,
            1.0,
            0.5,
            7.25,
            100.0,
            1e-7,
            3e4,
            -3.0,
            -0.5,
            0.0,
            -0.0,
            f32::INFINITY,
            f32::NAN,
            1.0e30,
        ];
        check_powf_is_libms(997, 2.0, &exponents);
    }

    /// Every `f32` of `[0, 1]` (where `N·H` lies) for the scenes' exponents: about 10^9
    /// per exponent, so run by hand: `cargo test --release -p proof --lib -- --ignored
    /// powf_is_libms`.
    #[cfg(all(target_arch = "x86_64", target_os = "linux", target_env = "gnu"))]
    #[test]
    #[ignore = "exhaustive, minutes in release; the sampled test runs always"]
    fn powf_is_libms() {
        check_powf_is_libms(1, 1.0, &[20.0, 30.0, 40.0]);
    }
}
