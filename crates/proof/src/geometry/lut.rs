//! The look-up tables between the stages (§3.1): per-object constants the geometry
//! processor writes before the frame, so list entries need not carry them.
//!
//! In: written by the geometry processor. Out: read by object id in the shading and filter
//! stages (material, opacity, what the interpolated attribute means).

use crate::scene::Material;
use crate::shade::power::Power;

/// What an object's interpolated attribute is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum AttrKind {
    /// A world-space normal: Phong shading evaluates the model per entry.
    Normal,
    /// A linear RGB colour, already shaded (Gouraud, flat, unlit, vectors).
    Colour,
}

/// One object's row.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ObjectLut {
    pub material: u32,
    /// Index of the scene model the object came from.
    pub model: u32,
    pub attr: AttrKind,
    /// Copied from the material so the comparator's test is one load.
    pub opaque: bool,
}

/// All tables of a frame.
#[derive(Clone, Debug, Default)]
pub struct Luts {
    pub objects: Vec<ObjectLut>,
    pub materials: Vec<Material>,
    /// Per material, how its specular processors compute `x^m`.
    pub powers: Vec<Power>,
}

impl Luts {
    #[inline]
    pub fn is_opaque(&self, object: crate::opp::ObjectId) -> bool {
        self.objects[object.0 as usize].opaque
    }

    #[inline]
    pub fn opacity(&self, object: crate::opp::ObjectId) -> f32 {
        let lut = &self.objects[object.0 as usize];
        self.materials[lut.material as usize].opacity
    }
}
