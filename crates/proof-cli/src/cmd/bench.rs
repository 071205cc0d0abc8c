//! `proof bench`: frames per second and time per stage, measured.
//!
//! Renders each scene for `--frames` frames after `--warmup` untimed ones and reports the
//! median and minimum frame time (geometry processor included, scene loading not), the
//! median CPU time per stage, the mean list length and the process's peak memory. The
//! default scenes are the built-in teapot at `subdivisions` 2 and 16 and a field of 8×8
//! fine teapots (about 1M triangles).

use std::path::PathBuf;

use anyhow::{Context, Result};
use glam::{Mat4, Vec3};
use proof::render::Renderer;
use proof::scene::{self, Scene};
use serde::Serialize;

use super::common::{self, Overrides};

#[derive(clap::Args)]
pub struct Args {
    /// Scene files (default: teapot at 2 and 16 subdivisions, and a 1M-triangle field).
    pub scenes: Vec<PathBuf>,
    /// Timed frames per scene.
    #[arg(long, default_value_t = 20)]
    pub frames: usize,
    /// Untimed frames before them.
    #[arg(long, default_value_t = 3)]
    pub warmup: usize,
    /// Worker threads (0: one per core).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Overrides applied to every scene (size, filter, classifier, shading...).
    #[command(flatten)]
    pub overrides: Overrides,
    #[command(flatten)]
    pub budget: common::BudgetArgs,
    /// Also write the table as JSON.
    #[arg(long)]
    pub json: Option<PathBuf>,
}

/// One scene's measurements.
#[derive(Serialize)]
pub struct BenchRow {
    pub scene: String,
    pub width: u32,
    pub height: u32,
    pub triangles: usize,
    pub threads: usize,
    pub frames: usize,
    pub median_ms: f64,
    pub min_ms: f64,
    pub fps: f64,
    /// Median CPU milliseconds per stage (summed over threads).
    pub geometry_ms: f64,
    pub opp_ms: f64,
    pub shading_ms: f64,
    pub filter_ms: f64,
    pub mean_list_length: f64,
    /// Peak resident memory of the process so far (VmHWM), MiB.
    pub peak_memory_mib: Option<f64>,
    /// The vector unit the shading batches ran on (`Avx512`, `Avx2` or `Portable`: the
    /// CPU's widest), which the stage's time depends on.
    pub vector_unit: String,
}

pub fn run(args: Args) -> Result<()> {
    let json = args.json.clone().map(common::output_path).transpose()?;
    let scenes = bench_scenes(&args)?;
    let renderer = args.budget.renderer(args.threads);
    for (name, scene) in &scenes {
        args.budget.check(&renderer, scene, name)?;
    }
    let mut rows = Vec::new();
    println!("{}", header());
    for (name, scene) in &scenes {
        let row = measure(&renderer, name, scene, args.warmup, args.frames.max(1));
        println!("{}", format_row(&row));
        rows.push(row);
    }
    if let Some(path) = json {
        let text = serde_json::to_string_pretty(&rows)?;
        proof::frame::write_atomically(&path, text.as_bytes())
            .with_context(|| format!("{}: cannot write", path.display()))?;
    }
    Ok(())
}

fn bench_scenes(args: &Args) -> Result<Vec<(String, Scene)>> {
    let mut out = Vec::new();
    if args.scenes.is_empty() {
        for subdivisions in [2, 16] {
            let mut s = scene::default_scene();
            set_teapot_subdivisions(&mut s, subdivisions)?;
            out.push((format!("teapot-{subdivisions}"), s));
        }
        out.push(("teapot-field-1M".to_string(), teapot_field(8, 16)?));
    }
    for path in &args.scenes {
        out.push((
            path.display().to_string(),
            common::load_scene(path, &args.overrides)?,
        ));
    }
    for (_, s) in &mut out {
        args.overrides.apply(s)?;
    }
    Ok(out)
}

fn set_teapot_subdivisions(scene: &mut Scene, subdivisions: u32) -> Result<()> {
    for model in &mut scene.models {
        model.mesh = scene::builtin::builtin_mesh("teapot", Some(subdivisions))
            .map_err(anyhow::Error::msg)?;
    }
    Ok(())
}

/// `n × n` teapots on a grid, seen from above at an angle: a scene of about
/// `n² · 64 · s²` triangles with real depth complexity.
pub fn teapot_field(n: u32, subdivisions: u32) -> Result<Scene> {
    let mut scene = scene::default_scene();
    let pot =
        scene::builtin::builtin_mesh("teapot", Some(subdivisions)).map_err(anyhow::Error::msg)?;
    let template = scene.models[0].clone();
    scene.models.clear();
    let spacing = 7.0;
    let half = (n as f32 - 1.0) * spacing * 0.5;
    for j in 0..n {
        for i in 0..n {
            let mut model = template.clone();
            model.mesh = pot.clone();
            let at = Vec3::new(i as f32 * spacing - half, j as f32 * spacing - half, 0.0);
            model.transform =
                Mat4::from_translation(at) * Mat4::from_rotation_z((i * 7 + j * 3) as f32 * 0.4);
            scene.models.push(model);
        }
    }
    let extent = half + spacing;
    scene.camera.target = Vec3::new(0.0, 0.0, 1.0);
    scene.camera.eye = Vec3::new(extent * 0.4, -extent * 1.6, extent * 1.3);
    scene.camera.near = extent * 0.3;
    scene.camera.far = extent * 5.0;
    Ok(scene)
}

fn measure(
    renderer: &Renderer,
    name: &str,
    scene: &Scene,
    warmup: usize,
    frames: usize,
) -> BenchRow {
    for _ in 0..warmup {
        renderer.recycle(renderer.render(scene).frame);
    }
    let mut samples = Vec::with_capacity(frames);
    let mut last = None;
    for _ in 0..frames {
        let r = renderer.render(scene);
        samples.push(r.stats.time_ms.clone());
        renderer.recycle(r.frame);
        last = Some(r.stats);
    }
    let stats = last.expect("at least one frame");
    let median = |f: &dyn Fn(&proof::stats::StageTimes) -> f64| {
        let mut v: Vec<f64> = samples.iter().map(f).collect();
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let total = median(&|t| t.total);
    BenchRow {
        scene: name.to_string(),
        width: stats.width,
        height: stats.height,
        triangles: scene.primitive_count(),
        threads: renderer.threads(),
        frames,
        median_ms: total,
        min_ms: samples
            .iter()
            .map(|t| t.total)
            .fold(f64::INFINITY, f64::min),
        fps: 1e3 / total,
        geometry_ms: median(&|t| t.geometry),
        opp_ms: median(&|t| t.opp),
        shading_ms: median(&|t| t.shading),
        filter_ms: median(&|t| t.filter),
        mean_list_length: stats.mean_list_length,
        vector_unit: format!("{:?}", proof::vector_unit::VectorUnit::best()),
        peak_memory_mib: common::peak_memory_mib(),
    }
}

fn header() -> String {
    format!(
        "{:<28} {:>9} {:>9} {:>3} {:>9} {:>9} {:>8} {:>8} {:>8} {:>8} {:>8} {:>6} {:>8}",
        "scene",
        "size",
        "tris",
        "thr",
        "median ms",
        "min ms",
        "fps",
        "geom",
        "opp",
        "shade",
        "filter",
        "list",
        "peak MiB"
    )
}

fn format_row(r: &BenchRow) -> String {
    format!(
        "{:<28} {:>9} {:>9} {:>3} {:>9.2} {:>9.2} {:>8.1} {:>8.2} {:>8.2} {:>8.2} {:>8.2} {:>6.2} {:>8.0}",
        r.scene,
        format!("{}x{}", r.width, r.height),
        r.triangles,
        r.threads,
        r.median_ms,
        r.min_ms,
        r.fps,
        r.geometry_ms,
        r.opp_ms,
        r.shading_ms,
        r.filter_ms,
        r.mean_list_length,
        r.peak_memory_mib.unwrap_or(f64::NAN)
    )
}
