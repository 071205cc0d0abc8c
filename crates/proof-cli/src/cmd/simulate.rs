//! `proof simulate`: the PROOF hardware, cycle by cycle (crate `proof-sim`).
//!
//! One frame: `proof simulate [SCENE] [--ops N] [--fifo-depth D] ... [--report FILE.json]
//! [--check] [-o FILE.png]` prints cycles per frame, frames per second at `--clock-mhz`, OP
//! utilisation, stalls, and the shading and filter processors needed; `--report` writes every
//! statistic as JSON, `--stats-txt` as gem5-style text. `--check` compares the simulator's
//! frame buffer with the renderer's, bit for bit.
//!
//! Sweeps: `proof simulate --sweep NAME --out DIR [--sweep-scene SPEC]...` runs one of the
//! sweeps of `proof_sim::sweep` (or `all`), prints its tables and writes SVG charts and the
//! tables (`NAME.txt`) into `DIR`. A SPEC is `teapot:N` (the built-in teapot scene tessellated
//! N times per patch side) or a scene or mesh file; the scene overrides (`--size`, ...) apply
//! to every SPEC.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{bail, Context, Result};
use clap::ValueEnum;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use proof::geometry::{geometry_processor, FrameSetup};
use proof::render::Renderer;
use proof::scene::{self, Scene};
use proof_sim::image_space::ImageSpaceConfig;
use proof_sim::sweep::{self, NamedScene, Sweep, SweepConfig};
use proof_sim::{ChainOrder, FilterConfig, OppConfig, Remedy, ShadingConfig, SimConfig};

use super::common::{self, SceneArgs};

#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub scene: SceneArgs,
    #[command(flatten)]
    pub budget: common::BudgetArgs,
    /// Tessellate the built-in teapot N times per patch side (2: coarse, 16: fine); used when
    /// no scene file is given.
    #[arg(long, value_name = "N")]
    pub teapot: Option<u32>,
    /// Object processors in the chain (default: one per object).
    #[arg(long, value_name = "N")]
    pub ops: Option<u32>,
    /// Words each OP's FIFO holds (§4.3); 0 = no FIFO.
    #[arg(long, value_name = "D", default_value_t = 1)]
    pub fifo_depth: u32,
    /// Slots a word takes through one OP.
    #[arg(long, default_value_t = 1)]
    pub op_latency: u32,
    /// What to do with more objects than OPs (§4.2).
    #[arg(long, value_enum, default_value_t = RemedyArg::Feedback)]
    pub remedy: RemedyArg,
    /// Order of the objects along the chain.
    #[arg(long, value_enum, default_value_t = OrderArg::Geometry)]
    pub order: OrderArg,
    /// Load-bus slots to write one object into an OP.
    #[arg(long, default_value_t = 8)]
    pub load_cycles: u32,
    /// Shading pipelines (default: as many as keep up with the OPP).
    #[arg(long, value_name = "P")]
    pub shading_pipelines: Option<u32>,
    /// Slots one light-source processor takes per entry.
    #[arg(long, default_value_t = 16)]
    pub lsp_latency: u32,
    /// Slots between entries entering a light-source processor (1 = fully pipelined).
    #[arg(long, default_value_t = 16)]
    pub lsp_ii: u32,
    /// Filter processors (default: as many as keep up with the shading stage).
    #[arg(long, value_name = "F")]
    pub filter_processors: Option<u32>,
    /// Filter processor slots per subscanline job, before its entries.
    #[arg(long, default_value_t = 2)]
    pub filter_setup_cycles: u32,
    /// Filter processor slots per list entry walked.
    #[arg(long, default_value_t = 4)]
    pub filter_entry_cycles: u32,
    /// Clock of every unit, MHz.
    #[arg(long, default_value_t = 20.0)]
    pub clock_mhz: f64,
    /// Frame rate the "processors needed for the target" figures are for.
    #[arg(long, default_value_t = 30.0)]
    pub target_fps: f64,
    /// Write every statistic, the configuration and the scene's name as JSON.
    #[arg(long, value_name = "FILE")]
    pub report: Option<PathBuf>,
    /// Write every statistic as gem5-style text.
    #[arg(long, value_name = "FILE")]
    pub stats_txt: Option<PathBuf>,
    /// Compare the simulator's frame buffer with the renderer's, bit for bit.
    #[arg(long)]
    pub check: bool,
    /// Write the simulator's image as PNG.
    #[arg(short, long, value_name = "FILE")]
    pub output: Option<PathBuf>,
    /// Run a sweep instead of one frame.
    #[arg(long, value_enum)]
    pub sweep: Option<SweepArg>,
    /// Directory for the sweep's charts and tables.
    #[arg(long, default_value = "sweeps")]
    pub out: PathBuf,
    /// A scene to sweep: `teapot:N` or a scene or mesh file (repeatable; default per sweep).
    #[arg(long = "sweep-scene", value_name = "SPEC")]
    pub sweep_scenes: Vec<String>,
    /// OPs of the chain in the `objects` sweep.
    #[arg(long, default_value_t = 1024)]
    pub sweep_ops: u32,
    /// Processors of the image-space machine (§2).
    #[arg(long, default_value_t = 4096)]
    pub image_processors: u32,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum RemedyArg {
    Feedback,
    Reuse,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum OrderArg {
    Geometry,
    FrontToBack,
    BackToFront,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum SweepArg {
    Fifo,
    Realtime,
    Shading,
    Objects,
    ImageSpace,
    All,
}

impl Args {
    /// The validated machine configuration.
    fn config(&self) -> Result<SimConfig> {
        let cfg = SimConfig {
            opp: OppConfig {
                ops: self.ops,
                fifo_depth: self.fifo_depth,
                op_latency: self.op_latency,
                remedy: match self.remedy {
                    RemedyArg::Feedback => Remedy::Feedback,
                    RemedyArg::Reuse => Remedy::Reuse,
                },
                order: match self.order {
                    OrderArg::Geometry => ChainOrder::Geometry,
                    OrderArg::FrontToBack => ChainOrder::FrontToBack,
                    OrderArg::BackToFront => ChainOrder::BackToFront,
                },
                load_cycles: self.load_cycles,
            },
            shading: ShadingConfig {
                pipelines: self.shading_pipelines,
                latency: self.lsp_latency,
                initiation_interval: self.lsp_ii,
            },
            filter: FilterConfig {
                processors: self.filter_processors,
                setup_cycles: self.filter_setup_cycles,
                entry_cycles: self.filter_entry_cycles,
            },
            clock_mhz: self.clock_mhz,
            target_fps: self.target_fps,
        };
        cfg.validate().map_err(anyhow::Error::msg)?;
        Ok(cfg)
    }

    /// The one scene of a single-frame run.
    fn load(&self) -> Result<Scene> {
        let mut scene = match (&self.scene.scene, self.teapot) {
            (Some(_), Some(_)) => bail!("--teapot N and a scene file: give one of them"),
            (Some(p), None) => common::load_scene(p, &self.scene.overrides)?,
            (None, Some(n)) => sweep::teapot_scene(n).map_err(anyhow::Error::msg)?,
            (None, None) => scene::default_scene(),
        };
        self.scene.overrides.apply(&mut scene)?;
        Ok(scene)
    }
}

pub fn run(args: Args) -> Result<()> {
    let cfg = args.config()?;
    match args.sweep {
        Some(s) => run_sweeps(&args, cfg, s),
        None => run_frame(&args, cfg),
    }
}

/// A bar on stderr, hidden when stderr is not a terminal.
fn progress_bar(len: u64, what: &str) -> ProgressBar {
    let bar = ProgressBar::new(len);
    if !std::io::stderr().is_terminal() {
        bar.set_draw_target(ProgressDrawTarget::hidden());
    }
    bar.set_style(
        ProgressStyle::with_template(&format!(
            "proof: {what} [{{bar:30}}] {{pos}}/{{len}} {{msg}}, {{elapsed}} elapsed, ETA {{eta}}"
        ))
        .expect("the progress template is valid")
        .progress_chars("=> "),
    );
    bar
}

fn run_frame(args: &Args, cfg: SimConfig) -> Result<()> {
    let report = args.report.clone().map(common::output_path).transpose()?;
    let stats_txt = args
        .stats_txt
        .clone()
        .map(common::output_path)
        .transpose()?;
    let output = args.output.clone().map(common::output_path).transpose()?;
    let scene = args.load()?;
    let start = Instant::now();
    let setup = geometry_processor(&scene);
    common::warn_skipped(&setup.stats);
    check_list_memory(&setup, &args.budget, &args.scene.name())?;
    let assignment = proof_sim::plan(&setup, &cfg);
    let bar = progress_bar(proof_sim::progress_steps(&setup, &assignment), "simulate");
    bar.set_message("scanlines");
    let sim = proof_sim::simulate(&setup, &cfg, assignment, &mut |n| bar.inc(n));
    bar.finish_and_clear();
    let elapsed = start.elapsed().as_secs_f64();
    let stats = sim.stats(&setup);
    print_summary(&stats, &setup, elapsed);

    if args.check || output.is_some() {
        let (frame, _) = sim.frame(&setup);
        if args.check {
            check(&scene, &frame)?;
        }
        if let Some(path) = &output {
            frame
                .write_png(path, scene.image.encoding)
                .with_context(|| format!("{}: cannot write PNG", path.display()))?;
            eprintln!("proof: simulated image -> {}", path.display());
        }
    }
    if let Some(path) = report {
        let json = serde_json::json!({
            "scene": scene_name(args),
            "width": setup.width,
            "height": setup.height,
            "config": cfg,
            "stats": stats.to_json(),
        });
        write(&path, serde_json::to_string_pretty(&json)?.as_bytes())?;
    }
    if let Some(path) = stats_txt {
        write(&path, stats.dump_text().as_bytes())?;
    }
    Ok(())
}

fn scene_name(args: &Args) -> String {
    match (&args.scene.scene, args.teapot) {
        (Some(p), _) => p.display().to_string(),
        (None, Some(n)) => format!("teapot:{n}"),
        (None, None) => scene::file::DEFAULT_SCENE_NAME.to_string(),
    }
}

fn write(path: &Path, bytes: &[u8]) -> Result<()> {
    proof::frame::write_atomically(path, bytes)
        .with_context(|| format!("{}: cannot write", path.display()))
}

/// Renders the scene with the renderer and compares frame buffers bit for bit.
fn check(scene: &Scene, frame: &proof::frame::FrameBuffer) -> Result<()> {
    let rendered = Renderer::new(0).render(scene).frame;
    let (a, b) = (frame.bits(), rendered.bits());
    if let Some(k) = a.iter().zip(&b).position(|(x, y)| x != y) {
        let p = k / 3;
        bail!(
            "--check: the simulator's frame buffer differs from the renderer's at pixel ({}, {}) \
             (replay with `proof render --pixel {},{}`)",
            p % frame.width as usize,
            p / frame.width as usize,
            p % frame.width as usize,
            p / frame.width as usize
        );
    }
    eprintln!("proof: --check: frame buffer bit-identical to the renderer's");
    Ok(())
}

fn print_summary(s: &proof_sim::stats::StatGroup, setup: &FrameSetup, elapsed: f64) {
    println!(
        "{}x{}, {} objects on {} OPs in {} pass(es) (reuse factor {:.2}); simulated in {:.2} s",
        setup.width,
        setup.height,
        s.get("opp.objects"),
        s.get("opp.ops"),
        s.get("opp.passes"),
        s.value("opp.reuse_factor"),
        elapsed
    );
    println!(
        "frame: {} cycles, {:.1} frames/s at {:.1} MHz; {:.2} MHz for {} frames/s",
        s.get("machine.cycles"),
        s.value("machine.fps"),
        s.value("machine.clock_hz") / 1e6,
        s.value("machine.clock_for_target_mhz"),
        s.value("machine.target_fps"),
    );
    println!(
        "opp: {} cycles ({:.3} per pixel), mean list {:.3}, jams {}, holes {} ({} filled), \
         {} idle output slots, {} input stalls, OP utilisation {:.5}",
        s.get("opp.cycles"),
        s.value("opp.cycles") / s.value("opp.pixels"),
        s.value("opp.mean_list_length"),
        s.get("opp.jams"),
        s.get("opp.holes"),
        s.get("opp.bubbles_filled"),
        s.get("opp.bubbles_out"),
        s.get("opp.input_stall_cycles"),
        s.value("opp.op.utilisation"),
    );
    println!(
        "shading: {} pipelines x {} light-source processors ({} needed to keep up), {} cycles",
        s.get("shading.pipelines"),
        s.get("shading.stages"),
        s.get("shading.processors_needed"),
        s.get("shading.cycles"),
    );
    println!(
        "filter: {} processors ({} needed to keep up), {:.3} entries per subscanline, {} cycles",
        s.get("filter.processors"),
        s.get("filter.processors_needed"),
        s.value("filter.entries_per_job"),
        s.get("filter.cycles"),
    );
}

/// The scenes a sweep uses when none is given.
fn default_specs(sweep: Sweep) -> &'static [&'static str] {
    match sweep {
        Sweep::Fifo | Sweep::Shading => &["teapot:8"],
        Sweep::Realtime => &["teapot:2", "teapot:16"],
        Sweep::Objects => &["teapot:1", "teapot:2", "teapot:4", "teapot:8", "teapot:16"],
        Sweep::ImageSpace => &["teapot:8", "teapot:2", "teapot:4", "teapot:16"],
    }
}

fn load_spec(spec: &str, args: &Args) -> Result<NamedScene> {
    let mut scene = match spec.strip_prefix("teapot:") {
        Some(n) => {
            let n: u32 = n
                .parse()
                .with_context(|| format!("--sweep-scene {spec}: expected teapot:N"))?;
            sweep::teapot_scene(n).map_err(anyhow::Error::msg)?
        }
        None => common::load_scene(Path::new(spec), &args.scene.overrides)?,
    };
    args.scene.overrides.apply(&mut scene)?;
    check_list_memory(&geometry_processor(&scene), &args.budget, spec)?;
    let name = Path::new(spec)
        .file_stem()
        .map_or(spec.to_string(), |s| s.to_string_lossy().into_owned());
    Ok(NamedScene {
        name: if spec.starts_with("teapot:") {
            spec.to_string()
        } else {
            name
        },
        scene,
    })
}

/// The simulator keeps every pixel's list for the whole frame (the hardware's list memory,
/// and the shading and filter stages' inputs): refuses a frame whose lists would not fit
/// in the memory budget, counting them first in two streaming passes of O(pixels) memory.
fn check_list_memory(setup: &FrameSetup, budget: &common::BudgetArgs, name: &str) -> Result<()> {
    let lengths = proof::opp::classifier_stats::list_lengths(setup, setup.classifier);
    let entries: u64 = lengths.iter().map(|&n| n as u64).sum();
    // The list memory and the two stages' copies of it, and a few words per pixel each.
    let bytes = 3 * entries * std::mem::size_of::<proof::opp::Entry>() as u64
        + lengths.len() as u64 * 3 * 32
        + proof::render::budget::setup_bytes(setup);
    let allowed = budget.memory_budget << 20;
    if bytes > allowed {
        bail!(
            "{name}: the simulator keeps all {entries} list entries of the frame, about \
             {:.0} MiB, over the memory budget of {} MiB (raise it with --memory-budget, or \
             simulate a smaller --size)",
            proof::render::budget::mib(bytes),
            budget.memory_budget
        );
    }
    Ok(())
}

fn run_sweeps(args: &Args, cfg: SimConfig, which: SweepArg) -> Result<()> {
    let sweeps: Vec<Sweep> = match which {
        SweepArg::Fifo => vec![Sweep::Fifo],
        SweepArg::Realtime => vec![Sweep::Realtime],
        SweepArg::Shading => vec![Sweep::Shading],
        SweepArg::Objects => vec![Sweep::Objects],
        SweepArg::ImageSpace => vec![Sweep::ImageSpace],
        SweepArg::All => Sweep::ALL.to_vec(),
    };
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("{}: cannot create directory", args.out.display()))?;
    let sweep_cfg = SweepConfig {
        sim: cfg,
        image: ImageSpaceConfig {
            processors: args.image_processors,
            broadcast_cycles: args.load_cycles,
            ..ImageSpaceConfig::default()
        },
        ops: args.sweep_ops,
    };
    for s in sweeps {
        let specs: Vec<String> = if args.sweep_scenes.is_empty() {
            default_specs(s).iter().map(|x| x.to_string()).collect()
        } else {
            args.sweep_scenes.clone()
        };
        let scenes = specs
            .iter()
            .map(|spec| load_spec(spec, args))
            .collect::<Result<Vec<_>>>()?;
        let bar = progress_bar(s.runs(scenes.len()), s.name());
        let result = sweep::run(s, &scenes, &sweep_cfg, &mut |label| {
            bar.set_message(label.to_string());
            bar.inc(1);
        })
        .map_err(anyhow::Error::msg)?;
        bar.finish_and_clear();
        let mut text = String::new();
        for t in &result.tables {
            text.push_str(&t.text());
            text.push('\n');
        }
        for f in &result.findings {
            text.push_str(&format!("- {f}\n"));
        }
        print!("{text}");
        write(&args.out.join(format!("{}.txt", s.name())), text.as_bytes())?;
        for (stem, chart) in &result.charts {
            let path = args.out.join(format!("{stem}.svg"));
            proof_sim::plot::write_svg(chart, &path).map_err(anyhow::Error::msg)?;
            eprintln!("proof: chart -> {}", path.display());
        }
    }
    Ok(())
}
