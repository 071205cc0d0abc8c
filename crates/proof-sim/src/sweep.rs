//! Sweeps that answer the paper's open questions, each a table and SVG charts.
//!
//! In: the scenes to sweep (named), the base [`SimConfig`] and [`ImageSpaceConfig`]. Out: a
//! [`SweepResult`] with tables (printed by `proof simulate --sweep NAME`) and charts (written
//! as SVG). Every number comes from a simulation run here; nothing is tabulated by hand.
//!
//! | sweep | question |
//! |---|---|
//! | `fifo` | §4.3: does a FIFO deeper than one word gain less than 2 %? |
//! | `realtime` | §4.2: can the OPP make 30 frames/s at 512×512, and at what clock? |
//! | `shading` | §5.2.1, §6.2: how many light-source and filter processors at that rate? |
//! | `objects` | §4.2: frame time against object count beyond the OP count, both remedies |
//! | `image-space` | §2: object space against image space, against resolution and object count |

use std::fmt::Write;

use proof::geometry::{geometry_processor, FrameSetup};
use proof::scene::builtin::builtin_mesh;
use proof::scene::{default_scene, Scene};

use crate::assign::Assignment;
use crate::config::{ChainOrder, OppConfig, Remedy, ShadingConfig, SimConfig};
use crate::filter::{processors_needed, FilterInput};
use crate::image_space::{self, ImageSpaceConfig};
use crate::opp::{self, OppRun};
use crate::plot::{Chart, Series};
use crate::shading::{self, pipelines_needed, ShadingInput};

/// A scene to sweep and the name its rows carry.
pub struct NamedScene {
    pub name: String,
    pub scene: Scene,
}

/// The built-in teapot scene with the teapot tessellated `subdivisions` times per patch side
/// (2: the appendix's coarse pot; 16: a fine one).
pub fn teapot_scene(subdivisions: u32) -> Result<Scene, String> {
    let mut scene = default_scene();
    let mesh = builtin_mesh("teapot", Some(subdivisions))?;
    scene.models[0].mesh = mesh;
    Ok(scene)
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sweep {
    Fifo,
    Realtime,
    Shading,
    Objects,
    ImageSpace,
}

impl Sweep {
    pub const ALL: [Sweep; 5] = [
        Sweep::Fifo,
        Sweep::Realtime,
        Sweep::Shading,
        Sweep::Objects,
        Sweep::ImageSpace,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Sweep::Fifo => "fifo",
            Sweep::Realtime => "realtime",
            Sweep::Shading => "shading",
            Sweep::Objects => "objects",
            Sweep::ImageSpace => "image-space",
        }
    }

    /// Simulation runs the sweep makes over `scenes` scenes (for a progress bar).
    pub fn runs(self, scenes: usize) -> u64 {
        let s = scenes as u64;
        match self {
            Sweep::Fifo => s * (FIFO_DEPTHS.len() * ChainOrder::ALL.len()) as u64,
            Sweep::Realtime => s,
            Sweep::Shading => s,
            Sweep::Objects => s * 3,
            Sweep::ImageSpace => RESOLUTIONS.len() as u64 + s,
        }
    }
}

/// Parameters the sweeps share.
#[derive(Clone, Debug)]
pub struct SweepConfig {
    pub sim: SimConfig,
    pub image: ImageSpaceConfig,
    /// OPs of the chain in the `objects` sweep.
    pub ops: u32,
}

/// A table of results.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Table {
    pub title: String,
    pub columns: Vec<String>,
    pub rows: Vec<Vec<String>>,
}

impl Table {
    fn new(title: &str, columns: &[&str]) -> Table {
        Table {
            title: title.to_string(),
            columns: columns.iter().map(|c| c.to_string()).collect(),
            rows: Vec::new(),
        }
    }

    fn row(&mut self, cells: Vec<String>) {
        self.rows.push(cells);
    }

    /// Aligned text, a header line and one line per row.
    pub fn text(&self) -> String {
        let widths: Vec<usize> = (0..self.columns.len())
            .map(|c| {
                self.rows
                    .iter()
                    .map(|r| r[c].len())
                    .chain([self.columns[c].len()])
                    .max()
                    .unwrap_or(0)
            })
            .collect();
        let mut out = format!("{}\n", self.title);
        let line = |cells: &[String]| {
            cells
                .iter()
                .zip(&widths)
                .map(|(c, w)| format!("{c:>w$}"))
                .collect::<Vec<_>>()
                .join("  ")
        };
        let _ = writeln!(out, "{}", line(&self.columns));
        for r in &self.rows {
            let _ = writeln!(out, "{}", line(r));
        }
        out
    }
}

/// What a sweep found.
#[derive(Clone, Debug, Default)]
pub struct SweepResult {
    pub tables: Vec<Table>,
    /// `(file stem, chart)`.
    pub charts: Vec<(String, Chart)>,
    /// One-line answers to the sweep's question.
    pub findings: Vec<String>,
}

/// Runs `sweep`; `tick(label)` is called after every simulation run.
pub fn run(
    sweep: Sweep,
    scenes: &[NamedScene],
    cfg: &SweepConfig,
    tick: &mut dyn FnMut(&str),
) -> Result<SweepResult, String> {
    if scenes.is_empty() {
        return Err(format!("sweep {} needs at least one scene", sweep.name()));
    }
    Ok(match sweep {
        Sweep::Fifo => fifo(scenes, cfg, tick),
        Sweep::Realtime => realtime(scenes, cfg, tick),
        Sweep::Shading => shading_sweep(scenes, cfg, tick),
        Sweep::Objects => objects(scenes, cfg, tick),
        Sweep::ImageSpace => image_space_sweep(scenes, cfg, tick),
    })
}

/// The OPP alone, for `setup`.
pub fn opp_run(setup: &FrameSetup, cfg: &OppConfig) -> OppRun {
    let a = Assignment::new(setup, cfg.ops, cfg.remedy, cfg.order);
    opp::run(setup, a, cfg, &mut |_| {})
}

fn pct(x: f64) -> String {
    format!("{:.2}", 100.0 * x)
}

const FIFO_DEPTHS: [u32; 5] = [0, 1, 2, 4, 8];

fn fifo(scenes: &[NamedScene], cfg: &SweepConfig, tick: &mut dyn FnMut(&str)) -> SweepResult {
    let mut table = Table::new(
        "FIFO depth (§4.3): OPP cycles per frame, one OP per object",
        &[
            "scene",
            "objects",
            "order",
            "depth",
            "cycles",
            "gain vs 1 (%)",
            "jams",
            "holes",
            "filled",
            "bubbles out",
            "input stalls",
        ],
    );
    let mut series = Vec::new();
    let mut findings = Vec::new();
    for s in scenes {
        let setup = geometry_processor(&s.scene);
        for order in ChainOrder::ALL {
            let mut points = Vec::new();
            let mut at_one = 0u64;
            let mut cycles_by_depth = Vec::new();
            for depth in FIFO_DEPTHS {
                let opp_cfg = OppConfig {
                    ops: None,
                    fifo_depth: depth,
                    order,
                    remedy: Remedy::Feedback,
                    ..cfg.sim.opp.clone()
                };
                let r = opp_run(&setup, &opp_cfg);
                tick(&format!("{} {} depth {depth}", s.name, order.name()));
                if depth == 1 {
                    at_one = r.cycles;
                }
                cycles_by_depth.push((depth, r.cycles));
                let p = &r.passes[0];
                let gain = if depth >= 1 {
                    pct((at_one as f64 - r.cycles as f64) / at_one as f64)
                } else {
                    "-".into()
                };
                table.row(vec![
                    s.name.clone(),
                    setup.objects.len().to_string(),
                    order.name().into(),
                    depth.to_string(),
                    r.cycles.to_string(),
                    gain,
                    r.total(|o| o.jams).to_string(),
                    r.total(|o| o.holes).to_string(),
                    p.bubbles_filled.to_string(),
                    p.bubbles_out.to_string(),
                    p.input_stalls.to_string(),
                ]);
                points.push((depth as f64, r.cycles as f64));
            }
            let best = cycles_by_depth.iter().map(|c| c.1).min().unwrap_or(at_one);
            findings.push(format!(
                "{} ({}): depth 1 → 8 gains {} %; depth 0 → 1 gains {} %",
                s.name,
                order.name(),
                pct((at_one as f64 - best as f64) / at_one as f64),
                pct((cycles_by_depth[0].1 as f64 - at_one as f64) / cycles_by_depth[0].1 as f64),
            ));
            series.push(Series {
                name: format!("{} {}", s.name, order.name()),
                points: points
                    .iter()
                    .map(|&(d, c)| (d, c / at_one as f64))
                    .collect(),
            });
        }
    }
    SweepResult {
        tables: vec![table],
        charts: vec![(
            "fifo-depth".into(),
            Chart {
                title: "OPP frame cycles vs FIFO depth (relative to depth 1)".into(),
                x_label: "FIFO depth (words)".into(),
                y_label: "cycles / cycles at depth 1".into(),
                series,
                log_x: false,
                log_y: false,
            },
        )],
        findings,
    }
}

fn realtime(scenes: &[NamedScene], cfg: &SweepConfig, tick: &mut dyn FnMut(&str)) -> SweepResult {
    let mut table = Table::new(
        "Real time (§4.2): OPP cycles per frame and the clock for 30 frames/s",
        &[
            "scene",
            "size",
            "objects",
            "mean list",
            "cycles",
            "cycles/pixel",
            "MHz for 30 fps",
            "fps at clock",
        ],
    );
    let mut points = Vec::new();
    let mut findings = Vec::new();
    for s in scenes {
        let setup = geometry_processor(&s.scene);
        let opp_cfg = OppConfig {
            ops: None,
            remedy: Remedy::Feedback,
            ..cfg.sim.opp.clone()
        };
        let r = opp_run(&setup, &opp_cfg);
        tick(&s.name);
        let pixels = setup.width as f64 * setup.height as f64;
        let mhz = r.cycles as f64 * cfg.sim.target_fps / 1e6;
        let fps = cfg.sim.clock_hz() / r.cycles as f64;
        table.row(vec![
            s.name.clone(),
            format!("{}x{}", setup.width, setup.height),
            setup.objects.len().to_string(),
            format!("{:.3}", r.entries_out() as f64 / pixels),
            r.cycles.to_string(),
            format!("{:.3}", r.cycles as f64 / pixels),
            format!("{mhz:.2}"),
            format!("{fps:.1}"),
        ]);
        findings.push(format!(
            "{}: {} cycles/frame; {:.0} frames/s at {} MHz; {:.2} MHz for {} frames/s",
            s.name, r.cycles, fps, cfg.sim.clock_mhz, mhz, cfg.sim.target_fps
        ));
        points.push((setup.objects.len() as f64, mhz));
    }
    SweepResult {
        tables: vec![table],
        charts: vec![(
            "realtime-clock".into(),
            Chart {
                title: format!("Clock the OPP needs for {} frames/s", cfg.sim.target_fps),
                x_label: "objects".into(),
                y_label: "MHz".into(),
                series: vec![Series {
                    name: "one OP per object".into(),
                    points,
                }],
                log_x: true,
                log_y: false,
            },
        )],
        findings,
    }
}

const LIGHT_COUNTS: [u32; 3] = [1, 2, 8];
const INITIATION_INTERVALS: [u32; 4] = [1, 4, 16, 64];
const FILTER_ENTRY_CYCLES: [u32; 4] = [1, 4, 8, 16];

fn shading_sweep(
    scenes: &[NamedScene],
    cfg: &SweepConfig,
    tick: &mut dyn FnMut(&str),
) -> SweepResult {
    let mut lsp = Table::new(
        "Shading stage (§5.2.1): light-source processors to keep up with the OPP",
        &[
            "scene",
            "lights",
            "II",
            "latency",
            "entries",
            "pipelines",
            "processors",
        ],
    );
    let mut filt = Table::new(
        "Filter stage (§6.2): subscanline processors to keep up with the shading stage",
        &[
            "scene",
            "cycles/entry",
            "setup",
            "jobs",
            "entries/job",
            "processors",
        ],
    );
    let mut lsp_series: Vec<Series> = INITIATION_INTERVALS
        .iter()
        .map(|ii| Series {
            name: format!("II {ii}"),
            points: Vec::new(),
        })
        .collect();
    let mut filter_series = Vec::new();
    let mut findings = Vec::new();
    for (index, s) in scenes.iter().enumerate() {
        let setup = geometry_processor(&s.scene);
        let r = opp_run(
            &setup,
            &OppConfig {
                ops: None,
                remedy: Remedy::Feedback,
                ..cfg.sim.opp.clone()
            },
        );
        tick(&s.name);
        let mut input = ShadingInput::new(&setup, &r.lists, &r.exit_slot);
        for lights in LIGHT_COUNTS {
            input.lights = lights;
            for (k, &ii) in INITIATION_INTERVALS.iter().enumerate() {
                let sc = ShadingConfig {
                    pipelines: None,
                    initiation_interval: ii,
                    latency: cfg.sim.shading.latency.max(ii),
                };
                let p = pipelines_needed(&input, &sc, r.cycles);
                let processors = p * (1 + 2 * lights);
                lsp.row(vec![
                    s.name.clone(),
                    lights.to_string(),
                    ii.to_string(),
                    sc.latency.to_string(),
                    input.shaded_entries().to_string(),
                    p.to_string(),
                    processors.to_string(),
                ]);
                if index == 0 {
                    lsp_series[k]
                        .points
                        .push((lights as f64, processors as f64));
                }
                if ii == cfg.sim.shading.initiation_interval {
                    findings.push(format!(
                        "{}: {lights} light(s), II {ii}: {p} pipelines = {processors} light-source processors",
                        s.name
                    ));
                }
            }
        }
        // The filter stage behind a shading stage that keeps up (the configured lights).
        input.lights = setup.shading.lights.len() as u32;
        let p = pipelines_needed(&input, &cfg.sim.shading, r.cycles);
        let shaded = shading::run(&input, &cfg.sim.shading, p);
        let f_input = FilterInput::new(&setup, &r.lists);
        let mut points = Vec::new();
        for cycles in FILTER_ENTRY_CYCLES {
            let fc = crate::config::FilterConfig {
                processors: None,
                entry_cycles: cycles,
                ..cfg.sim.filter.clone()
            };
            let f = processors_needed(&f_input, &fc, &shaded.ready, shaded.cycles);
            filt.row(vec![
                s.name.clone(),
                cycles.to_string(),
                fc.setup_cycles.to_string(),
                f_input.walked.len().to_string(),
                format!(
                    "{:.3}",
                    f_input.entry_walks() as f64 / f_input.walked.len() as f64
                ),
                f.to_string(),
            ]);
            findings.push(format!(
                "{}: filter at {cycles} cycles/entry + {} setup: {f} processors",
                s.name, fc.setup_cycles
            ));
            points.push((cycles as f64, f as f64));
        }
        filter_series.push(Series {
            name: s.name.clone(),
            points,
        });
    }
    SweepResult {
        tables: vec![lsp, filt],
        charts: vec![
            (
                "shading-processors".into(),
                Chart {
                    title: format!(
                        "Light-source processors to keep up with the OPP ({})",
                        scenes[0].name
                    ),
                    x_label: "lights".into(),
                    y_label: "light-source processors".into(),
                    series: lsp_series,
                    log_x: false,
                    log_y: true,
                },
            ),
            (
                "filter-processors".into(),
                Chart {
                    title: "Filter processors to keep up with the shading stage".into(),
                    x_label: "cycles per entry walked".into(),
                    y_label: "filter processors".into(),
                    series: filter_series,
                    log_x: false,
                    log_y: false,
                },
            ),
        ],
        findings,
    }
}

fn objects(scenes: &[NamedScene], cfg: &SweepConfig, tick: &mut dyn FnMut(&str)) -> SweepResult {
    let n = cfg.ops;
    let mut table = Table::new(
        &format!("More objects than OPs (§4.2): {n} OPs"),
        &[
            "scene",
            "objects",
            "remedy",
            "passes",
            "OPs needed",
            "reuse factor",
            "cycles",
            "vs one OP per object",
        ],
    );
    let names = ["one OP per object", "feedback", "reuse"];
    let mut series: Vec<Series> = names
        .iter()
        .map(|s| Series {
            name: s.to_string(),
            points: Vec::new(),
        })
        .collect();
    let mut findings = Vec::new();
    for s in scenes {
        let setup = geometry_processor(&s.scene);
        let objects = setup.objects.len() as f64;
        let runs = [
            (None, Remedy::Feedback),
            (Some(n), Remedy::Feedback),
            (Some(n), Remedy::Reuse),
        ];
        let mut ideal = 0u64;
        let mut line = Vec::new();
        for (k, (ops, remedy)) in runs.into_iter().enumerate() {
            let r = opp_run(
                &setup,
                &OppConfig {
                    ops,
                    remedy,
                    ..cfg.sim.opp.clone()
                },
            );
            tick(&format!("{} {}", s.name, names[k]));
            if k == 0 {
                ideal = r.cycles;
            }
            let a = &r.assignment;
            table.row(vec![
                s.name.clone(),
                setup.objects.len().to_string(),
                names[k].into(),
                a.passes.to_string(),
                a.ops_needed.to_string(),
                format!("{:.2}", a.reuse_factor()),
                r.cycles.to_string(),
                format!("{:.2}x", r.cycles as f64 / ideal as f64),
            ]);
            series[k].points.push((objects, r.cycles as f64));
            line.push(format!(
                "{} {} passes {:.2}x",
                names[k],
                a.passes,
                r.cycles as f64 / ideal as f64
            ));
        }
        findings.push(format!(
            "{} ({} objects): {}",
            s.name,
            objects,
            line.join("; ")
        ));
    }
    SweepResult {
        tables: vec![table],
        charts: vec![(
            "objects-remedies".into(),
            Chart {
                title: format!("OPP frame cycles vs objects, {n} OPs"),
                x_label: "objects".into(),
                y_label: "cycles per frame".into(),
                series,
                log_x: true,
                log_y: true,
            },
        )],
        findings,
    }
}

const RESOLUTIONS: [u32; 4] = [128, 256, 512, 1024];

fn image_space_sweep(
    scenes: &[NamedScene],
    cfg: &SweepConfig,
    tick: &mut dyn FnMut(&str),
) -> SweepResult {
    let m = cfg.image.processors;
    let mut by_res = Table::new(
        &format!(
            "Object space vs image space (§2) against resolution: {} (OPP: one OP per object; image space: {m} processors)",
            scenes[0].name
        ),
        &["size", "objects", "OPP cycles", "image-space cycles", "image/OPP"],
    );
    let mut by_obj = Table::new(
        &format!(
            "Object space vs image space (§2) against object count ({m} image-space processors)"
        ),
        &[
            "scene",
            "size",
            "objects",
            "OPP cycles",
            "image-space cycles",
            "image/OPP",
        ],
    );
    let opp_cfg = OppConfig {
        ops: None,
        remedy: Remedy::Feedback,
        ..cfg.sim.opp.clone()
    };
    let mut res_series = [Vec::new(), Vec::new()];
    for size in RESOLUTIONS {
        let mut scene = scenes[0].scene.clone();
        scene.image.width = size;
        scene.image.height = size;
        let setup = geometry_processor(&scene);
        let r = opp_run(&setup, &opp_cfg);
        let img = image_space::run(&setup, &cfg.image);
        tick(&format!("{} at {size}", scenes[0].name));
        by_res.row(vec![
            format!("{size}x{size}"),
            setup.objects.len().to_string(),
            r.cycles.to_string(),
            img.cycles.to_string(),
            format!("{:.2}", img.cycles as f64 / r.cycles as f64),
        ]);
        let pixels = size as f64 * size as f64;
        res_series[0].push((pixels, r.cycles as f64));
        res_series[1].push((pixels, img.cycles as f64));
    }
    let mut obj_series = [Vec::new(), Vec::new()];
    for s in scenes {
        let setup = geometry_processor(&s.scene);
        let r = opp_run(&setup, &opp_cfg);
        let img = image_space::run(&setup, &cfg.image);
        tick(&s.name);
        by_obj.row(vec![
            s.name.clone(),
            format!("{}x{}", setup.width, setup.height),
            setup.objects.len().to_string(),
            r.cycles.to_string(),
            img.cycles.to_string(),
            format!("{:.2}", img.cycles as f64 / r.cycles as f64),
        ]);
        let objects = setup.objects.len() as f64;
        obj_series[0].push((objects, r.cycles as f64));
        obj_series[1].push((objects, img.cycles as f64));
    }
    let chart = |title: String, x: &str, series: [Vec<(f64, f64)>; 2]| Chart {
        title,
        x_label: x.into(),
        y_label: "cycles per frame".into(),
        series: vec![
            Series {
                name: "object space (OPP, one OP per object)".into(),
                points: series[0].clone(),
            },
            Series {
                name: format!("image space ({m} processors)"),
                points: series[1].clone(),
            },
        ],
        log_x: true,
        log_y: true,
    };
    SweepResult {
        tables: vec![by_res, by_obj],
        charts: vec![
            (
                "space-vs-resolution".into(),
                chart(
                    format!("Frame cycles vs resolution ({})", scenes[0].name),
                    "pixels",
                    res_series,
                ),
            ),
            (
                "space-vs-objects".into(),
                chart("Frame cycles vs object count".into(), "objects", obj_series),
            ),
        ],
        findings: Vec::new(),
    }
}
