//! The two kernels of voting one depth plane: the bilinear scatter of rays into the plane's
//! slab of votes, and the per-pixel running maximum over planes that consumes the slab.

/// A ray's position on a plane from its position (x0, y0) on plane 0:
/// (x0 a + bx, y0 a + by). `a` is NaN when the plane is degenerate for the packet's pose.
#[derive(Clone, Copy, Debug)]
pub struct Affine {
    pub a: f32,
    pub bx: f32,
    pub by: f32,
}

/// Votes the rays at `x0`, `y0` (plane-0 pixels) bilinearly into `slab` (`width x height`,
/// row-major) at their positions under `map`; rays outside the image vote nowhere.
pub fn vote_plane(
    slab: &mut [f32],
    width: usize,
    height: usize,
    x0: &[f32],
    y0: &[f32],
    map: Affine,
) {
    let (wm, hm) = ((width - 1) as f32, (height - 1) as f32);
    let Affine { a, bx, by } = map;
    for (&x, &y) in x0.iter().zip(y0) {
        let xi = x * a + bx;
        let yi = y * a + by;
        // Also false for NaN.
        if !(xi >= 0.0 && yi >= 0.0 && xi < wm && yi < hm) {
            continue;
        }
        // Truncation is the floor here (both are non-negative), without the libm call that
        // `floor` is on baseline x86-64.
        let (xf, yf) = (xi as usize, yi as usize);
        let (dx, dy) = (xi - xf as f32, yi - yf as f32);
        let base = yf * width + xf;
        // xf <= width - 2 and yf <= height - 2: the two rows are inside the slab.
        let cell = &mut slab[base..base + width + 2];
        cell[0] += (1.0 - dx) * (1.0 - dy);
        cell[1] += dx * (1.0 - dy);
        cell[width] += (1.0 - dx) * dy;
        cell[width + 1] += dx * dy;
    }
}

/// Where a pixel's vote in `slab` beats `best` (strictly, so that the lowest plane wins
/// among equal votes when planes come in order), takes it and `plane`; zeroes the slab for
/// the next plane.
pub fn take_maximum(slab: &mut [f32], best: &mut [f32], index: &mut [u16], plane: u16) {
    for ((v, b), i) in slab.iter_mut().zip(best.iter_mut()).zip(index.iter_mut()) {
        let beats = *v > *b;
        *b = if beats { *v } else { *b };
        *i = if beats { plane } else { *i };
        *v = 0.0;
    }
}
