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
    /// Per object, its row. Written by the geometry processor; whoever changes a row's
    /// opacity afterwards notes it again ([`Luts::note_opacity`]).
    pub objects: Vec<ObjectLut>,
    pub materials: Vec<Material>,
    /// Per material, how its specular processors compute `x^m`.
    pub powers: Vec<Power>,
    /// Whether every object is opaque ([`Luts::note_opacity`]): then [`Luts::is_opaque`]
    /// looks nothing up, and the filter stage's walk has a copy that asks nothing (1.7 % of
    /// a fine teapot frame's instructions, 1.5 % of a bunny frame's). False until noted.
    pub(crate) all_opaque: bool,
}

impl Luts {
    #[inline]
    pub fn is_opaque(&self, object: crate::opp::ObjectId) -> bool {
        self.all_opaque || self.objects[object.0 as usize].opaque
    }

    /// Whether every object is opaque, as last noted ([`Luts::note_opacity`]).
    #[inline]
    pub fn all_opaque(&self) -> bool {
        self.all_opaque
    }

    /// Notes whether every object is opaque, once the objects' rows are written (the
    /// geometry processor's last step; until then each object's own row answers), and
    /// again after any later change to a row's opacity.
    pub fn note_opacity(&mut self) {
        self.all_opaque = self.objects.iter().all(|o| o.opaque);
    }

    #[inline]
    pub fn opacity(&self, object: crate::opp::ObjectId) -> f32 {
        let lut = &self.objects[object.0 as usize];
        self.materials[lut.material as usize].opacity
    }
}

#[cfg(test)]
mod tests {
    use crate::opp::ObjectId;
    use crate::test_scene::pixel_setup;

    /// A frame whose objects are all opaque notes so, one with a transparent object does
    /// not; either way every object's opacity is its own row's, and so it stays if a row
    /// changes after the geometry processor has noted them and they are noted again.
    #[test]
    fn all_opaque_is_every_row_opaque() {
        let opaque =
            "[[objects]]\ntriangles = [[[1.0, 1.0, 0.5], [9.0, 2.0, 0.5], [3.0, 8.0, 0.5]]]\n";
        let transparent =
            "[[objects]]\ntriangles = [[[2.0, 2.0, 0.4], [8.0, 3.0, 0.4], [4.0, 9.0, 0.4]]]\n\
                           material = { kd = [0.2, 0.7, 0.9], opacity = 0.5 }\n";
        for (objects, all) in [
            (format!("{opaque}{opaque}"), true),
            (format!("{opaque}{transparent}"), false),
        ] {
            let mut setup = pixel_setup(12, 12, [0.0; 3], "tent", &objects);
            let luts = &mut setup.luts;
            assert_eq!(luts.all_opaque(), all, "{objects}");
            for (k, row) in luts.objects.iter().enumerate() {
                assert_eq!(luts.is_opaque(ObjectId(k as u32)), row.opaque);
            }
            luts.objects[0].opaque = false;
            luts.note_opacity();
            assert!(!luts.all_opaque() && !luts.is_opaque(ObjectId(0)));
        }
    }
}
