//! `proof figures [OUT_DIR]`: the paper's appendix, reproduced (issue 3, item 8).
//!
//! In: nothing but the built-in teapot (so it runs from a fresh clone). Out, in `OUT_DIR`
//! (default `figures/`): for a "coarse" pot (2 subdivisions per Bézier patch, the
//! appendix's Figures 5 and 6) and a "fine" one (`--fine`, default 8: Figures 7 and 8), a
//! side view with a strong highlight rendered with Phong shading and normalised normals,
//! with unnormalised normals (the appendix's experiment, §5.2.2), with Gouraud and with fast
//! Phong; per variant a difference image against the normalised Phong render and an
//! enlarged detail of the highlight; the three coverage classifiers' statistics on each pot
//! (§4.5: false partials and the mean list length they cause) with a picture of each one's
//! list lengths; and `index.html` and
//! `index.md` showing all of it side by side with captions and numbers, plus `figures.json`
//! with the numbers and the two scene files, so any picture can be re-rendered with
//! `proof render`.
//!
//! The appendix's claim to look for: with unnormalised normals the coarse pot looks
//! "textured" where it is highlighted (the triangulation shows, because the interpolated
//! normal is shorter inside each triangle and `(N·H)^m` amplifies that), the fine pot only
//! at a few critical points. The numbers say the same: the difference from the normalised
//! render is much larger on the coarse pot.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};
use proof::frame::FrameBuffer;
use proof::geometry::geometry_processor;
use proof::opp::classifier_stats::{classifier_stats, list_lengths, ClassifierStats};
use proof::render::Renderer;
use proof::scene::{parse_scene, ClassifierKind, Encoding, ShadingModel};
use serde::Serialize;

use super::compare::{self, Metrics, Rgb8};

#[derive(clap::Args)]
pub struct Args {
    /// Directory to write the figures and the index pages to (created if missing).
    #[arg(default_value = "figures")]
    pub out_dir: PathBuf,
    /// Image size, WIDTHxHEIGHT.
    #[arg(long, default_value = "640x420")]
    pub size: String,
    /// Subdivisions per Bézier patch of the fine teapot (the coarse one has 2).
    #[arg(long, default_value_t = 8)]
    pub fine: u32,
    /// Worker threads (0: one per core).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
}

/// Subdivisions of the appendix's coarse pot.
const COARSE: u32 = 2;

/// One teapot of the appendix.
struct Pot {
    key: &'static str,
    title: &'static str,
    subdivisions: u32,
    /// The paper's figure numbers for normalised and unnormalised Phong.
    figures: [u32; 2],
}

/// One way of shading the pot.
#[derive(Clone, Copy)]
struct Variant {
    key: &'static str,
    title: &'static str,
    model: ShadingModel,
    normalize: bool,
}

const VARIANTS: [Variant; 4] = [
    Variant {
        key: "phong",
        title: "Phong, normalised normals",
        model: ShadingModel::Phong,
        normalize: true,
    },
    Variant {
        key: "phong-unnormalised",
        title: "Phong, unnormalised normals",
        model: ShadingModel::Phong,
        normalize: false,
    },
    Variant {
        key: "gouraud",
        title: "Gouraud",
        model: ShadingModel::Gouraud,
        normalize: true,
    },
    Variant {
        key: "fast-phong",
        title: "Fast Phong (Bishop & Weimer)",
        model: ShadingModel::FastPhong,
        normalize: true,
    },
];

/// The numbers of one rendered variant.
#[derive(Serialize)]
struct VariantResult {
    variant: String,
    title: String,
    /// The paper's figure this reproduces, if any.
    figure: Option<u32>,
    image: String,
    diff: Option<String>,
    detail: String,
    render_ms: f64,
    /// Against the normalised Phong render of the same pot.
    against_phong: Option<Metrics>,
}

#[derive(Serialize)]
struct PotResult {
    pot: String,
    title: String,
    subdivisions: u32,
    objects: u64,
    scene: String,
    variants: Vec<VariantResult>,
    classifiers: Vec<ClassifierStats>,
    /// Per classifier (same order), a picture of every pixel's list length.
    list_images: Vec<String>,
}

pub fn run(args: Args) -> Result<()> {
    let start = Instant::now();
    let (width, height) = super::common::parse_size(&args.size)?;
    std::fs::create_dir_all(&args.out_dir)
        .with_context(|| format!("{}: cannot create directory", args.out_dir.display()))?;
    let pots = [
        Pot {
            key: "coarse",
            title: "Coarse teapot",
            subdivisions: COARSE,
            figures: [5, 6],
        },
        Pot {
            key: "fine",
            title: "Fine teapot",
            subdivisions: args.fine,
            figures: [7, 8],
        },
    ];
    let renderer = Renderer::new(args.threads);
    let mut results = Vec::new();
    for pot in &pots {
        results.push(figure_pot(&args.out_dir, pot, width, height, &renderer)?);
    }
    let out = &args.out_dir;
    write(
        out,
        "figures.json",
        &serde_json::to_string_pretty(&results)?,
    )?;
    write(out, "index.md", &markdown(&results))?;
    write(out, "index.html", &html(&results))?;
    eprintln!(
        "proof: figures in {:.1} s -> {}",
        start.elapsed().as_secs_f64(),
        out.join("index.html").display()
    );
    Ok(())
}

fn write(dir: &Path, name: &str, text: &str) -> Result<()> {
    let path = dir.join(name);
    proof::frame::write_atomically(&path, text.as_bytes())
        .with_context(|| format!("{}: cannot write", path.display()))
}

/// The appendix's view: the pot from the side, slightly from above, a strong key light from
/// the upper left in front and a dim fill from the right, a glossy material.
fn scene_text(subdivisions: u32, width: u32, height: u32) -> String {
    format!(
        r#"# proof figures: the appendix's teapot, {subdivisions} subdivisions per Bezier patch.
# Re-render any variant with e.g. `proof render THIS.toml --shading gouraud`.
[image]
width = {width}
height = {height}
background = [0.0, 0.0, 0.0]

[camera]
projection = "perspective"
eye = [0.6, -13.5, 4.5]
target = [0.2, 0.0, 1.45]
up = [0.0, 0.0, 1.0]
fov_y_deg = 24.0
near = 5.0
far = 25.0

[shading]
model = "phong"
normalize = true
ambient = [0.1, 0.1, 0.1]
two_sided = true

[filter]
kind = "tent"

[[lights]]
kind = "directional"
to_light = [-0.6, -1.0, 0.9]
intensity = [1.0, 1.0, 1.0]

[[lights]]
kind = "directional"
to_light = [1.0, -0.4, 0.3]
intensity = [0.3, 0.3, 0.3]

[[objects]]
mesh = "builtin:teapot"
subdivisions = {subdivisions}
material = {{ kd = [0.75, 0.45, 0.25], ks = 0.6, m = 20.0 }}
"#
    )
}

/// Renders every variant of one pot, with differences, details and classifier statistics.
fn figure_pot(
    out: &Path,
    pot: &Pot,
    width: u32,
    height: u32,
    renderer: &Renderer,
) -> Result<PotResult> {
    let text = scene_text(pot.subdivisions, width, height);
    let scene_name = format!("{}.toml", pot.key);
    write(out, &scene_name, &text)?;
    let base = parse_scene(&text, &out.join(&scene_name)).map_err(anyhow::Error::msg)?;

    let mut frames = Vec::new();
    for v in VARIANTS {
        let mut scene = base.clone();
        scene.shading.model = v.model;
        scene.shading.normalize = v.normalize;
        let rendered = renderer.render(&scene);
        frames.push((v, to_rgb8(&rendered.frame), rendered.stats.time_ms.total));
    }
    let reference = &frames[0].1;
    let window = detail_window(reference);
    let mut variants = Vec::new();
    for (k, (v, rgb, ms)) in frames.iter().enumerate() {
        let stem = format!("{}-{}", pot.key, v.key);
        save_png(out, &format!("{stem}.png"), rgb)?;
        let detail = format!("{stem}-detail.png");
        save_png(out, &detail, &enlarge(rgb, window, 3))?;
        let (diff, against) = if k == 0 {
            (None, None)
        } else {
            let name = format!("{stem}-diff.png");
            let d = Rgb8 {
                width: rgb.width,
                height: rgb.height,
                data: compare::diff_rgb(reference, rgb),
            };
            save_png(out, &name, &d)?;
            (Some(name), Some(compare::metrics(reference, rgb)?))
        };
        variants.push(VariantResult {
            variant: v.key.to_string(),
            title: v.title.to_string(),
            figure: match (v.model, v.normalize) {
                (ShadingModel::Phong, true) => Some(pot.figures[0]),
                (ShadingModel::Phong, false) => Some(pot.figures[1]),
                _ => None,
            },
            image: format!("{stem}.png"),
            diff,
            detail,
            render_ms: *ms,
            against_phong: against,
        });
    }
    let setup = geometry_processor(&base);
    let mut list_images = Vec::new();
    for kind in ClassifierKind::ALL {
        let name = format!("{}-lists-{}.png", pot.key, kind.name());
        let lengths = list_lengths(&setup, kind);
        save_png(out, &name, &list_length_picture(width, height, &lengths))?;
        list_images.push(name);
    }
    Ok(PotResult {
        pot: pot.key.to_string(),
        title: pot.title.to_string(),
        subdivisions: pot.subdivisions,
        objects: setup.stats.objects,
        scene: scene_name,
        variants,
        classifiers: classifier_stats(&setup),
        list_images,
    })
}

/// Colours of list lengths 0, 1, …, 7 and more.
const LIST_PALETTE: [[u8; 3]; 8] = [
    [0, 0, 0],
    [40, 40, 130],
    [30, 110, 180],
    [40, 170, 120],
    [150, 200, 50],
    [250, 220, 30],
    [250, 140, 20],
    [230, 30, 30],
];

const LIST_LEGEND: &str = "list length 0 black, 1 dark blue, 2 blue, 3 green, 4 yellow-green, 5 yellow, 6 orange, 7 or more red";

/// Every pixel's list length in [`LIST_PALETTE`]'s colours.
fn list_length_picture(width: u32, height: u32, lengths: &[u32]) -> Rgb8 {
    let last = LIST_PALETTE.len() - 1;
    Rgb8 {
        width,
        height,
        data: lengths
            .iter()
            .flat_map(|&n| LIST_PALETTE[(n as usize).min(last)])
            .collect(),
    }
}

fn to_rgb8(frame: &FrameBuffer) -> Rgb8 {
    Rgb8 {
        width: frame.width,
        height: frame.height,
        data: frame.to_rgb8(Encoding::Linear),
    }
}

fn save_png(dir: &Path, name: &str, image: &Rgb8) -> Result<()> {
    let path = dir.join(name);
    let png = proof::frame::encode_png(image.width, image.height, &image.data)?;
    proof::frame::write_atomically(&path, &png)
        .with_context(|| format!("{}: cannot write PNG", path.display()))
}

/// A pixel rectangle `(x0, y0, side)`.
type Window = (u32, u32, u32);

/// A square around the brightest pixel of the reference (the highlight), a quarter of the
/// image's smaller side, kept inside the image.
fn detail_window(image: &Rgb8) -> Window {
    let side = (image.width.min(image.height) / 4).max(1);
    let brightest = image
        .data
        .chunks(3)
        .enumerate()
        .max_by_key(|(k, p)| {
            (
                p.iter().map(|&c| c as u32).sum::<u32>(),
                std::cmp::Reverse(*k),
            )
        })
        .map_or(0, |(k, _)| k as u32);
    let (x, y) = (brightest % image.width, brightest / image.width);
    let clamp = |c: u32, extent: u32| c.saturating_sub(side / 2).min(extent - side.min(extent));
    (clamp(x, image.width), clamp(y, image.height), side)
}

/// The window, enlarged `factor` times by repeating pixels (so the pixels stay visible).
fn enlarge(image: &Rgb8, (x0, y0, side): Window, factor: u32) -> Rgb8 {
    let n = side * factor;
    let mut data = Vec::with_capacity((n * n * 3) as usize);
    for y in 0..n {
        for x in 0..n {
            let (sx, sy) = (x0 + x / factor, y0 + y / factor);
            let k =
                ((sy.min(image.height - 1) * image.width + sx.min(image.width - 1)) * 3) as usize;
            data.extend_from_slice(&image.data[k..k + 3]);
        }
    }
    Rgb8 {
        width: n,
        height: n,
        data,
    }
}

/// A variant's caption: the paper's figure, and the numbers against normalised Phong.
fn caption(pot: &PotResult, v: &VariantResult) -> String {
    let figure = v.figure.map_or(String::new(), |f| format!("Figure {f}: "));
    let numbers = match &v.against_phong {
        None => "The reference for the differences".to_string(),
        Some(m) => format!(
            "Against normalised Phong: RMSE {:.2}, max {}, {} px > 8 levels, SSIM {:.4}",
            m.rmse, m.max, m.px_over_8, m.ssim
        ),
    };
    format!(
        "{figure}{} ({} subdivisions), {}. {numbers}.",
        pot.title, pot.subdivisions, v.title
    )
}

fn markdown(pots: &[PotResult]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# The appendix of Schneider & Claussen, reproduced by `proof figures`\n"
    );
    let _ = writeln!(s, "{}\n", INTRODUCTION);
    for pot in pots {
        let _ = writeln!(
            s,
            "## {} — {} subdivisions, {} triangles (scene: [`{}`]({}))\n",
            pot.title, pot.subdivisions, pot.objects, pot.scene, pot.scene
        );
        let header: Vec<&str> = pot.variants.iter().map(|v| v.title.as_str()).collect();
        let _ = writeln!(s, "| {} |", header.join(" | "));
        let _ = writeln!(s, "|{}", "---|".repeat(header.len()));
        let row = |f: &dyn Fn(&VariantResult) -> String| {
            pot.variants.iter().map(f).collect::<Vec<_>>().join(" | ")
        };
        let _ = writeln!(
            s,
            "| {} |",
            row(&|v| format!("![{}]({})", v.title, v.image))
        );
        let _ = writeln!(s, "| {} |", row(&|v| format!("![detail]({})", v.detail)));
        let _ = writeln!(
            s,
            "| {} |",
            row(&|v| v
                .diff
                .as_ref()
                .map_or("(reference)".into(), |d| format!("![difference ×4]({d})")))
        );
        let _ = writeln!(s, "| {} |\n", row(&|v| caption(pot, v)));
    }
    let _ = writeln!(s, "## Coverage classifiers (§4.5)\n");
    let _ = writeln!(s, "{}\n", CLASSIFIER_NOTE);
    s.push_str(&classifier_table_md(pots));
    let _ = writeln!(s, "\nWhere the lists are long ({LIST_LEGEND}):\n");
    let _ = writeln!(
        s,
        "| pot | {} |",
        ClassifierKind::ALL.map(|k| k.name()).join(" | ")
    );
    let _ = writeln!(s, "|---|{}", "---|".repeat(ClassifierKind::ALL.len()));
    for pot in pots {
        let cells: Vec<String> = pot
            .list_images
            .iter()
            .zip(&pot.classifiers)
            .map(|(img, c)| {
                format!(
                    "![{} lists]({img}) mean {:.4}",
                    c.classifier, c.mean_list_length
                )
            })
            .collect();
        let _ = writeln!(s, "| {} | {} |", pot.pot, cells.join(" | "));
    }
    s
}

/// The classifier statistics of every pot as one markdown table.
/// One classifier's row, as the Markdown and HTML tables show it.
fn classifier_cells(pot: &str, c: &ClassifierStats) -> [String; 9] {
    [
        pot.to_string(),
        c.classifier.to_string(),
        c.coverage.partial.to_string(),
        c.false_partial.to_string(),
        c.false_partial_empty.to_string(),
        c.false_partial_full.to_string(),
        format!("{:.1} %", 100.0 * c.false_partial_rate),
        format!("{:.4}", c.mean_list_length),
        format!("{:.3}", c.mean_list_length_covered),
    ]
}

fn classifier_table_md(pots: &[PotResult]) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "| pot | classifier | partial outputs | false partials (empty + full) | false-partial rate | mean list length | per covered pixel |");
    let _ = writeln!(s, "|---|---|---:|---:|---:|---:|---:|");
    for pot in pots {
        for c in &pot.classifiers {
            let [pot_name, classifier, partial, false_partial, empty, full, rate, mean, covered] =
                classifier_cells(&pot.pot, c);
            let _ = writeln!(
                s,
                "| {pot_name} | {classifier} | {partial} | {false_partial} ({empty} + {full}) | {rate} | {mean} | {covered} |"
            );
        }
    }
    s
}

const INTRODUCTION: &str = "Each row is one pot seen from the side under a strong key light. Columns: Phong shading with the interpolated normal renormalised per pixel (the appendix's Figures 5 and 7), the same without renormalising (Figures 6 and 8: the experiment of §5.2.2, whether the normalisation can be omitted), Gouraud shading, and Bishop & Weimer's fast Phong. Under each picture: an enlarged detail around the highlight, and the absolute difference from the normalised Phong render (×4, largest over R, G, B), with its numbers in 8-bit levels. The appendix expects the coarse pot without normalisation to look \"textured\" where it is highlighted — the triangulation becomes visible, since the unnormalised normal is shorter inside each triangle and the power m amplifies that — and the fine pot much less, only at a few critical points. The diffuse part of the unnormalised render is exactly Gouraud's (Duff); the highlights are not.";

const CLASSIFIER_NOTE: &str = "For each pot at the view above: the object processors' outputs over every object's bounding box under each classifier. A *false partial* is an output `Partial` where the exact subpixel mask is empty (the object is not there) or full (the object could have cut the list); the rate is their share of all partial outputs. Their cost is list length: the mean number of entries per pixel (over the whole image, and over the pixels with a non-empty list) under the paper's list rule. `exact` is the yardstick.";

fn html(pots: &[PotResult]) -> String {
    let mut s = String::new();
    s.push_str("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n<title>PROOF appendix, reproduced</title>\n<style>body{font-family:sans-serif;max-width:1400px;margin:2em auto;background:#fafafa;color:#222}table{border-collapse:collapse}td,th{padding:4px 8px;border:1px solid #ccc;vertical-align:top}td.num{text-align:right}.grid{display:grid;grid-template-columns:repeat(4,1fr);gap:10px}figure{margin:0}figure img{width:100%;image-rendering:pixelated;display:block}figcaption{font-size:0.85em;margin-top:4px}</style>\n</head><body>\n");
    s.push_str("<h1>The appendix of Schneider &amp; Claussen, reproduced by <code>proof figures</code></h1>\n");
    let _ = writeln!(s, "<p>{}</p>", html_escape(INTRODUCTION));
    for pot in pots {
        let _ = writeln!(
            s,
            "<h2>{} — {} subdivisions, {} triangles (scene: <a href=\"{}\">{}</a>)</h2>\n<div class=\"grid\">",
            pot.title, pot.subdivisions, pot.objects, pot.scene, pot.scene
        );
        for v in &pot.variants {
            let _ = writeln!(
                s,
                "<figure><img src=\"{}\" alt=\"{}\"><img src=\"{}\" alt=\"detail\">{}<figcaption>{}</figcaption></figure>",
                v.image,
                v.title,
                v.detail,
                v.diff.as_ref().map_or(String::new(), |d| format!("<img src=\"{d}\" alt=\"difference\">")),
                html_escape(&caption(pot, v))
            );
        }
        s.push_str("</div>\n");
    }
    s.push_str("<h2>Coverage classifiers (§4.5)</h2>\n");
    let _ = writeln!(s, "<p>{}</p>", html_escape(CLASSIFIER_NOTE));
    s.push_str("<table><tr><th>pot</th><th>classifier</th><th>partial outputs</th><th>false partials</th><th>of them empty</th><th>of them full</th><th>false-partial rate</th><th>mean list length</th><th>per covered pixel</th></tr>\n");
    for pot in pots {
        for c in &pot.classifiers {
            let cells = classifier_cells(&pot.pot, c);
            let (names, numbers) = cells.split_at(2);
            let _ = writeln!(
                s,
                "<tr>{}{}</tr>",
                names
                    .iter()
                    .map(|v| format!("<td>{v}</td>"))
                    .collect::<String>(),
                numbers
                    .iter()
                    .map(|v| format!("<td class=num>{v}</td>"))
                    .collect::<String>()
            );
        }
    }
    s.push_str("</table>\n");
    let _ = writeln!(s, "<p>Where the lists are long ({LIST_LEGEND}):</p>");
    for pot in pots {
        s.push_str("<div class=\"grid\" style=\"grid-template-columns:repeat(3,1fr)\">\n");
        for (img, c) in pot.list_images.iter().zip(&pot.classifiers) {
            let _ = writeln!(
                s,
                "<figure><img src=\"{img}\" alt=\"list lengths\"><figcaption>{}, {}: mean list length {:.4}</figcaption></figure>",
                pot.title, c.classifier, c.mean_list_length
            );
        }
        s.push_str("</div>\n");
    }
    s.push_str("</body></html>\n");
    s
}

fn html_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('`', "")
}

#[cfg(test)]
mod tests {
    use super::*;
    use proof::scene::Scene;

    #[test]
    fn scene_text_parses_for_both_pots() {
        for n in [COARSE, 8, 16] {
            let s: Scene = parse_scene(&scene_text(n, 64, 40), Path::new("t.toml")).unwrap();
            assert_eq!((s.image.width, s.image.height), (64, 40));
        }
    }

    #[test]
    fn detail_window_stays_inside_and_centres_the_brightest_pixel() {
        let mut img = Rgb8 {
            width: 40,
            height: 20,
            data: vec![0; 40 * 20 * 3],
        };
        let k = (3 * 40 + 38) * 3;
        img.data[k..k + 3].copy_from_slice(&[255, 255, 255]);
        let (x0, y0, side) = detail_window(&img);
        assert_eq!(side, 5);
        assert!(x0 + side <= 40 && y0 + side <= 20);
        assert!((x0..x0 + side).contains(&38) && (y0..y0 + side).contains(&3));
        let e = enlarge(&img, (x0, y0, side), 3);
        assert_eq!((e.width, e.height, e.data.len()), (15, 15, 15 * 15 * 3));
    }
}
