//! What the agent sees: the egocentric camera's frames of an episode as one PNG strip (a grid of
//! frames in time order, left to right then top to bottom, each scaled up so a 32 × 32 image is
//! readable), and PNG images read back as an image group's values (`zoo infer --image`).

use anyhow::{Context, bail};
use infoasym_spec::ImageShape;
use std::path::Path;

/// Frames per row of a strip.
const PER_ROW: usize = 8;
/// Black pixels between frames.
const GAP: usize = 2;

/// Writes `frames` (each `shape` values 0–255, HWC; a depth channel is dropped) to `path` as a
/// PNG grid, every `every`-th frame, at most `max` of them, each pixel drawn `scale` × `scale`.
pub fn write_strip(
    path: &Path,
    frames: &[Vec<u8>],
    shape: ImageShape,
    every: usize,
    max: usize,
) -> anyhow::Result<usize> {
    let picked: Vec<&Vec<u8>> = frames.iter().step_by(every.max(1)).take(max.max(1)).collect();
    if picked.is_empty() {
        bail!("no camera frames to write (does the task file have a [camera] table?)");
    }
    let scale = (96 / shape.height.max(shape.width)).clamp(1, 8);
    let (fw, fh) = (shape.width * scale, shape.height * scale);
    let cols = picked.len().min(PER_ROW);
    let rows = picked.len().div_ceil(PER_ROW);
    let (w, h) = (cols * fw + (cols + 1) * GAP, rows * fh + (rows + 1) * GAP);
    let mut rgb = vec![0u8; w * h * 3];
    for (i, frame) in picked.iter().enumerate() {
        let (x0, y0) = (GAP + (i % PER_ROW) * (fw + GAP), GAP + (i / PER_ROW) * (fh + GAP));
        for y in 0..fh {
            for x in 0..fw {
                let src = ((y / scale) * shape.width + x / scale) * shape.channels;
                let dst = ((y0 + y) * w + x0 + x) * 3;
                rgb[dst..dst + 3].copy_from_slice(&frame[src..src + 3]);
            }
        }
    }
    let file = std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?;
    let mut encoder = png::Encoder::new(std::io::BufWriter::new(file), w as u32, h as u32);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    encoder.write_header()?.write_image_data(&rgb)?;
    Ok(picked.len())
}

/// Reads an 8-bit RGB or RGBA PNG of exactly `shape`'s height and width as the image group's
/// values (HWC, 0–255); a 4-channel shape takes its depth from the PNG's alpha (255 if none).
pub fn read_image(path: &Path, shape: ImageShape) -> anyhow::Result<Vec<f32>> {
    let file = std::fs::File::open(path).with_context(|| format!("opening {}", path.display()))?;
    let mut reader = png::Decoder::new(std::io::BufReader::new(file))
        .read_info()
        .with_context(|| format!("{}: not a PNG", path.display()))?;
    let mut buf = vec![0u8; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).with_context(|| format!("decoding {}", path.display()))?;
    if info.bit_depth != png::BitDepth::Eight {
        bail!("{}: {:?}-bit PNG; the camera's images are 8-bit", path.display(), info.bit_depth);
    }
    let src_channels = match info.color_type {
        png::ColorType::Rgb => 3,
        png::ColorType::Rgba => 4,
        other => bail!("{}: {other:?} PNG; give an RGB or RGBA image", path.display()),
    };
    if (info.height as usize, info.width as usize) != (shape.height, shape.width) {
        bail!(
            "{}: {}×{} pixels; the release's camera image is {}×{}",
            path.display(),
            info.height,
            info.width,
            shape.height,
            shape.width
        );
    }
    let mut out = Vec::with_capacity(shape.len());
    for px in buf[..info.buffer_size()].chunks_exact(src_channels) {
        out.extend(px[..3].iter().map(|&v| f32::from(v)));
        if shape.channels == 4 {
            out.push(f32::from(if src_channels == 4 { px[3] } else { 255 }));
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn a_strip_lays_frames_out_in_time_order_and_an_image_reads_back_exactly() {
        let dir = tempfile::tempdir().unwrap();
        let shape = ImageShape { height: 4, width: 4, channels: 4 };
        let frames: Vec<Vec<u8>> = (0..20u8).map(|k| vec![k * 10; shape.len()]).collect();
        let strip = dir.path().join("strip.png");
        assert_eq!(write_strip(&strip, &frames, shape, 2, 48).unwrap(), 10, "every 2nd of 20");
        let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&strip).unwrap()));
        let info = decoder.read_info().unwrap().info().clone();
        // 8 per row, 2 rows; 4 × 4 frames drawn 8× (the largest scale) with 2-pixel gaps.
        assert_eq!((info.width, info.height), (8 * 32 + 9 * 2, 2 * 32 + 3 * 2));
        assert!(write_strip(&strip, &[], shape, 1, 48).is_err(), "no frames is an error");

        let rgb: Vec<u8> = (0..4 * 4 * 3).map(|i| (i * 5) as u8).collect();
        let path = dir.path().join("frame.png");
        let mut enc = png::Encoder::new(std::io::BufWriter::new(std::fs::File::create(&path).unwrap()), 4, 4);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        enc.write_header().unwrap().write_image_data(&rgb).unwrap();
        let rgb_shape = ImageShape { channels: 3, ..shape };
        let back = read_image(&path, rgb_shape).unwrap();
        assert_eq!(back, rgb.iter().map(|&v| f32::from(v)).collect::<Vec<_>>());
        let with_depth = read_image(&path, shape).unwrap();
        assert_eq!((with_depth.len(), with_depth[3]), (64, 255.0), "no alpha: depth at full scale");
        let err = read_image(&path, ImageShape { height: 8, ..rgb_shape }).unwrap_err().to_string();
        assert!(err.contains("4×4") && err.contains("8×4"), "{err}");
    }
}
