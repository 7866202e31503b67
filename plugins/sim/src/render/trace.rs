//! One ray against the prepared scene: the convex objects (an interval cut by their face
//! planes: entering faces raise the lower bound, leaving faces lower the upper bound) and the
//! table plane z = 0 with its drop box and texture.

use super::outline::Outline;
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
    /// Rows [v0, v1] (inclusive) the object may cover.
    pub rows: [i32; 2],
    /// Its image outline; `None` when a corner lies behind the camera (then every column).
    pub outline: Option<Outline>,
    /// Held in the hand: it rides with the camera, so its image does not move.
    pub held: bool,
}

/// An object that may cover columns [u0, u1] (inclusive) of the current row; `first` indexes
/// its planes' coefficients in `Row::along_planes`. Kept in object order, so that equal depths
/// resolve as before: the first object wins.
#[derive(Clone, Copy)]
pub(super) struct Span {
    index: usize,
    u0: i32,
    u1: i32,
    first: usize,
}

/// The rays of one image row, dir(x) = start + along * x for the bearing x of a column, and
/// the objects they may meet.
#[derive(Default)]
pub(super) struct Row {
    pub spans: Vec<Span>,
    /// Per span and plane: (n . start, n . along), so that n . dir(x) costs one multiply-add.
    along_planes: Vec<(f64, f64)>,
    start: Vector3<f64>,
    along: Vector3<f64>,
    /// The columns some span covers: outside them only the table and the floor are seen.
    lo: i32,
    hi: i32,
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

/// Where a ray meets a convex object, from (n . dir, offset) of each face plane: the entering
/// face and the ray parameter there, `None` if it misses. Entering faces raise the lower
/// bound, leaving faces lower the upper bound.
#[inline(always)]
fn entry(planes: impl Iterator<Item = (f64, f64)>) -> Option<(usize, f64)> {
    let (mut enter, mut exit, mut face) = (0.0f64, f64::INFINITY, None);
    for (k, (nb, offset)) in planes.enumerate() {
        if nb.abs() < 1e-12 {
            if offset < 0.0 {
                return None;
            }
            continue;
        }
        let t = offset / nb;
        if nb < 0.0 {
            if t > enter {
                enter = t;
                face = Some(k);
            }
        } else if t < exit {
            exit = t;
        }
        if enter > exit {
            return None;
        }
    }
    face.map(|f| (f, enter))
}

impl TraceEnv<'_> {
    /// Row `v`'s rays (`start + along * x`) and the objects whose outline reaches the row.
    pub fn row(&self, v: i32, start: Vector3<f64>, along: Vector3<f64>, row: &mut Row) {
        row.spans.clear();
        row.along_planes.clear();
        (row.start, row.along) = (start, along);
        (row.lo, row.hi) = (i32::MAX, i32::MIN);
        for (index, o) in self.objects.iter().enumerate() {
            if !(o.rows[0]..=o.rows[1]).contains(&v) {
                continue;
            }
            let columns = match &o.outline {
                Some(outline) => outline.columns(v),
                None => Some((i32::MIN, i32::MAX)),
            };
            let Some((u0, u1)) = columns else { continue };
            row.spans.push(Span {
                index,
                u0,
                u1,
                first: row.along_planes.len(),
            });
            (row.lo, row.hi) = (row.lo.min(u0), row.hi.max(u1));
            row.along_planes.extend(
                o.planes
                    .iter()
                    .map(|(n, _, _)| (n.dot(&start), n.dot(&along))),
            );
        }
    }

    /// What the ray of column `u` (bearing x) of `row` meets first.
    #[inline(always)]
    pub fn trace_in_row(&self, row: &Row, u: i32, x: f64) -> Hit {
        let dir = row.start + row.along * x;
        if u < row.lo || u > row.hi {
            return self.background(&dir);
        }
        let mut best = None;
        for span in row.spans.iter().filter(|s| s.u0 <= u && u <= s.u1) {
            let o = &self.objects[span.index];
            let coefficients = &row.along_planes[span.first..span.first + o.planes.len()];
            let planes = o.planes.iter().zip(coefficients);
            let hit = entry(planes.map(|((_, offset, _), (a, b))| (a + b * x, *offset)));
            best = self.nearer(best, o, hit);
        }
        self.finish(best, &dir)
    }

    /// What a world-frame ray `dir` from the camera centre meets first; `row` is the row of
    /// the pixel `u` it passes through (its spans cover the whole pixel).
    #[inline]
    pub fn trace(&self, row: &Row, u: i32, dir: &Vector3<f64>) -> Hit {
        let mut best = None;
        for span in row.spans.iter().filter(|s| s.u0 <= u && u <= s.u1) {
            let o = &self.objects[span.index];
            let hit = entry(o.planes.iter().map(|(n, offset, _)| (n.dot(dir), *offset)));
            best = self.nearer(best, o, hit);
        }
        self.finish(best, dir)
    }

    /// `best` or the object `o` met at (face, depth), whichever is nearer. Depth along the
    /// optical axis: the bearing has z = 1 in the camera frame, and the ray is that bearing
    /// rotated, so the ray parameter is the depth.
    #[inline(always)]
    fn nearer(
        &self,
        best: Option<Hit>,
        o: &PreparedObject,
        hit: Option<(usize, f64)>,
    ) -> Option<Hit> {
        match hit {
            Some((face, depth)) if best.as_ref().is_none_or(|b| depth < b.depth) => Some(Hit {
                key: o.id * 16 + face as u16,
                object: o.id,
                radiance: self.scale * o.albedo * o.planes[face].2,
                depth,
                held: o.held,
            }),
            _ => best,
        }
    }

    #[inline(always)]
    fn finish(&self, best: Option<Hit>, dir: &Vector3<f64>) -> Hit {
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
