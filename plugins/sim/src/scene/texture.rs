//! The table's texture: smooth value noise (bilinear between random cell values), so that the
//! table gives some events when the camera moves, like a real table top, without aliasing at
//! the DAVIS346's footprint (about 1.5 mm per pixel at 0.5 m; cells are 2 cm).

use crate::rng::SimRng;
use rand::RngExt;

#[derive(Clone, Debug)]
pub struct NoiseTexture {
    /// World coordinates of cell (0, 0) and the cell size, metres.
    origin: (f64, f64),
    /// 1 / cell size (cells per metre).
    inv_cell: f64,
    width: usize,
    /// Largest cell coordinates a lookup clamps to: width - 2 and height - 2.
    max_fx: f64,
    max_fy: f64,
    values: Vec<f32>,
}

impl NoiseTexture {
    /// A texture over `[x0, x1] x [y0, y1]` with values in `1 +- amplitude`.
    pub fn new(rng: &mut SimRng, extent: [f64; 4], cell: f64, amplitude: f64) -> Self {
        let [x0, x1, y0, y1] = extent;
        let width = ((x1 - x0) / cell).ceil() as usize + 2;
        let height = ((y1 - y0) / cell).ceil() as usize + 2;
        let values = (0..width * height)
            .map(|_| (1.0 + amplitude * rng.random_range(-1.0..1.0)) as f32)
            .collect();
        NoiseTexture {
            origin: (x0, y0),
            inv_cell: 1.0 / cell,
            width,
            max_fx: (width - 2) as f64,
            max_fy: (height - 2) as f64,
            values,
        }
    }

    /// Bilinear lookup; clamps at the border.
    // Always inlined: the renderer calls it once per table pixel in its innermost loop.
    #[inline(always)]
    pub fn sample(&self, x: f64, y: f64) -> f32 {
        let fx = ((x - self.origin.0) * self.inv_cell).clamp(0.0, self.max_fx);
        let fy = ((y - self.origin.1) * self.inv_cell).clamp(0.0, self.max_fy);
        // Through i64: fx, fy are clamped to >= 0 (NaN gives 0 either way), and the signed
        // conversions are one instruction each where the unsigned ones take a dozen.
        let (jx, jy) = (fx as i64, fy as i64);
        let (tx, ty) = ((fx - jx as f64) as f32, (fy - jy as f64) as f32);
        let (ix, iy) = (jx as usize, jy as usize);
        let i = iy * self.width + ix;
        let v = &self.values;
        let top = v[i] + (v[i + 1] - v[i]) * tx;
        let bottom = v[i + self.width] + (v[i + self.width + 1] - v[i + self.width]) * tx;
        top + (bottom - top) * ty
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::stream;

    #[test]
    fn texture_stays_within_amplitude_and_is_continuous() {
        let tex = NoiseTexture::new(&mut stream(3, "tex"), [0.0, 1.0, 0.0, 1.0], 0.02, 0.2);
        let mut prev = tex.sample(0.0, 0.5);
        for i in 1..1000 {
            let v = tex.sample(i as f64 * 0.001, 0.5);
            assert!((0.8..=1.2).contains(&v), "{v}");
            // 1 mm steps on 2 cm cells: at most a tenth of the full range per step.
            assert!((v - prev).abs() <= 0.4 * 0.05 + 1e-6, "jump {prev} -> {v}");
            prev = v;
        }
        // Outside the extent it clamps instead of panicking.
        assert!(tex.sample(-5.0, 7.0).is_finite());
    }
}
