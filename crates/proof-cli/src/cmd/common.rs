//! Options and helpers several subcommands share: loading the scene, the size and filter
//! overrides, warnings about skipped geometry.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use clap::ValueEnum;
use proof::scene::{self, ClassifierKind, FilterKind, Scene};

/// `--filter`.
#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum FilterArg {
    Box,
    Tent,
    Center,
}

impl From<FilterArg> for FilterKind {
    fn from(f: FilterArg) -> FilterKind {
        match f {
            FilterArg::Box => FilterKind::Box,
            FilterArg::Tent => FilterKind::Tent,
            FilterArg::Center => FilterKind::Center,
        }
    }
}

/// `--classifier`.
#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum ClassifierArg {
    Grown,
    Refined,
    Exact,
}

impl From<ClassifierArg> for ClassifierKind {
    fn from(c: ClassifierArg) -> ClassifierKind {
        match c {
            ClassifierArg::Grown => ClassifierKind::Grown,
            ClassifierArg::Refined => ClassifierKind::Refined,
            ClassifierArg::Exact => ClassifierKind::Exact,
        }
    }
}

/// The scene named on the command line, or the built-in teapot.
pub fn load_scene(path: Option<&Path>) -> Result<Scene> {
    match path {
        Some(p) => Ok(scene::load_scene(p)?),
        None => Ok(scene::default_scene()),
    }
}

/// Parses `WxH`.
pub fn parse_size(s: &str) -> Result<(u32, u32)> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .with_context(|| format!("--size {s}: expected WIDTHxHEIGHT, e.g. 512x512"))?;
    let w: u32 = w
        .trim()
        .parse()
        .with_context(|| format!("--size {s}: bad width"))?;
    let h: u32 = h
        .trim()
        .parse()
        .with_context(|| format!("--size {s}: bad height"))?;
    if !(1..=16384).contains(&w) || !(1..=16384).contains(&h) {
        bail!("--size {s}: width and height must be 1 to 16384");
    }
    Ok((w, h))
}

/// Applies `--size`, `--filter` and `--classifier` to a scene.
pub fn apply_overrides(
    scene: &mut Scene,
    size: Option<&str>,
    filter: Option<FilterArg>,
    classifier: Option<ClassifierArg>,
) -> Result<()> {
    if let Some(size) = size {
        let (w, h) = parse_size(size)?;
        scene.image.width = w;
        scene.image.height = h;
    }
    if let Some(f) = filter {
        scene.filter = f.into();
    }
    if let Some(c) = classifier {
        scene.classifier = c.into();
    }
    Ok(())
}

/// Prints a warning for every kind of primitive the geometry processor had to skip.
pub fn warn_skipped(stats: &proof::geometry::GeometryStats) {
    if stats.non_finite > 0 {
        eprintln!(
            "proof: warning: skipped {} primitives with NaN or infinite coordinates or normals",
            stats.non_finite
        );
    }
    if stats.degenerate > 0 {
        eprintln!(
            "proof: warning: skipped {} primitives with no area on the 1/256-pixel grid",
            stats.degenerate
        );
    }
}

/// The output path, checked for writability before any work is done.
pub fn output_path(path: PathBuf) -> Result<PathBuf> {
    proof::frame::check_writable(&path)
        .with_context(|| format!("{}: cannot write output", path.display()))?;
    Ok(path)
}
