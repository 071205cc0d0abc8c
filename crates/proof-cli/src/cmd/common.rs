//! Options and helpers several subcommands share: loading the scene, the size and filter
//! overrides, warnings about skipped geometry.

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use clap::ValueEnum;
use proof::scene::{
    self, ClassifierKind, FilterKind, PowerMode, Scene, ShadingModel, ShadingPosition,
};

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

/// The scene and the overrides every subcommand that renders one scene accepts.
#[derive(clap::Args, Clone, Debug, Default)]
pub struct SceneArgs {
    /// Scene file (.toml) or mesh file (.obj, .ply, .gltf, .glb); default: the built-in teapot.
    pub scene: Option<PathBuf>,
    #[command(flatten)]
    pub overrides: Overrides,
}

impl SceneArgs {
    /// The scene named on the command line (or the built-in teapot), with the overrides.
    pub fn load(&self) -> Result<Scene> {
        let mut scene = match &self.scene {
            Some(p) => scene::load_scene(p)?,
            None => scene::default_scene(),
        };
        self.overrides.apply(&mut scene)?;
        Ok(scene)
    }
}

/// Command-line overrides of a scene's settings.
#[derive(clap::Args, Clone, Debug, Default)]
pub struct Overrides {
    /// Image size, WIDTHxHEIGHT (overrides the scene's).
    #[arg(long)]
    pub size: Option<String>,
    /// Filter of the filter stage (overrides the scene's).
    #[arg(long, value_enum)]
    pub filter: Option<FilterArg>,
    /// Coverage classifier of the object processors (overrides the scene's).
    #[arg(long, value_enum)]
    pub classifier: Option<ClassifierArg>,
    /// Shading algorithm (overrides the scene's).
    #[arg(long, value_enum)]
    pub shading: Option<ShadingArg>,
    /// Renormalise interpolated normals: true or false (overrides the scene's).
    #[arg(long)]
    pub normalize: Option<bool>,
    /// Compute x^m from a look-up table of N entries (0: exactly).
    #[arg(long, value_name = "N")]
    pub power_lut: Option<u32>,
    /// Put the viewer at infinity, so V and H are constant per directional light (§5.2.2).
    #[arg(long)]
    pub viewer_at_infinity: bool,
    /// Resolve visibility per subpixel from the entries' depth planes (anti-aliases
    /// intersecting surfaces; beyond the paper).
    #[arg(long)]
    pub intersection_aa: bool,
    /// Where partial entries are shaded: the pixel centre (the paper) or the centroid of
    /// the subpixels they cover.
    #[arg(long, value_enum, value_name = "WHERE")]
    pub shade_at: Option<ShadeAtArg>,
}

/// `--shade-at`.
#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum ShadeAtArg {
    Centre,
    Centroid,
}

/// `--shading`.
#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum ShadingArg {
    Unlit,
    Flat,
    Gouraud,
    Phong,
    FastPhong,
}

impl From<ShadingArg> for ShadingModel {
    fn from(s: ShadingArg) -> ShadingModel {
        match s {
            ShadingArg::Unlit => ShadingModel::Unlit,
            ShadingArg::Flat => ShadingModel::Flat,
            ShadingArg::Gouraud => ShadingModel::Gouraud,
            ShadingArg::Phong => ShadingModel::Phong,
            ShadingArg::FastPhong => ShadingModel::FastPhong,
        }
    }
}

impl Overrides {
    /// Applies the overrides to a scene.
    pub fn apply(&self, scene: &mut Scene) -> Result<()> {
        if let Some(size) = &self.size {
            let (w, h) = parse_size(size)?;
            scene.image.width = w;
            scene.image.height = h;
        }
        if let Some(f) = self.filter {
            scene.filter = f.into();
        }
        if let Some(c) = self.classifier {
            scene.classifier = c.into();
        }
        if let Some(m) = self.shading {
            scene.shading.model = m.into();
        }
        if let Some(n) = self.normalize {
            scene.shading.normalize = n;
        }
        match self.power_lut {
            Some(0) => scene.shading.power = PowerMode::Exact,
            Some(1) => {
                bail!("--power-lut 1: a table needs at least 2 entries (0 computes x^m exactly)")
            }
            Some(n) => scene.shading.power = PowerMode::Table(n),
            None => {}
        }
        if self.viewer_at_infinity {
            scene.shading.viewer_at_infinity = true;
        }
        if self.intersection_aa {
            scene.intersection_aa = true;
        }
        if let Some(at) = self.shade_at {
            scene.shading.position = match at {
                ShadeAtArg::Centre => ShadingPosition::Centre,
                ShadeAtArg::Centroid => ShadingPosition::Centroid,
            };
        }
        Ok(())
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
