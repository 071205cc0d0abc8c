//! An object processor's edge distances in vector lanes: the four distances of one pixel
//! side by side, stepped along a scanline and classified in a handful of instructions.
//!
//! In: the centre distances of a pixel ([`super::distances_at`]), the per-edge step of one
//! pixel to the right ([`super::step_right`]) and the classifier's per-edge margins. Out:
//! the same distances and the same classes as the scalar functions ([`super::step_right`],
//! [`super::coverage::against_margins`]), lane for lane: the sums are the same wrapping
//! `i64` sums, and a sign bit is what the scalar compare with zero reads. Built for AVX2
//! (the workspace targets x86-64-v3); elsewhere the lanes are a plain array and the
//! functions the scalar ones.

use super::coverage::Coverage;
use super::MAX_EDGES;

// SAFETY (every `unsafe` block below): the blocks call AVX2 intrinsics that only compute on
// registers (no pointers). They are compiled only when the whole build targets AVX2
// (`cfg(target_feature = "avx2")`), in which case the compiler emits AVX2 instructions in
// all of this crate's code anyway: a CPU without AVX2 could not run the crate at all, so
// these blocks add no requirement (the `proof` binary checks the CPU before it starts).
#[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
mod imp {
    use super::{Coverage, MAX_EDGES};
    use std::arch::x86_64::*;

    /// Four `i64` lanes, one per edge.
    #[derive(Clone, Copy)]
    pub struct Lanes(__m256i);

    impl Lanes {
        #[inline(always)]
        pub fn new(v: [i64; MAX_EDGES]) -> Lanes {
            Lanes(unsafe { _mm256_set_epi64x(v[3], v[2], v[1], v[0]) })
        }

        #[inline(always)]
        pub fn plus(self, other: Lanes) -> Lanes {
            Lanes(unsafe { _mm256_add_epi64(self.0, other.0) })
        }

        pub fn to_array(self) -> [i64; MAX_EDGES] {
            unsafe {
                [
                    _mm256_extract_epi64::<0>(self.0),
                    _mm256_extract_epi64::<1>(self.0),
                    _mm256_extract_epi64::<2>(self.0),
                    _mm256_extract_epi64::<3>(self.0),
                ]
            }
        }

        /// `None` when `d + margin < 0` in some lane, `Full` when `d − margin ≥ 0` in every
        /// lane, else `Partial`.
        #[inline(always)]
        pub fn against(self, margin: Lanes) -> Coverage {
            // The lanes' sign bits, of `d + margin` and of `d − margin`.
            let (outside, not_inside) = unsafe {
                let sign = |v: __m256i| _mm256_movemask_pd(_mm256_castsi256_pd(v));
                (
                    sign(_mm256_add_epi64(self.0, margin.0)),
                    sign(_mm256_sub_epi64(self.0, margin.0)),
                )
            };
            if outside != 0 {
                Coverage::None
            } else if not_inside == 0 {
                Coverage::Full
            } else {
                Coverage::Partial
            }
        }
    }
}

#[cfg(not(all(target_arch = "x86_64", target_feature = "avx2")))]
mod imp {
    use super::{Coverage, MAX_EDGES};

    /// Four `i64` lanes, one per edge.
    #[derive(Clone, Copy)]
    pub struct Lanes([i64; MAX_EDGES]);

    impl Lanes {
        #[inline(always)]
        pub fn new(v: [i64; MAX_EDGES]) -> Lanes {
            Lanes(v)
        }

        #[inline(always)]
        pub fn plus(self, other: Lanes) -> Lanes {
            Lanes(std::array::from_fn(|k| self.0[k].wrapping_add(other.0[k])))
        }

        pub fn to_array(self) -> [i64; MAX_EDGES] {
            self.0
        }

        #[inline(always)]
        pub fn against(self, margin: Lanes) -> Coverage {
            crate::opp::coverage::against_margins(&self.0, &margin.0)
        }
    }
}

pub use imp::Lanes;

impl std::ops::Add for Lanes {
    type Output = Lanes;

    /// Lane by lane, wrapping (the distances stay far from overflow: see `fixed`).
    #[inline(always)]
    fn add(self, other: Lanes) -> Lanes {
        self.plus(other)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::opp::coverage::against_margins;

    /// Lane for lane the scalar sums and classes, on values around zero and the margins
    /// (where the classes change) and on large ones.
    #[test]
    fn lanes_classify_and_step_as_the_scalar_functions() {
        let mut rng = crate::test_rng::XorShift(0x9e37_79b9_7f4a_7c15);
        let mut next = || rng.next_u64();
        let pick = |r: u64| -> i64 {
            match r % 4 {
                0 => (r >> 8) as i64 % 7 - 3,
                1 => (r >> 8) as i64 % 1000 - 500,
                2 => (r >> 8) as i64 % (1 << 50),
                _ => -((r >> 8) as i64 % (1 << 50)),
            }
        };
        for _ in 0..100_000 {
            let d: [i64; MAX_EDGES] = std::array::from_fn(|_| pick(next()));
            let m: [i64; MAX_EDGES] = std::array::from_fn(|_| pick(next()).abs());
            let s: [i64; MAX_EDGES] = std::array::from_fn(|_| pick(next()));
            let lanes = Lanes::new(d);
            assert_eq!(
                lanes.against(Lanes::new(m)),
                against_margins(&d, &m),
                "{d:?} {m:?}"
            );
            assert_eq!(lanes.to_array(), d);
            let stepped: [i64; MAX_EDGES] = std::array::from_fn(|k| d[k] + s[k]);
            assert_eq!((lanes + Lanes::new(s)).to_array(), stepped);
            // The margin itself is where `Full` begins and `None` ends.
            assert_eq!(
                Lanes::new(m).against(Lanes::new(m)),
                against_margins(&m, &m)
            );
        }
    }
}
