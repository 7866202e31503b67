//! Captions in a picture's corner: lines of text (the 8x8 font of the `font8x8` crate), each
//! after an optional colour swatch, on a plain box, so a legend and the time stay readable
//! over any content.

use super::Image;
use font8x8::legacy::BASIC_LEGACY;

/// A picture's corner.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Corner {
    TopLeft,
    TopRight,
    BottomLeft,
    BottomRight,
}

/// A rectangle of pixels, `[x, x + w) x [y, y + h)`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Rect {
    pub x: i64,
    pub y: i64,
    pub w: i64,
    pub h: i64,
}

impl Rect {
    pub fn contains(&self, x: i64, y: i64) -> bool {
        x >= self.x && y >= self.y && x < self.x + self.w && y < self.y + self.h
    }
}

/// Pixels of one glyph cell and of the gaps around a caption's lines.
const GLYPH: i64 = 8;
const PAD: i64 = 2;

impl Image {
    /// Draws `text` (ASCII; other characters as blanks) with its top-left corner at (x, y);
    /// returns its width in pixels.
    pub fn draw_text(&mut self, text: &str, x: i64, y: i64, colour: &[u8]) -> i64 {
        for (k, ch) in text.chars().enumerate() {
            let glyph = BASIC_LEGACY.get(ch as usize).copied().unwrap_or([0; 8]);
            for (row, bits) in glyph.iter().enumerate() {
                for col in 0..GLYPH {
                    // Bit 0 is the glyph's leftmost pixel.
                    if bits & (1 << col) != 0 {
                        self.put(x + k as i64 * GLYPH + col, y + row as i64, colour);
                    }
                }
            }
        }
        text.chars().count() as i64 * GLYPH
    }

    /// Fills `rect` (clipped to the picture) with `colour`.
    pub fn fill(&mut self, rect: Rect, colour: &[u8]) {
        for y in rect.y..rect.y + rect.h {
            for x in rect.x..rect.x + rect.w {
                self.put(x, y, colour);
            }
        }
    }

    /// A caption in `corner`: one line per entry, its swatch (a square of that colour) then
    /// its text in `ink`, on a box of `paper`. Returns the box (to keep tests and other
    /// drawing out of it).
    pub fn caption(
        &mut self,
        corner: Corner,
        entries: &[(Option<[u8; 3]>, &str)],
        ink: [u8; 3],
        paper: [u8; 3],
    ) -> Rect {
        let swatches = entries.iter().any(|(s, _)| s.is_some());
        let indent = if swatches { GLYPH + PAD } else { 0 };
        let longest = entries
            .iter()
            .map(|(_, t)| t.chars().count() as i64)
            .max()
            .unwrap_or(0);
        let w = PAD + indent + longest * GLYPH + PAD;
        let h = PAD + entries.len() as i64 * (GLYPH + PAD);
        let (width, height) = (self.width as i64, self.height as i64);
        let (x, y) = match corner {
            Corner::TopLeft => (0, 0),
            Corner::TopRight => (width - w, 0),
            Corner::BottomLeft => (0, height - h),
            Corner::BottomRight => (width - w, height - h),
        };
        let rect = Rect { x, y, w, h };
        self.fill(rect, &self.colour(paper));
        for (i, (swatch, text)) in entries.iter().enumerate() {
            let top = y + PAD + i as i64 * (GLYPH + PAD);
            if let Some(swatch) = swatch {
                let square = Rect {
                    x: x + PAD,
                    y: top,
                    w: GLYPH,
                    h: GLYPH,
                };
                self.fill(square, &self.colour(*swatch));
            }
            self.draw_text(text, x + PAD + indent, top, &self.colour(ink));
        }
        rect
    }

    /// An RGB colour in this picture's channels (grey: its mean).
    fn colour(&self, rgb: [u8; 3]) -> Vec<u8> {
        match self.channels {
            1 => vec![((rgb[0] as u16 + rgb[1] as u16 + rgb[2] as u16) / 3) as u8],
            _ => rgb.to_vec(),
        }
    }
}

/// Event time as captions show it: `t 12.345 s`.
pub fn time_text(t_us: u64) -> String {
    format!("t {:.3} s", t_us as f64 * 1e-6)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_uses_the_8x8_font_left_bit_first() {
        let mut img = Image::new(16, 8, 1, 0);
        let w = img.draw_text("1", 0, 0, &[255]);
        assert_eq!(w, 8);
        // font8x8's '1': rows 0C 0E 0C 0C 0C 0C 3F 00.
        let row = |y: usize| -> Vec<u8> {
            img.data[y * 16..y * 16 + 8]
                .iter()
                .map(|v| (*v > 0) as u8)
                .collect()
        };
        assert_eq!(row(1), [0, 1, 1, 1, 0, 0, 0, 0]);
        assert_eq!(row(6), [1, 1, 1, 1, 1, 1, 0, 0]);
        assert_eq!(row(7), [0; 8]);
    }

    #[test]
    fn a_caption_sits_in_its_corner_with_swatches_and_text() {
        let mut img = Image::new(100, 50, 3, 255);
        let rect = img.caption(
            Corner::TopRight,
            &[(Some([0, 0, 255]), "ON"), (Some([255, 0, 0]), "OFF")],
            [0, 0, 0],
            [230, 230, 230],
        );
        // 2 + 10 + 3 * 8 + 2 wide, 2 + 2 * 10 high, at the right edge.
        assert_eq!(
            rect,
            Rect {
                x: 62,
                y: 0,
                w: 38,
                h: 22
            }
        );
        let at = |x: usize, y: usize| img.data[(y * 100 + x) * 3..(y * 100 + x) * 3 + 3].to_vec();
        assert_eq!(at(64, 2), [0, 0, 255], "the ON swatch");
        assert_eq!(at(71, 19), [255, 0, 0], "the OFF swatch");
        assert_eq!(at(62, 21), [230, 230, 230], "paper");
        assert_eq!(at(61, 0), [255, 255, 255], "outside the box");
        let ink = (rect.x..rect.x + rect.w)
            .flat_map(|x| (0..rect.h).map(move |y| (x as usize, y as usize)))
            .filter(|&(x, y)| at(x, y) == [0, 0, 0])
            .count();
        assert!(ink > 20, "{ink} text pixels");
        let mut grey = Image::new(40, 20, 1, 0);
        let r = grey.caption(
            Corner::BottomLeft,
            &[(None, "t")],
            [255, 255, 255],
            [0, 0, 0],
        );
        assert_eq!(
            r,
            Rect {
                x: 0,
                y: 8,
                w: 12,
                h: 12
            }
        );
    }
}
