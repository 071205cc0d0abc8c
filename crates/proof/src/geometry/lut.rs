//! The look-up tables between the stages (§3.1): per-object constants the geometry
//! processor writes before the frame, so list entries need not carry them.
//!
//! In: written by the geometry processor. Out: read by object id in the shading and filter
//! stages (material, opacity, what the interpolated attribute means), and once per frame
//! whether every object is opaque (for the copies of hot loops that then ask no object).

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
    all_opaque: bool,
}

impl Luts {
    #[inline]
    pub fn is_opaque(&self, object: crate::opp::ObjectId) -> bool {
        // A row changed without noting it again would be answered wrongly everywhere at
        // once, so that comparisons between the stages' users could not show it.
        debug_assert!(
            !self.all_opaque || self.objects[object.0 as usize].opaque,
            "object {} is noted opaque but its row is not: call note_opacity after changing rows",
            object.0
        );
        self.all_opaque || self.objects[object.0 as usize].opaque
    }

    /// Whether every object is opaque, as last noted ([`Luts::note_opacity`]).
    #[inline]
    pub fn all_opaque(&self) -> bool {
        self.all_opaque
    }

    /// Notes whether every object is opaque, once the objects' rows are written (the
    /// geometry processor does, after its last row; until then each object's own row
    /// answers), and again after any later change to a row's opacity.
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

    const OPAQUE: &str =
        "[[objects]]\ntriangles = [[[1.0, 1.0, 0.5], [9.0, 2.0, 0.5], [3.0, 8.0, 0.5]]]\n";
    const TRANSPARENT: &str =
        "[[objects]]\ntriangles = [[[2.0, 2.0, 0.4], [8.0, 3.0, 0.4], [4.0, 9.0, 0.4]]]\n\
         material = { kd = [0.2, 0.7, 0.9], opacity = 0.5 }\n";

    /// Each object's opacity as its row has it, whether the frame noted every object
    /// opaque or not.
    fn opacities(luts: &super::Luts) -> Vec<bool> {
        (0..luts.objects.len() as u32)
            .map(|k| luts.is_opaque(ObjectId(k)))
            .collect()
    }

    /// The geometry processor notes a frame of opaque objects as such and one with a
    /// transparent object not, and a row changed afterwards and noted again is answered
    /// as the row says, from all opaque to not and back.
    #[test]
    fn all_opaque_is_every_row_opaque() {
        let mut setup = pixel_setup(12, 12, [0.0; 3], "tent", &format!("{OPAQUE}{TRANSPARENT}"));
        let luts = &mut setup.luts;
        assert!(!luts.all_opaque());
        assert_eq!(opacities(luts), [true, false]);
        luts.objects[1].opaque = true;
        luts.note_opacity();
        assert!(luts.all_opaque());
        assert_eq!(opacities(luts), [true, true]);

        let mut setup = pixel_setup(12, 12, [0.0; 3], "tent", &format!("{OPAQUE}{OPAQUE}"));
        let luts = &mut setup.luts;
        assert!(luts.all_opaque());
        luts.objects[0].opaque = false;
        luts.note_opacity();
        assert!(!luts.all_opaque());
        assert_eq!(opacities(luts), [false, true]);
    }
}
