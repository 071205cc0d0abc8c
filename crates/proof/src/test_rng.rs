//! A small deterministic generator for the unit tests' random inputs (xorshift64), so that
//! every test draws the same values on every run and machine.

/// Xorshift64 with the given (non-zero) seed.
pub struct XorShift(pub u64);

impl XorShift {
    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
}
