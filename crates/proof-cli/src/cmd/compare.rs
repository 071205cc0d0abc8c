//! `proof compare REFERENCE.png IMAGE.png`: image quality, measured (issue 3, item 7).
//!
//! In: two 8-bit PNGs of the same size (RGB, RGBA or grey; alpha is dropped), typically a
//! ground truth (the llvmpipe peer's `render.py --supersample 8`) and one of our renders.
//! Out: over all pixels and channels in 8-bit levels, the mean |difference|, RMSE, PSNR and
//! largest difference, how many pixels differ by more than 1, 2, 8 and 32 levels (largest
//! over the channels) — the same numbers, with the same names, as the peer's
//! `tools/compare.py` — and the mean SSIM. As text, or as one JSON object with `--json`;
//! `--diff` writes `|difference| × 4` (largest over the channels) as a grey PNG.
//!
//! SSIM is Wang, Bovik, Sheikh & Simoncelli (2004), written here rather than taken from a
//! crate (it is fifty lines): a Gaussian window of σ = 1.5 truncated at radius 5 (11×11),
//! `K1 = 0.01`, `K2 = 0.03`, dynamic range 255, population (not sample) statistics, averaged
//! over the pixels whose window lies inside the image and then over R, G and B — the
//! definition scikit-image's `structural_similarity(..., gaussian_weights=True,
//! use_sample_covariance=False, data_range=255, channel_axis=2)` implements. Images
//! narrower than 11 pixels use the largest window that fits.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use serde::Serialize;

#[derive(clap::Args)]
pub struct Args {
    /// The reference image (ground truth).
    pub reference: PathBuf,
    /// The image to measure.
    pub image: PathBuf,
    /// Print one JSON object instead of a line of text.
    #[arg(long)]
    pub json: bool,
    /// Also write |difference| × 4 (largest over the channels) as a grey PNG.
    #[arg(long, value_name = "PNG")]
    pub diff: Option<PathBuf>,
}

/// An 8-bit RGB image, row-major.
#[derive(Clone, Debug, PartialEq)]
pub struct Rgb8 {
    pub width: u32,
    pub height: u32,
    pub data: Vec<u8>,
}

impl Rgb8 {
    pub fn read(path: &Path) -> Result<Rgb8> {
        let (width, height, data) =
            proof::frame::read_png_rgb8(path).map_err(anyhow::Error::msg)?;
        Ok(Rgb8 {
            width,
            height,
            data,
        })
    }
}

/// The measurements, named as the peer's `compare.py` names them (plus `ssim`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Metrics {
    pub mean_abs: f64,
    pub rmse: f64,
    /// `10·log10(255² / MSE)`; `None` (JSON `null`) when the images are identical.
    pub psnr_db: Option<f64>,
    pub max: u8,
    pub pixels: u64,
    pub px_over_1: u64,
    pub px_over_2: u64,
    pub px_over_8: u64,
    pub px_over_32: u64,
    pub ssim: f64,
}

pub fn run(args: Args) -> Result<()> {
    let reference = Rgb8::read(&args.reference)?;
    let image = Rgb8::read(&args.image)?;
    let diff_path = args.diff.map(super::common::output_path).transpose()?;
    let m = metrics(&reference, &image).with_context(|| {
        format!(
            "{} against {}",
            args.image.display(),
            args.reference.display()
        )
    })?;
    if let Some(path) = diff_path {
        let png = proof::frame::encode_png(
            reference.width,
            reference.height,
            &diff_rgb(&reference, &image),
        )?;
        proof::frame::write_atomically(&path, &png)
            .with_context(|| format!("{}: cannot write PNG", path.display()))?;
    }
    if args.json {
        println!("{}", serde_json::to_string(&m)?);
    } else {
        println!("{}", summary(&m));
    }
    Ok(())
}

/// The one-line text form, as `compare.py` prints it, with SSIM at the end.
pub fn summary(m: &Metrics) -> String {
    let psnr = m
        .psnr_db
        .map_or_else(|| "inf".to_string(), |p| format!("{p:.2}"));
    format!(
        "mean|d| {:.3}  rmse {:.3}  psnr {psnr} dB  max {}  px>1 {}  px>2 {}  px>8 {}  px>32 {}  (of {})  ssim {:.5}",
        m.mean_abs, m.rmse, m.max, m.px_over_1, m.px_over_2, m.px_over_8, m.px_over_32, m.pixels, m.ssim
    )
}

/// Every measurement of `image` against `reference`; an error if the sizes differ.
pub fn metrics(reference: &Rgb8, image: &Rgb8) -> Result<Metrics> {
    if (reference.width, reference.height) != (image.width, image.height) {
        bail!(
            "size mismatch: the reference is {}x{}, the image {}x{}",
            reference.width,
            reference.height,
            image.width,
            image.height
        );
    }
    let mut m = Metrics {
        mean_abs: 0.0,
        rmse: 0.0,
        psnr_db: None,
        max: 0,
        pixels: reference.data.len() as u64 / 3,
        px_over_1: 0,
        px_over_2: 0,
        px_over_8: 0,
        px_over_32: 0,
        ssim: ssim(reference, image),
    };
    let (mut sum, mut sum2) = (0u64, 0u64);
    for (a, b) in reference.data.chunks(3).zip(image.data.chunks(3)) {
        let mut worst = 0u8;
        for (x, y) in a.iter().zip(b) {
            let d = x.abs_diff(*y);
            sum += d as u64;
            sum2 += d as u64 * d as u64;
            worst = worst.max(d);
        }
        m.max = m.max.max(worst);
        m.px_over_1 += u64::from(worst > 1);
        m.px_over_2 += u64::from(worst > 2);
        m.px_over_8 += u64::from(worst > 8);
        m.px_over_32 += u64::from(worst > 32);
    }
    let values = reference.data.len().max(1) as f64;
    let mse = sum2 as f64 / values;
    m.mean_abs = sum as f64 / values;
    m.rmse = mse.sqrt();
    m.psnr_db = (mse > 0.0).then(|| 10.0 * (255.0f64 * 255.0 / mse).log10());
    Ok(m)
}

/// `|difference| × 4`, largest over the channels, as grey RGB.
pub fn diff_rgb(reference: &Rgb8, image: &Rgb8) -> Vec<u8> {
    reference
        .data
        .chunks(3)
        .zip(image.data.chunks(3))
        .flat_map(|(a, b)| {
            let d = a
                .iter()
                .zip(b)
                .map(|(x, y)| x.abs_diff(*y))
                .max()
                .unwrap_or(0);
            [d.saturating_mul(4); 3]
        })
        .collect()
}

/// Mean SSIM over the three channels (see the module doc). Both images must be the same size.
pub fn ssim(a: &Rgb8, b: &Rgb8) -> f64 {
    let (w, h) = (a.width as usize, a.height as usize);
    let radius = 5.min((w.min(h).max(1) - 1) / 2);
    let window = gaussian(radius, 1.5);
    let total: f64 = (0..3)
        .map(|c| {
            let (x, y) = (channel(a, c), channel(b, c));
            channel_ssim(&x, &y, w, h, &window)
        })
        .sum();
    total / 3.0
}

/// Normalised Gaussian weights over `-radius..=radius`.
fn gaussian(radius: usize, sigma: f64) -> Vec<f64> {
    let r = radius as f64;
    let w: Vec<f64> = (0..=2 * radius)
        .map(|k| {
            let t = k as f64 - r;
            (-t * t / (2.0 * sigma * sigma)).exp()
        })
        .collect();
    let sum: f64 = w.iter().sum();
    w.into_iter().map(|v| v / sum).collect()
}

/// Mean SSIM of one channel over the pixels whose window fits inside the image.
/// One colour channel of an image, as numbers.
fn channel(image: &Rgb8, c: usize) -> Vec<f64> {
    image
        .data
        .iter()
        .skip(c)
        .step_by(3)
        .map(|&v| v as f64)
        .collect()
}

fn channel_ssim(x: &[f64], y: &[f64], w: usize, h: usize, window: &[f64]) -> f64 {
    const C1: f64 = (0.01 * 255.0) * (0.01 * 255.0);
    const C2: f64 = (0.03 * 255.0) * (0.03 * 255.0);
    let xx: Vec<f64> = x.iter().map(|v| v * v).collect();
    let yy: Vec<f64> = y.iter().map(|v| v * v).collect();
    let xy: Vec<f64> = x.iter().zip(y).map(|(a, b)| a * b).collect();
    let [mx, my, sxx, syy, sxy] = [x, y, &xx[..], &yy[..], &xy[..]].map(|p| blur(p, w, h, window));
    let n = mx.len();
    let sum: f64 = (0..n)
        .map(|k| {
            let (vx, vy) = (sxx[k] - mx[k] * mx[k], syy[k] - my[k] * my[k]);
            let cov = sxy[k] - mx[k] * my[k];
            ((2.0 * mx[k] * my[k] + C1) * (2.0 * cov + C2))
                / ((mx[k] * mx[k] + my[k] * my[k] + C1) * (vx + vy + C2))
        })
        .sum();
    sum / n.max(1) as f64
}

/// The window-weighted mean around every pixel whose window fits: a separable filter,
/// giving `(w − 2r) × (h − 2r)` values, row-major.
fn blur(p: &[f64], w: usize, h: usize, window: &[f64]) -> Vec<f64> {
    let r = window.len() / 2;
    let (ow, oh) = (w - 2 * r, h - 2 * r);
    let mut rows = vec![0.0; ow * h];
    for y in 0..h {
        for x in 0..ow {
            rows[y * ow + x] = window
                .iter()
                .enumerate()
                .map(|(k, wk)| wk * p[y * w + x + k])
                .sum();
        }
    }
    let mut out = vec![0.0; ow * oh];
    for y in 0..oh {
        for x in 0..ow {
            out[y * ow + x] = window
                .iter()
                .enumerate()
                .map(|(k, wk)| wk * rows[(y + k) * ow + x])
                .sum();
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn image(w: u32, h: u32, f: impl Fn(u32, u32, usize) -> u8) -> Rgb8 {
        let mut data = Vec::new();
        for y in 0..h {
            for x in 0..w {
                data.extend((0..3).map(|c| f(x, y, c)));
            }
        }
        Rgb8 {
            width: w,
            height: h,
            data,
        }
    }

    #[test]
    fn identical_images() {
        let a = image(40, 30, |x, y, c| {
            ((x * 7 + y * 13) as usize * (c + 1) % 256) as u8
        });
        let m = metrics(&a, &a).unwrap();
        assert_eq!((m.mean_abs, m.rmse, m.max, m.px_over_1), (0.0, 0.0, 0, 0));
        assert_eq!(m.psnr_db, None);
        assert_eq!(m.ssim, 1.0);
        assert_eq!(m.pixels, 1200);
    }

    #[test]
    fn known_differences() {
        let a = image(10, 10, |_, _, _| 100);
        // One pixel off by 40 in one channel, one by 2 in all, the rest equal.
        let b = image(10, 10, |x, y, c| match (x, y, c) {
            (0, 0, 0) => 140,
            (1, 0, _) => 102,
            _ => 100,
        });
        let m = metrics(&a, &b).unwrap();
        assert_eq!(m.max, 40);
        assert_eq!(
            (m.px_over_1, m.px_over_2, m.px_over_8, m.px_over_32),
            (2, 1, 1, 1)
        );
        let mse = (40.0 * 40.0 + 3.0 * 4.0) / 300.0;
        assert!((m.rmse - f64::sqrt(mse)).abs() < 1e-12);
        assert!((m.mean_abs - 46.0 / 300.0).abs() < 1e-12);
        let psnr = 10.0 * (255.0f64.powi(2) / mse).log10();
        assert!((m.psnr_db.unwrap() - psnr).abs() < 1e-9);
    }

    #[test]
    fn ssim_of_flat_images_is_the_luminance_term() {
        // No variance: SSIM = (2·μx·μy + C1) / (μx² + μy² + C1).
        let (a, b) = (image(32, 32, |_, _, _| 100), image(32, 32, |_, _, _| 150));
        let c1 = (0.01f64 * 255.0).powi(2);
        let expected = (2.0 * 100.0 * 150.0 + c1) / (100.0f64.powi(2) + 150.0f64.powi(2) + c1);
        assert!((ssim(&a, &b) - expected).abs() < 1e-12);
    }

    #[test]
    fn ssim_is_symmetric_and_falls_with_noise() {
        let base = |x: u32, y: u32| {
            ((x as f64 * 0.3).sin() * 60.0 + (y as f64 * 0.2).cos() * 50.0 + 128.0) as u8
        };
        let a = image(48, 40, |x, y, _| base(x, y));
        let noise = |x: u32, y: u32, k: u32| {
            ((x.wrapping_mul(2654435761) ^ y.wrapping_mul(40503)).wrapping_mul(k) >> 28) as i32 - 8
        };
        let b1 = image(48, 40, |x, y, _| {
            (base(x, y) as i32 + noise(x, y, 7) / 4).clamp(0, 255) as u8
        });
        let b2 = image(48, 40, |x, y, _| {
            (base(x, y) as i32 + noise(x, y, 7) * 3).clamp(0, 255) as u8
        });
        let (s1, s2) = (ssim(&a, &b1), ssim(&a, &b2));
        assert!((ssim(&b1, &a) - s1).abs() < 1e-12);
        assert!(1.0 > s1 && s1 > s2 && s2 > 0.0, "{s1} {s2}");
    }

    #[test]
    fn sizes_must_match() {
        let err = metrics(&image(4, 4, |_, _, _| 0), &image(4, 5, |_, _, _| 0)).unwrap_err();
        assert!(
            err.to_string().contains("4x4") && err.to_string().contains("4x5"),
            "{err}"
        );
    }

    #[test]
    fn tiny_images_use_a_smaller_window() {
        let a = image(3, 2, |x, _, _| x as u8 * 50);
        assert_eq!(ssim(&a, &a), 1.0);
    }
}
