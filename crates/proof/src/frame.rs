//! The frame buffer (§3.1): `W×H` linear RGB in `f32`, and its PNG encoding.
//!
//! In: pixel colours from the filter stage. Out: an 8-bit PNG, written to a temporary file
//! beside the target and renamed over it, so a reader never sees half an image and a
//! failed write leaves any older file untouched.

use std::io::Write;
use std::path::{Path, PathBuf};

use glam::Vec3;
use rayon::iter::ParallelExtend;

use crate::scene::Encoding;

#[derive(Clone, Debug, PartialEq)]
pub struct FrameBuffer {
    pub width: u32,
    pub height: u32,
    /// Row-major, row 0 at the top.
    pub pixels: Vec<Vec3>,
}

impl FrameBuffer {
    pub fn new(width: u32, height: u32, fill: Vec3) -> FrameBuffer {
        FrameBuffer {
            width,
            height,
            pixels: vec![fill; width as usize * height as usize],
        }
    }

    /// [`FrameBuffer::new`], filled on all threads of the pool it runs in.
    pub fn new_parallel(width: u32, height: u32, fill: Vec3) -> FrameBuffer {
        let mut pixels = Vec::new();
        pixels.par_extend(rayon::iter::repeat_n(
            fill,
            width as usize * height as usize,
        ));
        FrameBuffer {
            width,
            height,
            pixels,
        }
    }

    #[inline]
    pub fn get(&self, x: u32, y: u32) -> Vec3 {
        self.pixels[y as usize * self.width as usize + x as usize]
    }

    /// Bit patterns of every channel: for exact comparisons (`-0.0 ≠ 0.0`, NaN = NaN).
    pub fn bits(&self) -> Vec<u32> {
        self.pixels
            .iter()
            .flat_map(|p| p.to_array().map(f32::to_bits))
            .collect()
    }

    /// FNV-1a over [`FrameBuffer::bits`], little-endian: a fingerprint of every bit of the
    /// frame, stable across Rust versions (unlike `DefaultHasher`), for checking that an
    /// optimisation or a thread count changed nothing.
    pub fn bits_hash(&self) -> u64 {
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        for b in self.bits().iter().flat_map(|w| w.to_le_bytes()) {
            h ^= b as u64;
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
        h
    }

    /// 8-bit RGB, row-major.
    pub fn to_rgb8(&self, encoding: Encoding) -> Vec<u8> {
        let channels = self.pixels.iter().flat_map(|p| p.to_array());
        // One loop per encoding, so the linear one has no branch per channel.
        match encoding {
            Encoding::Linear => channels.map(|c| encode(c, Encoding::Linear)).collect(),
            Encoding::Srgb => channels.map(|c| encode(c, Encoding::Srgb)).collect(),
        }
    }

    /// Writes a PNG atomically (temporary file, then rename).
    pub fn write_png(&self, path: &Path, encoding: Encoding) -> std::io::Result<()> {
        let data = encode_png(self.width, self.height, &self.to_rgb8(encoding))?;
        write_atomically(path, &data)
    }
}

/// One channel to 8 bits: `round(clamp(c, 0, 1)·255)`, after the sRGB curve if asked.
#[inline]
pub fn encode(c: f32, encoding: Encoding) -> u8 {
    let c = if c.is_nan() { 0.0 } else { c.clamp(0.0, 1.0) };
    let c = match encoding {
        Encoding::Linear => c,
        Encoding::Srgb => {
            if c <= 0.003_130_8 {
                12.92 * c
            } else {
                1.055 * c.powf(1.0 / 2.4) - 0.055
            }
        }
    };
    round_non_negative(c * 255.0) as u8
}

/// `x.round()` (half away from zero) for `x ≥ 0`, without the library call `round` is on
/// x86-64: `x − trunc(x)` is exact, so comparing it with one half decides as `round` does.
#[inline]
fn round_non_negative(x: f32) -> f32 {
    let t = x.trunc();
    if x - t >= 0.5 {
        t + 1.0
    } else {
        t
    }
}

/// PNG bytes of an 8-bit RGB image (no colour-space chunks: values are stored as given).
pub fn encode_png(width: u32, height: u32, rgb: &[u8]) -> std::io::Result<Vec<u8>> {
    let mut out = Vec::new();
    {
        let mut encoder = png::Encoder::new(&mut out, width, height);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        // `Fast` (fdeflate) instead of the default zlib level: writing a 512² frame fell
        // from about 150M instructions, more than the frame itself, to a fraction of it
        // (callgrind), for files about 10 % larger.
        encoder.set_compression(png::Compression::Fast);
        let mut writer = encoder.write_header().map_err(std::io::Error::other)?;
        writer
            .write_image_data(rgb)
            .map_err(std::io::Error::other)?;
        writer.finish().map_err(std::io::Error::other)?;
    }
    Ok(out)
}

/// Reads an 8-bit RGB or RGBA PNG (alpha dropped) as `(width, height, rgb)`.
pub fn read_png_rgb8(path: &Path) -> Result<(u32, u32, Vec<u8>), String> {
    let file =
        std::fs::File::open(path).map_err(|e| format!("{}: cannot open: {e}", path.display()))?;
    let mut decoder = png::Decoder::new(std::io::BufReader::new(file));
    decoder.set_transformations(png::Transformations::EXPAND | png::Transformations::STRIP_16);
    let mut reader = decoder
        .read_info()
        .map_err(|e| format!("{}: not a PNG: {e}", path.display()))?;
    let mut buf = vec![0; reader.output_buffer_size().unwrap_or(0)];
    let info = reader
        .next_frame(&mut buf)
        .map_err(|e| format!("{}: bad PNG data: {e}", path.display()))?;
    let channels = info.color_type.samples();
    let rgb = match info.color_type {
        png::ColorType::Rgb => buf[..info.buffer_size()].to_vec(),
        png::ColorType::Rgba => buf[..info.buffer_size()]
            .chunks(4)
            .flat_map(|p| [p[0], p[1], p[2]])
            .collect(),
        png::ColorType::Grayscale => buf[..info.buffer_size()]
            .iter()
            .flat_map(|&g| [g, g, g])
            .collect(),
        png::ColorType::GrayscaleAlpha => buf[..info.buffer_size()]
            .chunks(2)
            .flat_map(|p| [p[0], p[0], p[0]])
            .collect(),
        other => {
            return Err(format!(
                "{}: unsupported PNG colour type {other:?} ({channels} channels)",
                path.display()
            ))
        }
    };
    Ok((info.width, info.height, rgb))
}

/// Writes `data` to `path` whole or not at all: a temporary file in the same directory,
/// flushed to disk, then renamed over the target.
pub fn write_atomically(path: &Path, data: &[u8]) -> std::io::Result<()> {
    let tmp = temporary_sibling(path);
    let result = (|| {
        let mut file = std::fs::File::create(&tmp)?;
        file.write_all(data)?;
        file.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

fn temporary_sibling(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.tmp{}", std::process::id()))
}

/// Checks that `path` can be written (its directory exists and accepts a file), before any
/// work is done; nothing is left behind.
pub fn check_writable(path: &Path) -> std::io::Result<()> {
    if path.is_dir() {
        return Err(std::io::Error::other("is a directory"));
    }
    let tmp = temporary_sibling(path);
    std::fs::File::create(&tmp)?;
    std::fs::remove_file(&tmp)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The rounding `encode` uses is `f32::round` on every value it can meet near a tie
    /// (each half-integer of 0..=255 and its neighbours 64 steps either way) and at the ends.
    #[test]
    fn rounding_matches_round() {
        let mut values = vec![0.0f32, 1e-45, 0.25, 254.99998, 255.0];
        for k in 0..=255u32 {
            let tie = (k as f32 + 0.5).to_bits();
            values.extend((tie - 64..=tie + 64).map(f32::from_bits));
        }
        for x in values {
            assert_eq!(round_non_negative(x).to_bits(), x.round().to_bits(), "{x}");
        }
    }
}
