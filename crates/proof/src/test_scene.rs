//! Small scenes for the unit tests: objects in pixel coordinates, unlit, set up for a frame.

use crate::geometry::{geometry_processor, FrameSetup};
use crate::scene::parse_scene;

/// A `width`×`height` frame over `background`, filtered by `filter`, whose objects are the
/// TOML `[[objects]]` tables `objects` (pixel coordinates, depth in `z`), unlit.
pub fn pixel_setup(
    width: u32,
    height: u32,
    background: [f32; 3],
    filter: &str,
    objects: &str,
) -> FrameSetup {
    pixel_setup_shaded(width, height, background, filter, "unlit", objects)
}

/// [`pixel_setup`] with the shading model `shading`.
pub fn pixel_setup_shaded(
    width: u32,
    height: u32,
    background: [f32; 3],
    filter: &str,
    shading: &str,
    objects: &str,
) -> FrameSetup {
    let [r, g, b] = background;
    let text = format!(
        "[image]\nwidth = {width}\nheight = {height}\nbackground = [{r:?}, {g:?}, {b:?}]\n\
         [camera]\nprojection = \"pixels\"\n[shading]\nmodel = \"{shading}\"\n\
         [filter]\nkind = \"{filter}\"\n{objects}"
    );
    let scene =
        parse_scene(&text, std::path::Path::new("test.toml")).unwrap_or_else(|e| panic!("{e}"));
    geometry_processor(&scene)
}
