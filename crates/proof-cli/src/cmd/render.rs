//! `proof render`: a scene file in, a PNG out.

use std::path::PathBuf;

use anyhow::{Context, Result};

use super::common::{self, SceneArgs};

#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub scene: SceneArgs,
    /// Output PNG.
    #[arg(short, long, default_value = "teapot.png")]
    pub output: PathBuf,
    /// Worker threads (0: one per core).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    #[command(flatten)]
    pub budget: common::BudgetArgs,
    /// Write per-frame statistics as JSON.
    #[arg(long)]
    pub stats: Option<PathBuf>,
    #[command(flatten)]
    pub animation: super::turntable::TurntableArgs,
    #[command(flatten)]
    pub pick: super::pick::PickArgs,
}

pub fn run(args: Args) -> Result<()> {
    let output = common::output_path(args.output)?;
    let stats_path = args.stats.map(common::output_path).transpose()?;
    let scene = args.scene.load()?;
    let pixel = args.pick.resolve(&scene)?;

    let renderer = args.budget.renderer(args.threads);
    args.budget.check(&renderer, &scene, &args.scene.name())?;
    if args.animation.turntable.is_some() {
        return super::turntable::run(
            &args.animation,
            &scene,
            &renderer,
            &output,
            stats_path.as_deref(),
        );
    }
    let rendered = renderer.render(&scene);
    common::warn_skipped(&rendered.stats.geometry);
    common::warn_budget(&rendered.stats.budget);
    rendered
        .frame
        .write_png(&output, scene.image.encoding)
        .with_context(|| format!("{}: cannot write PNG", output.display()))?;
    if let Some(xy) = pixel {
        super::pick::print_pixel(&scene, &rendered.frame, xy)?;
    }
    if let Some(path) = stats_path {
        // Plus what each coverage classifier would cost on this frame (§4.5): a separate pass.
        let mut json = serde_json::to_value(&rendered.stats)?;
        json["peak_memory_mib"] = serde_json::to_value(common::peak_memory_mib())?;
        json["frame_hash"] = format!("{:016x}", rendered.frame.bits_hash()).into();
        let setup = proof::geometry::geometry_processor(&scene);
        json["classifiers"] =
            serde_json::to_value(proof::opp::classifier_stats::classifier_stats(&setup))?;
        let json = serde_json::to_string_pretty(&json)?;
        proof::frame::write_atomically(&path, json.as_bytes())
            .with_context(|| format!("{}: cannot write statistics", path.display()))?;
    }
    let s = &rendered.stats;
    eprintln!(
        "proof: {}x{} from {} objects in {:.1} ms (mean list length {:.2}) -> {}",
        s.width,
        s.height,
        s.geometry.objects,
        s.time_ms.total,
        s.mean_list_length,
        output.display()
    );
    Ok(())
}
