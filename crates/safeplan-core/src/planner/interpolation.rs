//! Barycentric stencils on a Delaunay triangulation of 2-D samples (spade): the interpolation
//! successor rule's weights, exact for values linear in the state.

use spade::{DelaunayTriangulation, HasPosition, Point2, PositionInTriangulation, Triangulation};

/// A sample as a triangulation vertex.
#[derive(Debug, Clone, Copy)]
struct Vertex {
    position: Point2<f64>,
    index: u32,
}

impl HasPosition for Vertex {
    type Scalar = f64;
    fn position(&self) -> Point2<f64> {
        self.position
    }
}

/// The Delaunay triangulation of an epoch's samples.
pub struct Stencils {
    triangulation: DelaunayTriangulation<Vertex>,
}

impl Stencils {
    /// Triangulates 2-D points (row-major). `None` when they do not span an area.
    pub fn new(points: &[f64]) -> Option<Self> {
        let vertices: Vec<Vertex> =
            points.chunks_exact(2).enumerate().map(|(i, p)| Vertex { position: Point2::new(p[0], p[1]), index: i as u32 }).collect();
        let triangulation = DelaunayTriangulation::<Vertex>::bulk_load_stable(vertices).ok()?;
        if triangulation.num_inner_faces() == 0 {
            return None;
        }
        Some(Stencils { triangulation })
    }

    /// The stencil of `p`: up to three samples and non-negative weights summing to one, or
    /// `None` outside the samples' convex hull.
    pub fn stencil(&self, p: &[f64], out: &mut Vec<(u32, f64)>) -> bool {
        out.clear();
        let q = Point2::new(p[0], p[1]);
        match self.triangulation.locate(q) {
            PositionInTriangulation::OnVertex(v) => out.push((self.triangulation.vertex(v).data().index, 1.0)),
            PositionInTriangulation::OnEdge(e) => {
                let edge = self.triangulation.directed_edge(e);
                let (a, b) = (edge.from(), edge.to());
                let (pa, pb) = (a.position(), b.position());
                let len2 = (pb.x - pa.x).powi(2) + (pb.y - pa.y).powi(2);
                let t = (((q.x - pa.x) * (pb.x - pa.x) + (q.y - pa.y) * (pb.y - pa.y)) / len2).clamp(0.0, 1.0);
                out.push((a.data().index, 1.0 - t));
                out.push((b.data().index, t));
            }
            PositionInTriangulation::OnFace(f) => {
                let face = self.triangulation.face(f);
                let w = face.barycentric_interpolation(q);
                for (v, w) in face.vertices().iter().zip(w) {
                    out.push((v.data().index, w.clamp(0.0, 1.0)));
                }
                let s: f64 = out.iter().map(|c| c.1).sum();
                out.iter_mut().for_each(|c| c.1 /= s);
            }
            PositionInTriangulation::OutsideOfConvexHull(_) | PositionInTriangulation::NoTriangulation => return false,
        }
        out.retain(|c| c.1 > 0.0);
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stencils_reproduce_linear_functions() {
        let mut s = 3u64;
        let mut pts = Vec::new();
        for _ in 0..400 {
            for _ in 0..2 {
                s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                pts.push((s >> 11) as f64 / (1u64 << 53) as f64);
            }
        }
        let st = Stencils::new(&pts).unwrap();
        let f = |x: f64, y: f64| 0.3 + 2.0 * x - 1.5 * y;
        let mut out = Vec::new();
        for k in 0..50 {
            let p = [0.2 + 0.012 * k as f64, 0.7 - 0.01 * k as f64];
            assert!(st.stencil(&p, &mut out));
            let v: f64 = out.iter().map(|&(i, w)| w * f(pts[2 * i as usize], pts[2 * i as usize + 1])).sum();
            assert!((v - f(p[0], p[1])).abs() < 1e-12);
            assert!(out.iter().all(|c| c.1 > 0.0 && c.1 <= 1.0));
        }
        assert!(!st.stencil(&[5.0, 5.0], &mut out));
    }
}
