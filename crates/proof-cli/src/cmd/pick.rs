//! Pick: one pixel's list, printed — what `proof render --pixel X,Y` and a click in
//! `proof view` show.
//!
//! In: the frame's [`FrameSetup`] (from the geometry processor), the scene (for model
//! names), the frame buffer that was produced from it, and a pixel. Out: a text report on
//! stdout. For each entry of the paper's list (§3.2: every object whose class is not
//! `None`, sorted by depth and object id, cut after the first opaque `Full` one): object id,
//! model, primitive kind, depth, coverage class, the 8×8 subpixel mask the filter stage uses
//! beside the subpixels the entry wins (those no opaque entry in front has taken), and its
//! shaded colour. Then what the list rule cut off (objects behind the cut, which the
//! comparator discarded), and the pixel's colour: its own subpixels resolved and box
//! filtered, and the frame buffer value (which, with the tent filter, also weighs the
//! neighbours' subpixels).
//!
//! Everything is recomputed from the stage functions (`object_processor`, `entry_mask`,
//! `shade_entry`, the filter stage's `Resolver`), not read back from the renderer, so the
//! report is also a check on it: the "own subpixels" colour equals the frame buffer for the
//! box and center filters.

use std::fmt::Write as _;

use anyhow::{bail, Result};
use glam::Vec3;
use proof::filter::{box_filter, entry_mask, Resolver};
use proof::frame::{encode, FrameBuffer};
use proof::geometry::FrameSetup;
use proof::opp::comparator::{cuts_list, order};
use proof::opp::{distances_at, object_processor, Entry, ObjectId, PrimitiveKind, SubpixelMask};
use proof::render::pixel_list;
use proof::scene::{Encoding, Scene};
use proof::shade::shade_visible;

/// The pick flag of `proof render`.
#[derive(clap::Args, Clone, Debug, Default)]
pub struct PickArgs {
    /// Print the list of pixel X,Y (entries, depths, coverage classes, 8×8 subpixel masks,
    /// shaded colours) to stdout; the image is written as usual.
    #[arg(long, value_name = "X,Y", value_parser = parse_pixel, conflicts_with = "turntable")]
    pub pixel: Option<(u32, u32)>,
}

impl PickArgs {
    /// The pixel to pick, checked against the image size before anything is rendered.
    pub fn resolve(&self, scene: &Scene) -> Result<Option<(u32, u32)>> {
        let Some((x, y)) = self.pixel else {
            return Ok(None);
        };
        let (w, h) = (scene.image.width, scene.image.height);
        if x >= w || y >= h {
            bail!("--pixel {x},{y}: outside the {w}x{h} image (0..{w}, 0..{h})");
        }
        Ok(Some((x, y)))
    }
}

/// Parses `X,Y`.
pub fn parse_pixel(s: &str) -> Result<(u32, u32), String> {
    let bad = || format!("{s}: expected X,Y (pixel column and row, from 0), e.g. 256,300");
    let (x, y) = s.split_once(',').ok_or_else(bad)?;
    let x = x.trim().parse().map_err(|_| bad())?;
    let y = y.trim().parse().map_err(|_| bad())?;
    Ok((x, y))
}

/// Runs the geometry processor again (it is deterministic, so this is the frame's setup)
/// and prints the report for `(x, y)` to stdout.
pub fn print_pixel(scene: &Scene, frame: &FrameBuffer, (x, y): (u32, u32)) -> Result<()> {
    let setup = proof::geometry::geometry_processor(scene);
    print!("{}", report(&setup, scene, frame, x, y));
    Ok(())
}

/// One entry of the paper's list, with what the filter stage makes of it.
struct Picked {
    entry: Entry,
    mask: SubpixelMask,
    /// The subpixels still open when this entry comes (not taken by opaque entries in front).
    wins: SubpixelMask,
    /// Whether the renderer's filter stage looks at it at all (see `visible_entries`).
    visible: bool,
    colour: Vec3,
}

/// The report for pixel `(x, y)`; `frame` must be the frame rendered from `setup`.
pub fn report(setup: &FrameSetup, scene: &Scene, frame: &FrameBuffer, x: u32, y: u32) -> String {
    let (i, j) = (x as i32, y as i32);
    let list = pixel_list(setup, i, j);
    let covering = covering_objects(setup, i, j);
    debug_assert_eq!(
        covering[..list.len()],
        list[..],
        "the paper's list is a prefix of the covering objects (replay: proof render --pixel {x},{y})"
    );
    let picked = walk(setup, &list, i, j);

    let mut out = String::new();
    header(&mut out, setup, scene, x, y, list.len(), covering.len());
    for (k, p) in picked.iter().enumerate() {
        entry_block(&mut out, setup, scene, k, p);
    }
    cut_off_block(&mut out, setup, scene, &list, &covering[list.len()..]);
    colour_block(
        &mut out,
        setup,
        &picked,
        frame.get(x, y),
        scene.image.encoding,
    );
    out
}

/// Every object whose class at the pixel is not `None`, in list order, before the cut:
/// the paper's list followed by what the comparator discards.
fn covering_objects(setup: &FrameSetup, i: i32, j: i32) -> Vec<Entry> {
    let mut all: Vec<Entry> = setup
        .objects
        .iter()
        .enumerate()
        .filter(|(_, o)| i >= o.pixels.x0 && i < o.pixels.x1 && j >= o.pixels.y0 && j < o.pixels.y1)
        .filter_map(|(id, o)| {
            let d = distances_at(o, i, j);
            object_processor(setup, ObjectId(id as u32), i, j, &d)
        })
        .collect();
    all.sort_unstable_by(order);
    all
}

/// The filter stage's front-to-back walk, entry by entry (the same rule as
/// `proof::filter::visible_entries`, kept per entry here so each can be reported).
fn walk(setup: &FrameSetup, list: &[Entry], i: i32, j: i32) -> Vec<Picked> {
    let mut open = SubpixelMask::FULL;
    list.iter()
        .map(|entry| {
            let mask = entry_mask(setup, entry);
            let wins = mask & open;
            let visible = !open.is_empty() && !wins.is_empty();
            if setup.luts.is_opaque(entry.object) {
                open = open & !mask;
            }
            Picked {
                entry: *entry,
                mask,
                wins,
                visible,
                colour: shade_visible(setup, &entry.for_shading(), mask, i, j),
            }
        })
        .collect()
}

fn header(
    out: &mut String,
    setup: &FrameSetup,
    scene: &Scene,
    x: u32,
    y: u32,
    listed: usize,
    covering: usize,
) {
    let _ = writeln!(
        out,
        "pixel ({x}, {y}) of {}x{}: filter {}, classifier {}, shading {}{}",
        setup.width,
        setup.height,
        setup.filter.name(),
        setup.classifier.name(),
        scene.shading.model.name(),
        if scene.shading.normalize {
            ", normalised"
        } else {
            ", not normalised"
        },
    );
    let _ = writeln!(
        out,
        "list: {listed} {}, closest first (the paper's rule); {} cut off by the comparator",
        if listed == 1 { "entry" } else { "entries" },
        covering - listed
    );
}

/// `model 0 "builtin:teapot" triangle`.
fn describe_object(setup: &FrameSetup, scene: &Scene, object: ObjectId) -> String {
    let lut = &setup.luts.objects[object.0 as usize];
    let name = scene
        .models
        .get(lut.model as usize)
        .map_or("?", |m| m.name.as_str());
    let kind = match setup.objects[object.0 as usize].kind {
        PrimitiveKind::Triangle => "triangle",
        PrimitiveKind::Vector => "vector",
    };
    format!("model {} \"{name}\" {kind}", lut.model)
}

fn entry_block(out: &mut String, setup: &FrameSetup, scene: &Scene, k: usize, p: &Picked) {
    let e = &p.entry;
    let opacity = setup.luts.opacity(e.object);
    let _ = writeln!(
        out,
        "#{k:<3} object {:<7} {}  depth {:.6}  {}  {}",
        e.object.0,
        describe_object(setup, scene, e.object),
        e.depth,
        e.coverage.name(),
        if opacity >= 1.0 {
            "opaque".to_string()
        } else {
            format!("opacity {opacity}")
        },
    );
    // Labels over the two pictures below, each starting in its picture's column.
    let mask_label = format!("mask {}/64", p.mask.count());
    let _ = writeln!(
        out,
        "     {mask_label:<16}wins {}/64{}",
        p.wins.count(),
        if p.visible {
            ""
        } else {
            "   hidden: opaque entries in front cover its subpixels (not shaded by the renderer)"
        }
    );
    for (mask_row, wins_row) in p.mask.picture().lines().zip(p.wins.picture().lines()) {
        let _ = writeln!(out, "     {mask_row}        {wins_row}");
    }
    let _ = writeln!(out, "     shaded {}", rgb(p.colour));
}

/// The comparator's discards, briefly (there can be hundreds behind a fine mesh).
fn cut_off_block(
    out: &mut String,
    setup: &FrameSetup,
    scene: &Scene,
    list: &[Entry],
    cut: &[Entry],
) {
    const SHOWN: usize = 8;
    if cut.is_empty() {
        return;
    }
    let last = list.len() - 1;
    debug_assert!(cuts_list(
        &list[last],
        setup.luts.is_opaque(list[last].object)
    ));
    let _ = writeln!(
        out,
        "cut off behind #{last} (opaque, full): {} entries",
        cut.len()
    );
    for e in cut.iter().take(SHOWN) {
        let _ = writeln!(
            out,
            "     object {:<7} {}  depth {:.6}  {}",
            e.object.0,
            describe_object(setup, scene, e.object),
            e.depth,
            e.coverage.name()
        );
    }
    if cut.len() > SHOWN {
        let _ = writeln!(out, "     … and {} more", cut.len() - SHOWN);
    }
}

fn colour_block(
    out: &mut String,
    setup: &FrameSetup,
    picked: &[Picked],
    pixel: Vec3,
    encoding: Encoding,
) {
    let mut resolver = Resolver::new();
    resolver.reset();
    for p in picked.iter().filter(|p| p.visible) {
        resolver.add(p.mask, p.colour, setup.luts.opacity(p.entry.object));
    }
    let own = box_filter(resolver.finish(setup.background));
    let eight = pixel.to_array().map(|c| encode(c, encoding));
    let _ = writeln!(out, "own subpixels, box filtered: {}", rgb(own));
    let _ = writeln!(
        out,
        "frame buffer ({} filter): {} = [{}, {}, {}] in 8-bit {}",
        setup.filter.name(),
        rgb(pixel),
        eight[0],
        eight[1],
        eight[2],
        match encoding {
            Encoding::Linear => "linear",
            Encoding::Srgb => "sRGB",
        }
    );
}

fn rgb(c: Vec3) -> String {
    format!("({:.4}, {:.4}, {:.4})", c.x, c.y, c.z)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proof::scene::{default_scene, FilterKind};

    fn small_teapot(filter: FilterKind) -> Scene {
        let mut scene = default_scene();
        scene.image.width = 96;
        scene.image.height = 96;
        scene.filter = filter;
        scene
    }

    #[test]
    fn parses_pixels() {
        assert_eq!(parse_pixel("12,34"), Ok((12, 34)));
        assert_eq!(parse_pixel(" 1 , 2 "), Ok((1, 2)));
        assert!(parse_pixel("12").is_err());
        assert!(parse_pixel("-1,2").is_err());
    }

    /// For the box filter the pixel's own subpixels are the whole story: the report's
    /// colour must equal the renderer's frame buffer, at every pixel with a list.
    #[test]
    fn own_colour_matches_the_renderer_for_box() {
        let scene = small_teapot(FilterKind::Box);
        let setup = proof::geometry::geometry_processor(&scene);
        let frame = proof::render::Renderer::new(1).render(&scene).frame;
        for (x, y) in [(48, 48), (30, 60), (70, 40), (0, 0)] {
            let list = pixel_list(&setup, x, y);
            let picked = walk(&setup, &list, x, y);
            let mut resolver = Resolver::new();
            resolver.reset();
            for p in picked.iter().filter(|p| p.visible) {
                resolver.add(p.mask, p.colour, setup.luts.opacity(p.entry.object));
            }
            let own = box_filter(resolver.finish(setup.background));
            assert_eq!(own, frame.get(x as u32, y as u32), "pixel ({x}, {y})");
        }
    }

    #[test]
    fn report_names_entries_masks_and_colour() {
        let scene = small_teapot(FilterKind::Tent);
        let setup = proof::geometry::geometry_processor(&scene);
        let frame = proof::render::Renderer::new(1).render(&scene).frame;
        let text = report(&setup, &scene, &frame, 48, 48);
        assert!(
            text.starts_with("pixel (48, 48) of 96x96: filter tent"),
            "{text}"
        );
        assert!(text.contains("#0   object"), "{text}");
        assert!(text.contains("\"builtin:teapot\" triangle"), "{text}");
        assert!(text.contains("shaded ("), "{text}");
        assert!(text.contains("frame buffer (tent filter)"), "{text}");
        // An 8-row picture per entry.
        assert!(
            text.lines()
                .filter(|l| l.trim_start().starts_with(['#', '.']))
                .count()
                >= 8
        );
    }
}
