//! `x^m` for the specular light-source processor (§5.2.2): exactly, or from a look-up
//! table, which is how the paper proposes to realise it in hardware.
//!
//! In: `x ∈ [0, 1]` (a clamped dot product) and the exponent. Out: `x^m`.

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
            Power::Exact => x.powf(m),
            Power::Table(t) => {
                let pos = x.clamp(0.0, 1.0) * (t.len() - 1) as f32;
                let k = (pos as usize).min(t.len() - 2);
                let f = pos - k as f32;
                t[k] + (t[k + 1] - t[k]) * f
            }
        }
    }
}
