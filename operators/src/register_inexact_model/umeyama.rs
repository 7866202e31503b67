//! Umeyama's least-squares similarity transform (IEEE TPAMI 1991), as the paper's model
//! registration states it: with Sigma = (1/n) sum (y - mu_y)(x - mu_x)^T = U D V^T,
//! S = diag(1, 1, -1) when det(U) det(V) < 0 (else I), R = U S V^T,
//! c = tr(D S) / sigma_x^2 and t = mu_y - c R mu_x minimise (1/n) sum |y - (c R x + t)|^2.

use nalgebra::{Matrix3, Vector3};

/// y = c R x + t.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Similarity {
    pub rotation: Matrix3<f64>,
    pub translation: Vector3<f64>,
    pub scale: f64,
}

impl Similarity {
    pub fn apply(&self, x: &Vector3<f64>) -> Vector3<f64> {
        self.scale * (self.rotation * x) + self.translation
    }
}

/// The similarity mapping `from` onto `to` (pairs by index). `None` when fewer than two
/// pairs, the source has no spread, or the SVD fails; `with_scale = false` gives the rigid
/// (Kabsch) solution with c = 1.
pub fn umeyama(from: &[Vector3<f64>], to: &[Vector3<f64>], with_scale: bool) -> Option<Similarity> {
    let n = from.len().min(to.len());
    if n < 2 {
        return None;
    }
    let nf = n as f64;
    let mu_x = from[..n].iter().sum::<Vector3<f64>>() / nf;
    let mu_y = to[..n].iter().sum::<Vector3<f64>>() / nf;
    let mut sigma = Matrix3::zeros();
    let mut var_x = 0.0;
    for (x, y) in from[..n].iter().zip(&to[..n]) {
        let (dx, dy) = (x - mu_x, y - mu_y);
        sigma += dy * dx.transpose();
        var_x += dx.norm_squared();
    }
    sigma /= nf;
    var_x /= nf;
    if !(var_x > 1e-18) {
        return None;
    }
    let svd = sigma.svd(true, true);
    let (u, v_t) = (svd.u?, svd.v_t?);
    let mut s = Vector3::new(1.0, 1.0, 1.0);
    if u.determinant() * v_t.determinant() < 0.0 {
        s[2] = -1.0;
    }
    let rotation = u * Matrix3::from_diagonal(&s) * v_t;
    let scale = if with_scale {
        svd.singular_values.dot(&s) / var_x
    } else {
        1.0
    };
    let translation = mu_y - scale * (rotation * mu_x);
    let result = Similarity {
        rotation,
        translation,
        scale,
    };
    (result.rotation.iter().all(|v| v.is_finite())
        && scale.is_finite()
        && translation.iter().all(|v| v.is_finite()))
    .then_some(result)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Rotation3;

    #[test]
    fn recovers_a_known_similarity() {
        let rotation = *Rotation3::from_euler_angles(0.3, -0.2, 1.1).matrix();
        let truth = Similarity {
            rotation,
            translation: Vector3::new(0.4, -1.0, 2.0),
            scale: 0.15,
        };
        let from: Vec<Vector3<f64>> = [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
            [1.0, 1.0, 1.0],
        ]
        .iter()
        .map(|p| Vector3::new(p[0], p[1], p[2]))
        .collect();
        let to: Vec<Vector3<f64>> = from.iter().map(|x| truth.apply(x)).collect();
        let est = umeyama(&from, &to, true).unwrap();
        assert!((est.scale - 0.15).abs() < 1e-12);
        assert!((est.rotation - rotation).norm() < 1e-9);
        assert!((est.translation - truth.translation).norm() < 1e-12);
        // A reflection in the data is answered by the closest rotation, never a mirror.
        let mirrored: Vec<Vector3<f64>> = to.iter().map(|y| Vector3::new(-y.x, y.y, y.z)).collect();
        let est = umeyama(&from, &mirrored, true).unwrap();
        assert!((est.rotation.determinant() - 1.0).abs() < 1e-9);
    }

    #[test]
    fn degenerate_input_is_none() {
        let p = Vector3::new(1.0, 2.0, 3.0);
        assert!(umeyama(&[p], &[p], true).is_none());
        assert!(umeyama(&[p, p, p], &[p, p, p], true).is_none());
    }
}
