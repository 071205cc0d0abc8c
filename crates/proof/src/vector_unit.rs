//! The CPU's vector units, asked in one place: which a kernel with several compiled
//! versions may run on (the shading stage's batches, [`crate::shade`]; the list rule's
//! sort of short lists, [`crate::opp::comparator`]; the geometry processor's vertex pass,
//! [`crate::geometry`]), and the lanes such kernels loop over (`Lanes3`).
//!
//! In: nothing (the CPU's features, detected at run time and cached by the standard
//! library). Out: whether a unit is there, and the widest that is.

/// The vector registers a kernel is compiled for. Each runs the same operations in the
/// same order, none fusing a multiply and an add on its own (Rust never contracts; `powf`'s
/// fused steps are explicit `mul_add`s), so all give the same bits; a wider one only does
/// more lanes at once (AVX-512 against AVX2: shading 20 % faster on both peer scenes, one
/// thread).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VectorUnit {
    /// What the build targets, whatever the CPU.
    Portable,
    /// 256-bit AVX2, with FMA (every AVX2 CPU of AMD's and Intel's has it).
    Avx2,
    /// 512-bit AVX-512 (the foundation instructions).
    Avx512,
}

impl VectorUnit {
    /// Every unit, narrowest first.
    const ALL: [VectorUnit; 3] = [VectorUnit::Portable, VectorUnit::Avx2, VectorUnit::Avx512];

    /// Whether this CPU has the unit (the one place that asks the CPU).
    #[inline]
    pub fn is_available(self) -> bool {
        match self {
            VectorUnit::Portable => true,
            #[cfg(target_arch = "x86_64")]
            VectorUnit::Avx2 => {
                std::arch::is_x86_feature_detected!("avx2")
                    && std::arch::is_x86_feature_detected!("fma")
            }
            #[cfg(target_arch = "x86_64")]
            VectorUnit::Avx512 => std::arch::is_x86_feature_detected!("avx512f"),
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        }
    }

    /// Every unit this CPU has, narrowest first.
    pub fn available() -> impl Iterator<Item = VectorUnit> {
        VectorUnit::ALL.into_iter().filter(|u| u.is_available())
    }

    /// The widest unit this CPU has.
    pub fn best() -> VectorUnit {
        VectorUnit::available()
            .last()
            .expect("the portable unit is always there")
    }
}

/// A vector of three components, as [`Lanes3`] holds it.
pub(crate) trait Triple: Copy {
    type Scalar: Copy + Default;
    fn from_parts(parts: [Self::Scalar; 3]) -> Self;
    fn parts(self) -> [Self::Scalar; 3];
}

impl Triple for glam::Vec3 {
    type Scalar = f32;
    #[inline(always)]
    fn from_parts(parts: [f32; 3]) -> Self {
        glam::Vec3::from_array(parts)
    }
    #[inline(always)]
    fn parts(self) -> [f32; 3] {
        self.to_array()
    }
}

impl Triple for glam::DVec3 {
    type Scalar = f64;
    #[inline(always)]
    fn from_parts(parts: [f64; 3]) -> Self {
        glam::DVec3::from_array(parts)
    }
    #[inline(always)]
    fn parts(self) -> [f64; 3] {
        self.to_array()
    }
}

/// `N` vectors of three components, one array per component: the layout in which a loop
/// over the lanes of a scalar function vectorises (the shading batch's, the vertex pass's).
#[derive(Clone, Copy)]
pub(crate) struct Lanes3<V: Triple, const N: usize> {
    x: [V::Scalar; N],
    y: [V::Scalar; N],
    z: [V::Scalar; N],
}

impl<V: Triple, const N: usize> Default for Lanes3<V, N> {
    fn default() -> Self {
        let zero = [V::Scalar::default(); N];
        Lanes3 {
            x: zero,
            y: zero,
            z: zero,
        }
    }
}

impl<V: Triple, const N: usize> Lanes3<V, N> {
    #[inline(always)]
    pub(crate) fn get(&self, k: usize) -> V {
        V::from_parts([self.x[k], self.y[k], self.z[k]])
    }

    #[inline(always)]
    pub(crate) fn set(&mut self, k: usize, v: V) {
        [self.x[k], self.y[k], self.z[k]] = v.parts();
    }

    /// Lane `k`'s third component alone.
    #[inline(always)]
    pub(crate) fn set_z(&mut self, k: usize, z: V::Scalar) {
        self.z[k] = z;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_best_unit_is_the_widest_available() {
        assert_eq!(Some(VectorUnit::best()), VectorUnit::available().last());
    }
}
