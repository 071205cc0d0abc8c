//! `proof render --turntable N`: N frames with the camera orbiting its target, as one
//! animated PNG (APNG) or, with `--frames-dir DIR`, as `DIR/frame_0000.png`, ….
//!
//! In: the loaded scene and the renderer. Out: the animation, written atomically (an APNG is
//! assembled in memory — compressed, so a few hundred kilobytes a frame at most — and then
//! written to a temporary file renamed over the target; each PNG of a sequence is written
//! the same way), and a progress bar with ETA on stderr when it is a terminal.
//!
//! Frame `k` turns the eye by `360°·k/N` about the axis through `target` along `up`, so
//! frame 0 *is* the scene's own camera (the same values, not a rotation by zero) and equals
//! `proof render` bit for bit. The frames are encoded exactly as `proof render` encodes its
//! one frame (`scene.image.encoding`). APNG was chosen over GIF: no palette (GIF's 256
//! colours would dither the anti-aliased edges), lossless, and the `png` crate the library
//! already uses writes it; browsers and most image viewers play it.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};
use glam::Quat;
use indicatif::{ProgressBar, ProgressStyle};
use proof::render::{Rendered, Renderer};
use proof::scene::{Camera, Projection, Scene};
use proof::stats::FrameStats;

/// The animation flags of `proof render`.
#[derive(clap::Args, Clone, Debug, Default)]
pub struct TurntableArgs {
    /// Render N frames orbiting the camera about its target around the up axis, written as
    /// an animated PNG to --output (frame 0 is the scene's own view).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=100_000))]
    pub turntable: Option<u32>,
    /// With --turntable: write DIR/frame_0000.png, frame_0001.png, … instead of one APNG.
    #[arg(long, value_name = "DIR", requires = "turntable")]
    pub frames_dir: Option<PathBuf>,
    /// With --turntable: frames per second of the animated PNG.
    #[arg(long, value_name = "FPS", default_value_t = 25,
          value_parser = clap::value_parser!(u16).range(1..))]
    pub fps: u16,
}

/// The camera turned by `angle` radians about the line through `target` along `up`
/// (right-handed: positive turns counter-clockwise seen from the tip of `up`). An angle of
/// exactly zero returns the camera unchanged, so the first frame of a turntable is the
/// scene's view to the bit.
pub fn orbit(camera: &Camera, angle: f32) -> Camera {
    let axis = camera.up.normalize_or_zero();
    if angle == 0.0 || axis == glam::Vec3::ZERO {
        return camera.clone();
    }
    let turn = Quat::from_axis_angle(axis, angle);
    Camera {
        eye: camera.target + turn * (camera.eye - camera.target),
        ..camera.clone()
    }
}

/// The camera of frame `k` of `n`.
pub fn frame_camera(camera: &Camera, k: u32, n: u32) -> Camera {
    // In f64 so that the angles of long turntables stay evenly spaced.
    let angle = std::f64::consts::TAU * f64::from(k) / f64::from(n);
    orbit(camera, angle as f32)
}

/// Renders and writes the turntable; `output` is the APNG unless `--frames-dir` is given.
pub fn run(
    args: &TurntableArgs,
    scene: &Scene,
    renderer: &Renderer,
    output: &Path,
    stats_path: Option<&Path>,
) -> Result<()> {
    let n = args
        .turntable
        .context("--turntable N is needed for an animation")?;
    if scene.camera.projection == Projection::Pixels {
        eprintln!("proof: warning: a `pixels` camera does not orbit: every frame is the same");
    }
    if let Some(dir) = &args.frames_dir {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("{}: cannot create the frames directory", dir.display()))?;
    }
    let start = Instant::now();
    let progress = progress_bar(n);
    let mut all_stats: Vec<FrameStats> = Vec::with_capacity(n as usize);
    let mut frame = |k: u32| {
        let rendered = render_frame(scene, renderer, k, n);
        all_stats.push(rendered.stats.clone());
        progress.inc(1);
        rendered
    };
    let written = match &args.frames_dir {
        Some(dir) => {
            write_sequence(dir, scene, n, &mut frame)?;
            format!("{}/frame_*.png", dir.display())
        }
        None => {
            let bytes = encode_apng(scene, n, args.fps, &mut frame)?;
            proof::frame::write_atomically(output, &bytes)
                .with_context(|| format!("{}: cannot write the APNG", output.display()))?;
            output.display().to_string()
        }
    };
    progress.finish_and_clear();
    if let Some(path) = stats_path {
        let json = serde_json::to_string_pretty(&all_stats)?;
        proof::frame::write_atomically(path, json.as_bytes())
            .with_context(|| format!("{}: cannot write statistics", path.display()))?;
    }
    summary(scene, &all_stats, start, &written);
    Ok(())
}

/// The frames as one APNG, in memory.
fn encode_apng(
    scene: &Scene,
    n: u32,
    fps: u16,
    frame: &mut impl FnMut(u32) -> Rendered,
) -> Result<Vec<u8>> {
    let mut bytes = Vec::new();
    let mut writer = apng_writer(&mut bytes, scene, n, fps)?;
    for k in 0..n {
        let rgb = frame(k).frame.to_rgb8(scene.image.encoding);
        writer
            .write_image_data(&rgb)
            .context("cannot encode an APNG frame")?;
    }
    writer.finish().context("cannot finish the APNG")?;
    Ok(bytes)
}

/// The frames as `dir/frame_0000.png`, …, each written atomically.
fn write_sequence(
    dir: &Path,
    scene: &Scene,
    n: u32,
    frame: &mut impl FnMut(u32) -> Rendered,
) -> Result<()> {
    for k in 0..n {
        let path = dir.join(format!("frame_{k:04}.png"));
        frame(k)
            .frame
            .write_png(&path, scene.image.encoding)
            .with_context(|| format!("{}: cannot write PNG", path.display()))?;
    }
    Ok(())
}

fn render_frame(scene: &Scene, renderer: &Renderer, k: u32, n: u32) -> Rendered {
    let mut frame_scene = scene.clone();
    frame_scene.camera = frame_camera(&scene.camera, k, n);
    let rendered = renderer.render(&frame_scene);
    if k == 0 {
        // Skipped geometry is the same in every frame but the view; warn once.
        crate::cmd::common::warn_skipped(&rendered.stats.geometry);
    }
    rendered
}

/// An APNG of `n` frames that play forever, each shown `1/fps` s; every frame, the first
/// included, is part of the animation (no separate default image).
fn apng_writer<'a>(
    bytes: &'a mut Vec<u8>,
    scene: &Scene,
    n: u32,
    fps: u16,
) -> Result<png::Writer<&'a mut Vec<u8>>> {
    let mut encoder = png::Encoder::new(bytes, scene.image.width, scene.image.height);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    encoder.set_animated(n, 0)?;
    encoder.set_frame_delay(1, fps)?;
    Ok(encoder.write_header()?)
}

fn progress_bar(n: u32) -> ProgressBar {
    let bar = ProgressBar::new(u64::from(n));
    bar.set_style(
        ProgressStyle::with_template(
            "proof: turntable [{bar:30}] {pos}/{len} frames, {elapsed} elapsed, ETA {eta}",
        )
        .expect("the progress template is valid")
        .progress_chars("=> "),
    );
    bar
}

fn summary(scene: &Scene, stats: &[FrameStats], start: Instant, written: &str) {
    if stats.is_empty() {
        return;
    }
    let n = stats.len() as f64;
    let mean_ms = stats.iter().map(|s| s.time_ms.total).sum::<f64>() / n;
    let mean_list = stats.iter().map(|s| s.mean_list_length).sum::<f64>() / n;
    eprintln!(
        "proof: {} frames of {}x{} in {:.1} s ({:.1} ms a frame, mean list length {:.2}) -> {}",
        stats.len(),
        scene.image.width,
        scene.image.height,
        start.elapsed().as_secs_f64(),
        mean_ms,
        mean_list,
        written
    );
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    fn camera() -> Camera {
        Camera {
            projection: Projection::Perspective { fov_y_deg: 30.0 },
            eye: Vec3::new(6.345, -13.076, 8.5873),
            target: Vec3::new(0.4575, 0.0074, 1.3914),
            up: Vec3::Z,
            near: 6.0,
            far: 23.0,
        }
    }

    #[test]
    fn frame_zero_is_the_scene_camera_exactly() {
        assert_eq!(frame_camera(&camera(), 0, 36), camera());
    }

    #[test]
    fn orbit_keeps_distance_and_height_along_up() {
        let c = camera();
        for k in 1..12 {
            let o = frame_camera(&c, k, 12);
            let (d0, d1) = (c.eye - c.target, o.eye - o.target);
            assert!((d0.length() - d1.length()).abs() < 1e-4);
            assert!((d0.z - d1.z).abs() < 1e-4, "height along up is kept");
            assert_eq!(o.target, c.target);
        }
        let half = frame_camera(&c, 1, 2);
        let d = half.eye - c.target;
        let d0 = c.eye - c.target;
        assert!((d.x + d0.x).abs() < 1e-4 && (d.y + d0.y).abs() < 1e-4);
    }
}
