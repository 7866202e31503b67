//! One ray against the prepared scene: the convex objects (an interval cut by their face
//! planes: entering faces raise the lower bound, leaving faces lower the upper bound) and the
//! table plane z = 0 with its drop box and texture.

use crate::scene::Scene;
use nalgebra::Vector3;

/// Surface keys besides objects (object keys are id * 16 + face).
pub const SURFACE_FLOOR: u16 = u16::MAX;
pub const SURFACE_DROP_BOX: u16 = u16::MAX - 1;
const SURFACE_TABLE: u16 = 0;

/// Radiance of whatever lies outside the table (the floor far below).
const FLOOR_RADIANCE: f64 = 0.05;
const DROP_BOX_ALBEDO: f64 = 0.12;
pub(super) const AMBIENT: f64 = 0.35;

/// An object prepared for one render: world planes relative to the camera centre.
pub(super) struct PreparedObject {
    pub id: u16,
    pub albedo: f64,
    /// (normal, offset relative to the camera centre, shading factor)
    pub planes: Vec<(Vector3<f64>, f64, f64)>,
    /// Pixel bounding box [u0, u1] x [v0, v1] (inclusive).
    pub bbox: [i32; 4],
    /// Held in the hand: it rides with the camera, so its image does not move.
    pub held: bool,
}

/// An object whose bounding box spans the current row, with its column range (inclusive).
/// Kept in object order, so that equal depths resolve as before: the first object wins.
#[derive(Clone, Copy)]
pub(super) struct Span {
    index: usize,
    u0: i32,
    u1: i32,
}

pub(super) struct Hit {
    pub key: u16,
    pub object: u16,
    pub radiance: f64,
    pub depth: f64,
    /// The surface rides with the camera (a held object): no image motion.
    pub held: bool,
}

/// Per-render constants of `trace`.
pub(super) struct TraceEnv<'a> {
    pub scene: &'a Scene,
    pub objects: &'a [PreparedObject],
    pub origin: Vector3<f64>,
    pub scale: f64,
    pub table_shade: f64,
}

impl TraceEnv<'_> {
    /// The objects whose bounding box spans row `v`.
    pub fn spans_in_row(&self, v: i32, out: &mut Vec<Span>) {
        out.clear();
        out.extend(
            self.objects
                .iter()
                .enumerate()
                .filter(|(_, o)| (o.bbox[2]..=o.bbox[3]).contains(&v))
                .map(|(index, o)| Span {
                    index,
                    u0: o.bbox[0],
                    u1: o.bbox[1],
                }),
        );
    }

    /// The column range [lo, hi] that some object's bounding box covers in this row (empty
    /// when lo > hi): outside it only the table and the floor can be hit (`background`).
    pub fn covered(row: &[Span]) -> (i32, i32) {
        row.iter().fold((i32::MAX, i32::MIN), |(lo, hi), s| {
            (lo.min(s.u0), hi.max(s.u1))
        })
    }

    /// The surface a world-frame ray from the camera centre through column `u` meets first;
    /// `row` are the objects spanning the ray's row (`spans_in_row`).
    #[inline]
    pub fn trace(&self, row: &[Span], u: i32, dir: &Vector3<f64>) -> Hit {
        let mut best: Option<Hit> = None;
        for span in row.iter().filter(|s| s.u0 <= u && u <= s.u1) {
            let o = &self.objects[span.index];
            let (mut enter, mut exit, mut face) = (0.0f64, f64::INFINITY, usize::MAX);
            for (k, (normal, offset, _)) in o.planes.iter().enumerate() {
                let nb = normal.dot(dir);
                if nb.abs() < 1e-12 {
                    if *offset < 0.0 {
                        face = usize::MAX;
                        break;
                    }
                    continue;
                }
                let t = offset / nb;
                if nb < 0.0 {
                    if t > enter {
                        enter = t;
                        face = k;
                    }
                } else if t < exit {
                    exit = t;
                }
                if enter > exit {
                    face = usize::MAX;
                    break;
                }
            }
            // Depth along the optical axis: the bearing has z = 1 in the camera frame, and
            // `dir` is that bearing rotated, so the ray parameter is the depth.
            if face != usize::MAX && best.as_ref().is_none_or(|b| enter < b.depth) {
                best = Some(Hit {
                    key: o.id * 16 + face as u16,
                    object: o.id,
                    radiance: self.scale * o.albedo * o.planes[face].2,
                    depth: enter,
                    held: o.held,
                });
            }
        }
        match best {
            Some(hit) => self.table_before(hit, dir),
            None => self.background(dir),
        }
    }

    /// The table or the floor: what a ray that meets no object sees.
    #[inline(always)]
    pub fn background(&self, dir: &Vector3<f64>) -> Hit {
        let floor = Hit {
            key: SURFACE_FLOOR,
            object: 0,
            radiance: self.scale * FLOOR_RADIANCE,
            depth: f64::INFINITY,
            held: false,
        };
        self.table_before(floor, dir)
    }

    /// The table plane z = 0 if the ray goes down towards it before `hit`, else `hit`.
    #[inline(always)]
    fn table_before(&self, hit: Hit, dir: &Vector3<f64>) -> Hit {
        if dir.z < -1e-12 {
            let s = -self.origin.z / dir.z;
            if s > 0.0 && s < hit.depth {
                return self.table_hit(s, dir);
            }
        }
        hit
    }

    /// What the ray meets on the plane z = 0 at ray parameter `s`.
    #[inline(always)]
    fn table_hit(&self, s: f64, dir: &Vector3<f64>) -> Hit {
        let (x, y) = (self.origin.x + s * dir.x, self.origin.y + s * dir.y);
        let scene = self.scene;
        let table = &scene.table;
        // (scale * albedo) * shade, in this order, as the renders have always been computed.
        let (key, albedo, shade) = if scene.drop_box.contains(x, y) {
            (SURFACE_DROP_BOX, DROP_BOX_ALBEDO, self.table_shade)
        } else if table.contains(x, y) {
            let albedo = table.albedo * table.texture.sample(x, y) as f64;
            (SURFACE_TABLE, albedo, self.table_shade)
        } else {
            // Times 1.0 is exact: the floor is not shaded.
            (SURFACE_FLOOR, FLOOR_RADIANCE, 1.0)
        };
        Hit {
            key,
            object: 0,
            radiance: self.scale * albedo * shade,
            depth: s,
            held: false,
        }
    }
}
