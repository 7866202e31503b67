//! The kernels' implementations against each other, on the edge cases of the image bounds
//! and of the lengths.

use super::*;
use crate::synthetic::Rng;

const WIDTH: usize = 13;
const HEIGHT: usize = 7;

fn slabs(votes: &mut [f32]) -> Slabs<'_> {
    Slabs {
        votes,
        width: WIDTH,
        height: HEIGHT,
    }
}

#[test]
fn every_vote_kernel_gives_the_same_votes() {
    let mut rng = Rng::new(9);
    // Rays inside, on and beyond the bounds, and NaN.
    let mut x0: Vec<f32> = (0..203)
        .map(|_| (rng.uniform() * 16.0 - 2.0) as f32)
        .collect();
    let mut y0: Vec<f32> = (0..203)
        .map(|_| (rng.uniform() * 10.0 - 2.0) as f32)
        .collect();
    x0.extend([0.0, 12.0, 11.999, f32::NAN, 3.5]);
    y0.extend([0.0, 3.0, 5.999, 1.0, 6.0]);
    x0.resize(x0.len().next_multiple_of(RAY_LANES), f32::NAN);
    y0.resize(x0.len(), f32::NAN);
    let maps = [
        Affine {
            a: 1.0,
            bx: 0.0,
            by: 0.0,
        },
        Affine {
            a: 0.9,
            bx: 0.7,
            by: -0.3,
        },
        Affine {
            a: f32::NAN,
            bx: 0.0,
            by: 0.0,
        },
    ];
    let pixels = WIDTH * HEIGHT;
    let mut want = vec![0f32; maps.len() * pixels];
    Kernels::Portable.vote(&mut slabs(&mut want), &x0, &y0, &maps);
    assert!(want[..pixels].iter().sum::<f32>() > 50.0);
    assert!(want[2 * pixels..].iter().all(|v| *v == 0.0));
    for kernels in Kernels::available() {
        let mut got = vec![0f32; maps.len() * pixels];
        kernels.vote(&mut slabs(&mut got), &x0, &y0, &maps);
        let bits = |v: &[f32]| v.iter().map(|f| f.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&got), bits(&want), "{kernels:?}");
    }
}

#[test]
fn every_maximum_kernel_gives_the_same_maxima() {
    // 8 lanes do not divide 29: the tail too.
    let mut rng = Rng::new(4);
    let slab: Vec<f32> = (0..29).map(|_| rng.below(4) as f32).collect();
    let best: Vec<f32> = (0..29).map(|_| rng.below(4) as f32).collect();
    let index: Vec<u16> = (0..29).map(|i| i as u16).collect();
    let mut want = (slab.clone(), best.clone(), index.clone());
    Kernels::Portable.take_maximum(&mut want.0, &mut want.1, &mut want.2, 77);
    assert!(want.0.iter().all(|v| *v == 0.0));
    let taken = want.2.iter().filter(|i| **i == 77).count();
    assert_eq!(taken, (0..29).filter(|&i| slab[i] > best[i]).count());
    for kernels in Kernels::available() {
        let mut got = (slab.clone(), best.clone(), index.clone());
        kernels.take_maximum(&mut got.0, &mut got.1, &mut got.2, 77);
        assert_eq!(got, want, "{kernels:?}");
    }
}
