//! Options and helpers several subcommands share: loading the scene, the size and filter
//! overrides, the memory budget, warnings about skipped geometry and dropped entries.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use clap::ValueEnum;
use proof::render::budget::{mib, DEFAULT_BUDGET_MIB};
use proof::render::Renderer;
use proof::scene::{
    self, ClassifierKind, FilterKind, PowerMode, Scene, ShadingModel, ShadingPosition,
};
use proof::stats::BudgetStats;

use super::stress;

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
    /// Scene file (.toml) or mesh file (.obj, .ply, .gltf, .glb), or a stress scene
    /// (`stress:layers[:N]`, `stress:slivers[:N]`); default: the built-in teapot.
    pub scene: Option<PathBuf>,
    #[command(flatten)]
    pub overrides: Overrides,
}

impl SceneArgs {
    /// The scene named on the command line (or the built-in teapot), with the overrides.
    pub fn load(&self) -> Result<Scene> {
        let mut scene = match &self.scene {
            Some(p) => load_scene(p, &self.overrides)?,
            None => scene::default_scene(),
        };
        self.overrides.apply(&mut scene)?;
        Ok(scene)
    }

    /// The scene's name for messages: its path, or the built-in teapot.
    pub fn name(&self) -> String {
        match &self.scene {
            Some(p) => p.display().to_string(),
            None => "built-in teapot".to_string(),
        }
    }
}

/// A scene file, or a stress scene built at the size `overrides` ask for (the built-in
/// scene's otherwise).
pub fn load_scene(path: &Path, overrides: &Overrides) -> Result<Scene> {
    match path.to_str().and_then(|p| p.strip_prefix(stress::PREFIX)) {
        Some(name) => {
            let default = scene::default_scene().image;
            let (w, h) = match &overrides.size {
                Some(size) => parse_size(size)?,
                None => (default.width, default.height),
            };
            stress::scene(name, w, h)
        }
        None => Ok(scene::load_scene(path)?),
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
    /// Drop every model's triangles that face away from the viewer (clockwise on the
    /// screen), as the scene's `cull_back_faces` does per object: for closed meshes.
    #[arg(long)]
    pub cull_back_faces: bool,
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
        if self.cull_back_faces {
            scene
                .models
                .iter_mut()
                .for_each(|m| m.cull_back_faces = true);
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
    if stats.unrepresentable > 0 {
        eprintln!(
            "proof: warning: skipped {} primitives the fixed-point grid or f32 planes cannot hold",
            stats.unrepresentable
        );
    }
}

/// `--memory-budget`: what the renderer may use for the frame.
#[derive(clap::Args, Clone, Copy, Debug)]
pub struct BudgetArgs {
    /// Memory budget in MiB. Lists too long for it keep their closest entries (a warning
    /// counts what was dropped); a scene too big for it is refused before any work.
    #[arg(long, value_name = "MIB", default_value_t = DEFAULT_BUDGET_MIB,
          value_parser = clap::value_parser!(u64).range(1..))]
    pub memory_budget: u64,
}

impl BudgetArgs {
    /// A renderer with `threads` threads and this budget.
    pub fn renderer(&self, threads: usize) -> Renderer {
        Renderer::new(threads).with_memory_budget(self.memory_budget << 20)
    }

    /// Refuses a scene whose meshes and setup alone exceed the budget.
    pub fn check(&self, renderer: &Renderer, scene: &Scene, name: &str) -> Result<()> {
        if let Err(need) = renderer.check_budget(scene) {
            bail!(
                "{name}: the scene needs about {:.0} MiB for its meshes and object set-up, \
                 over the memory budget of {} MiB (raise it with --memory-budget)",
                mib(need),
                self.memory_budget
            );
        }
        Ok(())
    }
}

/// Says so when the memory budget cut lists short or could not be kept.
pub fn warn_budget(stats: &BudgetStats) {
    if stats.entries_dropped > 0 {
        eprintln!(
            "proof: warning: memory budget of {:.0} MiB: lists kept at most {} entries; \
             dropped the farthest {} entries at {} pixels",
            stats.budget_mib, stats.list_cap, stats.entries_dropped, stats.pixels_truncated
        );
    }
    if stats.over_budget {
        eprintln!(
            "proof: warning: the frame needs more than the memory budget of {:.0} MiB even \
             with {}-entry lists and {} binning passes",
            stats.budget_mib, stats.list_cap, stats.passes
        );
    }
}

/// Peak resident set size of this process, from `/proc/self/status` (Linux).
pub fn peak_memory_mib() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib / 1024.0)
}

/// The output path, checked for writability before any work is done.
pub fn output_path(path: PathBuf) -> Result<PathBuf> {
    proof::frame::check_writable(&path)
        .with_context(|| format!("{}: cannot write output", path.display()))?;
    Ok(path)
}
