//! The paper's objects as convex polyhedra: hexahedra (boxes), a heptahedron and two
//! octahedra (6 and 8 corners visible from the top). Each shape is given by its corner points
//! in the object frame (origin at the centre of the bounding box, z up); parry3d builds the
//! hull, from which the renderer takes the face planes and the grasp model casts rays.

use nalgebra::{Point3, Vector3};
use parry3d_f64::shape::ConvexPolyhedron;
use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ShapeKind {
    /// Hexahedron: a rectangular box.
    #[serde(alias = "hexahedron")]
    Box,
    /// Heptahedron: a box with one vertical edge cut off (a pentagonal prism, 7 faces).
    Heptahedron,
    /// Octahedron with 6 visible top corners: an elongated hexagonal prism (8 faces).
    #[serde(rename = "octahedron_6")]
    Octahedron6,
    /// Octahedron with 8 visible top corners: a frustum whose long sides are each folded
    /// into two planes (8 faces); from above the top rectangle and the base corners show.
    #[serde(rename = "octahedron_8")]
    Octahedron8,
}

impl ShapeKind {
    pub fn parse(name: &str) -> Result<ShapeKind, String> {
        Ok(match name {
            "box" | "hexahedron" => ShapeKind::Box,
            "heptahedron" => ShapeKind::Heptahedron,
            "octahedron_6" | "octahedron-6" => ShapeKind::Octahedron6,
            "octahedron_8" | "octahedron-8" => ShapeKind::Octahedron8,
            other => {
                return Err(format!(
                    "unknown shape '{other}' (known: box, heptahedron, octahedron_6, octahedron_8)"
                ));
            }
        })
    }

    /// Corner points of a shape whose bounding box is `size` (x, y, z edge lengths).
    pub fn corners(self, size: [f64; 3]) -> Vec<Point3<f64>> {
        let [hx, hy, hz] = size.map(|s| s / 2.0);
        let prism = |outline: &[(f64, f64)]| -> Vec<Point3<f64>> {
            outline
                .iter()
                .flat_map(|&(x, y)| [Point3::new(x, y, -hz), Point3::new(x, y, hz)])
                .collect()
        };
        match self {
            ShapeKind::Box => prism(&[(-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy)]),
            ShapeKind::Heptahedron => {
                // Cut the (+x, +y) vertical edge at 40 % of the shorter half-extent.
                let c = 0.8 * hx.min(hy);
                prism(&[(-hx, -hy), (hx, -hy), (hx, hy - c), (hx - c, hy), (-hx, hy)])
            }
            ShapeKind::Octahedron6 => {
                let c = 0.5 * hx.min(hy);
                prism(&[
                    (-hx, 0.0),
                    (-hx + c, -hy),
                    (hx - c, -hy),
                    (hx, 0.0),
                    (hx - c, hy),
                    (-hx + c, hy),
                ])
            }
            ShapeKind::Octahedron8 => {
                // Base rectangle; long sides: a vertical wall up to mid height, then a slope
                // to the top rectangle; short sides: one slope from the base edge to the top
                // edge (through x = tx at mid height, so the short face stays planar).
                let tx = 0.85 * hx;
                let (top_x, top_y) = (2.0 * tx - hx, 0.55 * hy);
                vec![
                    Point3::new(-hx, -hy, -hz),
                    Point3::new(hx, -hy, -hz),
                    Point3::new(hx, hy, -hz),
                    Point3::new(-hx, hy, -hz),
                    Point3::new(-tx, -hy, 0.0),
                    Point3::new(tx, -hy, 0.0),
                    Point3::new(tx, hy, 0.0),
                    Point3::new(-tx, hy, 0.0),
                    Point3::new(-top_x, -top_y, hz),
                    Point3::new(top_x, -top_y, hz),
                    Point3::new(top_x, top_y, hz),
                    Point3::new(-top_x, top_y, hz),
                ]
            }
        }
    }
}

/// A face plane in the object frame: points p inside satisfy `normal . p <= offset`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plane {
    pub normal: Vector3<f64>,
    pub offset: f64,
}

/// A convex object shape: parry's hull and its distinct face planes.
#[derive(Clone, Debug)]
pub struct ConvexShape {
    pub hull: ConvexPolyhedron,
    pub planes: Vec<Plane>,
}

impl ConvexShape {
    pub fn new(kind: ShapeKind, size: [f64; 3]) -> Result<Self, String> {
        if size
            .iter()
            .any(|s| !(s.is_finite() && *s > 0.005 && *s < 1.0))
        {
            return Err(format!(
                "object size {size:?} m: each edge must be within 0.005..1 m"
            ));
        }
        let corners = kind.corners(size);
        let hull = ConvexPolyhedron::from_convex_hull(&corners)
            .ok_or_else(|| format!("shape {kind:?} of size {size:?}: degenerate hull"))?;
        Ok(ConvexShape {
            planes: distinct_planes(&hull),
            hull,
        })
    }

    /// Corner points of the hull (object frame).
    pub fn points(&self) -> &[Point3<f64>] {
        self.hull.points()
    }

    /// Radius of the bounding sphere about the origin.
    pub fn radius(&self) -> f64 {
        self.points()
            .iter()
            .map(|p| p.coords.norm())
            .fold(0.0, f64::max)
    }
}

/// The hull's face planes, merging the coplanar triangles a hull may be built from.
fn distinct_planes(hull: &ConvexPolyhedron) -> Vec<Plane> {
    let points = hull.points();
    let adjacency = hull.vertices_adj_to_face();
    let mut planes: Vec<Plane> = Vec::new();
    for face in hull.faces() {
        let normal = face.normal.into_inner();
        let first = adjacency[face.first_vertex_or_edge as usize] as usize;
        let offset = normal.dot(&points[first].coords);
        let duplicate = planes
            .iter()
            .any(|p| p.normal.dot(&normal) > 1.0 - 1e-9 && (p.offset - offset).abs() < 1e-9);
        if !duplicate {
            planes.push(Plane { normal, offset });
        }
    }
    planes
}

#[cfg(test)]
mod tests {
    use super::*;

    fn faces(kind: ShapeKind) -> usize {
        ConvexShape::new(kind, [0.15, 0.10, 0.10])
            .expect("valid shape")
            .planes
            .len()
    }

    #[test]
    fn face_counts_match_the_paper_names() {
        assert_eq!(faces(ShapeKind::Box), 6);
        assert_eq!(faces(ShapeKind::Heptahedron), 7);
        assert_eq!(faces(ShapeKind::Octahedron6), 8);
        assert_eq!(faces(ShapeKind::Octahedron8), 8);
    }

    #[test]
    fn every_corner_is_inside_every_plane() {
        for kind in [
            ShapeKind::Box,
            ShapeKind::Heptahedron,
            ShapeKind::Octahedron6,
            ShapeKind::Octahedron8,
        ] {
            let shape = ConvexShape::new(kind, [0.15, 0.10, 0.12]).expect("valid");
            for p in shape.points() {
                for plane in &shape.planes {
                    assert!(plane.normal.dot(&p.coords) <= plane.offset + 1e-9);
                }
            }
        }
    }

    #[test]
    fn bad_sizes_and_names_are_errors() {
        assert!(ConvexShape::new(ShapeKind::Box, [0.1, -0.1, 0.1]).is_err());
        assert!(ConvexShape::new(ShapeKind::Box, [0.1, 0.1, f64::NAN]).is_err());
        let err = ShapeKind::parse("sphere").unwrap_err();
        assert!(
            err.contains("sphere") && err.contains("octahedron_6"),
            "{err}"
        );
    }
}
