//! Pictures that commands and operators write as PNG (8-bit grey or RGB): `sim render`'s
//! views and `sae`'s surfaces, with a tiny digit font for ids and captions (text, colour
//! legends) in their corners (`caption`).

mod caption;

pub use caption::{Corner, Rect, time_text};

use crate::output::{AtomicOutput, Commit};
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

/// An 8-bit image, `channels` = 1 (grey) or 3 (RGB), row-major.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    pub width: u32,
    pub height: u32,
    pub channels: u8,
    pub data: Vec<u8>,
}

impl Image {
    pub fn new(width: u32, height: u32, channels: u8, fill: u8) -> Self {
        Image {
            width,
            height,
            channels,
            data: vec![fill; (width * height * channels as u32) as usize],
        }
    }

    pub fn put(&mut self, x: i64, y: i64, colour: &[u8]) {
        if x < 0 || y < 0 || x >= self.width as i64 || y >= self.height as i64 {
            return;
        }
        let c = self.channels as usize;
        let i = (y as usize * self.width as usize + x as usize) * c;
        self.data[i..i + c].copy_from_slice(&colour[..c]);
    }

    pub fn write_png(&self, path: &Path) -> Result<(), String> {
        let mut file = BufWriter::new(AtomicOutput::create(path).map_err(|e| e.to_string())?);
        let mut encoder = png::Encoder::new(&mut file, self.width, self.height);
        encoder.set_color(if self.channels == 3 {
            png::ColorType::Rgb
        } else {
            png::ColorType::Grayscale
        });
        encoder.set_depth(png::BitDepth::Eight);
        let mut writer = encoder
            .write_header()
            .map_err(|e| format!("{}: PNG header: {e}", path.display()))?;
        writer
            .write_image_data(&self.data)
            .map_err(|e| format!("{}: PNG data: {e}", path.display()))?;
        writer
            .finish()
            .map_err(|e| format!("{}: PNG finish: {e}", path.display()))?;
        file.commit().map_err(|e| e.to_string())
    }

    /// Draws `text` (digits only) with its top-left corner at (x, y), each font pixel a
    /// `scale` x `scale` block.
    pub fn draw_digits(&mut self, text: &str, x: i64, y: i64, scale: i64, colour: &[u8]) {
        for (k, ch) in text.chars().enumerate() {
            let Some(glyph) = ch.to_digit(10).map(|d| DIGITS[d as usize]) else {
                continue;
            };
            let left = x + k as i64 * 4 * scale;
            for (row, bits) in glyph.iter().enumerate() {
                for col in 0..3 {
                    if bits & (0b100 >> col) != 0 {
                        for dy in 0..scale {
                            for dx in 0..scale {
                                self.put(
                                    left + col * scale + dx,
                                    y + row as i64 * scale + dy,
                                    colour,
                                );
                            }
                        }
                    }
                }
            }
        }
    }
}

/// 3 x 5 digit glyphs, one row per entry, bit 2 = left column.
const DIGITS: [[u8; 5]; 10] = [
    [0b111, 0b101, 0b101, 0b101, 0b111],
    [0b010, 0b110, 0b010, 0b010, 0b111],
    [0b111, 0b001, 0b111, 0b100, 0b111],
    [0b111, 0b001, 0b111, 0b001, 0b111],
    [0b101, 0b101, 0b111, 0b001, 0b001],
    [0b111, 0b100, 0b111, 0b001, 0b111],
    [0b111, 0b100, 0b111, 0b101, 0b111],
    [0b111, 0b001, 0b010, 0b010, 0b010],
    [0b111, 0b101, 0b111, 0b101, 0b111],
    [0b111, 0b101, 0b111, 0b001, 0b111],
];

/// Reads a PNG back (tests and tools).
pub fn read_png(path: &Path) -> Result<Image, String> {
    let file = File::open(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let decoder = png::Decoder::new(std::io::BufReader::new(file));
    let mut reader = decoder
        .read_info()
        .map_err(|e| format!("{}: {e}", path.display()))?;
    let size = reader
        .output_buffer_size()
        .ok_or_else(|| format!("{}: image too large", path.display()))?;
    let mut data = vec![0; size];
    let info = reader
        .next_frame(&mut data)
        .map_err(|e| format!("{}: {e}", path.display()))?;
    data.truncate(info.buffer_size());
    let channels = match info.color_type {
        png::ColorType::Rgb => 3,
        png::ColorType::Grayscale => 1,
        other => {
            return Err(format!(
                "{}: unexpected colour type {other:?}",
                path.display()
            ));
        }
    };
    Ok(Image {
        width: info.width,
        height: info.height,
        channels,
        data,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn png_round_trip_and_digits() {
        let dir = tempfile::tempdir().expect("temp dir");
        let mut img = Image::new(20, 10, 3, 255);
        img.draw_digits("1", 0, 0, 1, &[0, 0, 0]);
        // "1": 8 dark pixels in its 3 x 5 cell.
        let dark = img.data.chunks(3).filter(|p| p[0] == 0).count();
        assert_eq!(dark, 8);
        let path = dir.path().join("t.png");
        img.write_png(&path).expect("write");
        assert_eq!(read_png(&path).expect("read"), img);
    }
}
