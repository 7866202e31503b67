//! The two kernels of voting depth planes: the bilinear scatter of rays into the planes'
//! slabs of votes, and the per-pixel running maximum over planes that consumes a slab.
//! Portable versions here; on x86_64 with AVX2, `plane_x86.rs` computes the same bits eight
//! rays or pixels at a time (the unit tests hold it to these).

/// A ray's position on a plane from its position (x0, y0) on plane 0:
/// (x0 a + bx, y0 a + by). `a` is NaN when the plane is degenerate for the packet's pose.
#[derive(Clone, Copy, Debug)]
pub struct Affine {
    pub a: f32,
    pub bx: f32,
    pub by: f32,
}

/// Rays come in multiples of this (padded with NaN, which votes nowhere), the AVX2 width.
pub const RAY_LANES: usize = 8;

/// Planes voted in one pass over the rays. Within a plane, consecutive rays (neighbouring
/// pixels) often add to the same voxels, a chain of additions through memory; the planes'
/// chains are independent, so the CPU overlaps them. More planes' slabs no longer fit in L2
/// with the rays and the maxima (share of two workers, DAVIS346, 100 planes: 1 plane
/// 5.15 M ev/s, 2 planes 5.4, 4 planes 4.85, 8 planes 4.85).
pub const GROUP: usize = 2;

/// Which implementation of the kernels runs; all give the same bits.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kernels {
    Portable,
    #[cfg(target_arch = "x86_64")]
    Avx2,
}

impl Kernels {
    /// The fastest the CPU runs.
    pub fn best() -> Self {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            return Kernels::Avx2;
        }
        Kernels::Portable
    }

    /// Every implementation the CPU runs (for the tests).
    #[cfg(test)]
    pub fn available() -> Vec<Self> {
        let mut all = vec![Kernels::Portable];
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            all.push(Kernels::Avx2);
        }
        all
    }

    /// Votes the rays at `x0`, `y0` (plane-0 pixels) bilinearly into the first `maps.len()`
    /// slabs of `slabs` at their positions under each plane's map; rays outside the image
    /// vote nowhere. Each voxel adds its votes in ray order.
    pub fn vote(self, slabs: &mut Slabs, x0: &[f32], y0: &[f32], maps: &[Affine]) {
        match self {
            Kernels::Portable => vote(slabs, x0, y0, maps),
            #[cfg(target_arch = "x86_64")]
            // SAFETY: `Avx2` is only chosen (`best`, `available`) when the CPU has AVX2.
            Kernels::Avx2 => unsafe { super::plane_x86::vote(slabs, x0, y0, maps) },
        }
    }

    /// Where a pixel's vote in `slab` beats `best` (strictly, so that the lowest plane wins
    /// among equal votes when planes come in order), takes it and `plane`; zeroes the slab
    /// for the next plane. The three have the same length.
    pub fn take_maximum(self, slab: &mut [f32], best: &mut [f32], index: &mut [u16], plane: u16) {
        match self {
            Kernels::Portable => take_maximum(slab, best, index, plane),
            #[cfg(target_arch = "x86_64")]
            // SAFETY: as in `vote`.
            Kernels::Avx2 => unsafe { super::plane_x86::take_maximum(slab, best, index, plane) },
        }
    }
}

/// The votes of one ray on one plane: the index of the top-left voxel and the weights of
/// it, its right, lower and lower-right neighbours; `None` outside the image (or NaN).
/// `wm`, `hm` are width - 1 and height - 1.
#[inline]
pub fn bilinear(
    x: f32,
    y: f32,
    map: Affine,
    width: usize,
    wm: f32,
    hm: f32,
) -> Option<(usize, [f32; 4])> {
    let xi = x * map.a + map.bx;
    let yi = y * map.a + map.by;
    // Also false for NaN.
    if !(xi >= 0.0 && yi >= 0.0 && xi < wm && yi < hm) {
        return None;
    }
    // Truncation is the floor here (both are non-negative and below 2^31).
    let (xf, yf) = (xi as i32, yi as i32);
    let (dx, dy) = (xi - xf as f32, yi - yf as f32);
    let weights = [
        (1.0 - dx) * (1.0 - dy),
        dx * (1.0 - dy),
        (1.0 - dx) * dy,
        dx * dy,
    ];
    Some((yf as usize * width + xf as usize, weights))
}

/// Slabs of votes, one per plane, one after the other, each `width x height` row-major
/// (width and height at least 2).
pub struct Slabs<'a> {
    pub votes: &'a mut [f32],
    pub width: usize,
    pub height: usize,
}

impl Slabs<'_> {
    /// Adds `weights` to the voxel at `base` of slab `plane`, its right, lower and
    /// lower-right neighbours (`base` is at most width - 2 and height - 2 in its slab).
    #[inline]
    pub fn scatter(&mut self, plane: usize, base: usize, weights: [f32; 4]) {
        let (w, start) = (self.width, plane * self.width * self.height + base);
        let cell = &mut self.votes[start..start + w + 2];
        for (i, weight) in [0, 1, w, w + 1].into_iter().zip(weights) {
            let voxel = &mut cell[i];
            // One f32 at a time. The compiler would otherwise add the left and right voxels
            // as one 8-byte pair, and a pair half over the previous ray's pair (a ray one
            // pixel to the right) cannot take its value from the pending store: the load
            // waits until that store has reached the cache.
            // SAFETY: `voxel` is a valid, aligned, exclusive reference.
            unsafe { std::ptr::write_volatile(voxel, std::ptr::read_volatile(voxel) + weight) }
        }
    }
}

fn vote(slabs: &mut Slabs, x0: &[f32], y0: &[f32], maps: &[Affine]) {
    let (wm, hm) = ((slabs.width - 1) as f32, (slabs.height - 1) as f32);
    for (&x, &y) in x0.iter().zip(y0) {
        for (p, &map) in maps.iter().enumerate() {
            if let Some((base, weights)) = bilinear(x, y, map, slabs.width, wm, hm) {
                slabs.scatter(p, base, weights);
            }
        }
    }
}

pub(super) fn take_maximum(slab: &mut [f32], best: &mut [f32], index: &mut [u16], plane: u16) {
    for ((v, b), i) in slab.iter_mut().zip(best.iter_mut()).zip(index.iter_mut()) {
        if *v > *b {
            *b = *v;
            *i = plane;
        }
        *v = 0.0;
    }
}

#[cfg(test)]
#[path = "plane_tests.rs"]
mod tests;
