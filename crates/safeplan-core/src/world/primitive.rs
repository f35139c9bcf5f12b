//! Closed forms for the two commonest regions, boxes and balls: signed distance, containment and
//! the first entry of a segment at a depth. Why: these are the innermost queries of a graph
//! build (every piece of every branch asks for a clearance); parry answers them through a
//! general point projection, several times slower, and the deep entry needed a line search.
//! Other shapes keep parry's answers.

use crate::sets::Region;

/// A box or a ball in closed form (positions of up to three coordinates).
#[derive(Debug, Clone, Copy)]
pub enum Primitive {
    /// Axis-aligned box: centre and half extents.
    Box { center: [f64; 3], half: [f64; 3], dim: usize },
    /// Ball: centre and radius.
    Ball { center: [f64; 3], radius: f64, dim: usize },
}

fn padded(v: &[f64]) -> [f64; 3] {
    let mut a = [0.0; 3];
    a[..v.len()].copy_from_slice(v);
    a
}

impl Primitive {
    /// The closed form of `region`, if it is a box or a ball of 2 or 3 coordinates.
    pub fn of(region: &Region) -> Option<Self> {
        match region {
            Region::Box { lower, upper } if (2..=3).contains(&lower.len()) => {
                let c: Vec<f64> = lower.iter().zip(upper).map(|(l, u)| 0.5 * (l + u)).collect();
                let h: Vec<f64> = lower.iter().zip(upper).map(|(l, u)| 0.5 * (u - l)).collect();
                Some(Primitive::Box { center: padded(&c), half: padded(&h), dim: lower.len() })
            }
            Region::Ball { center, radius } if (2..=3).contains(&center.len()) => {
                Some(Primitive::Ball { center: padded(center), radius: *radius, dim: center.len() })
            }
            _ => None,
        }
    }

    /// Signed Euclidean distance from `p` to the boundary: negative inside (minus the depth).
    pub fn signed_distance(&self, p: &[f64]) -> f64 {
        match *self {
            Primitive::Box { center, half, dim } => {
                let (mut outside, mut inside) = (0.0, f64::NEG_INFINITY);
                for i in 0..dim {
                    let q = (p[i] - center[i]).abs() - half[i];
                    outside += q.max(0.0) * q.max(0.0);
                    inside = f64::max(inside, q);
                }
                outside.sqrt() + inside.min(0.0)
            }
            Primitive::Ball { center, radius, dim } => {
                (0..dim).map(|i| (p[i] - center[i]) * (p[i] - center[i])).sum::<f64>().sqrt() - radius
            }
        }
    }

    /// Distance from `p` to the solid (0 inside).
    pub fn distance(&self, p: &[f64]) -> f64 {
        self.signed_distance(p).max(0.0)
    }

    /// The point of the solid nearest to `p` (`p` itself inside), in `out`'s first coordinates.
    pub fn closest_point(&self, p: &[f64], out: &mut [f64; 3]) {
        match *self {
            Primitive::Box { center, half, dim } => {
                for i in 0..dim {
                    out[i] = p[i].clamp(center[i] - half[i], center[i] + half[i]);
                }
            }
            Primitive::Ball { center, radius, dim } => {
                let d = (0..dim).map(|i| (p[i] - center[i]) * (p[i] - center[i])).sum::<f64>().sqrt();
                let scale = if d > radius { radius / d } else { 1.0 };
                for i in 0..dim {
                    out[i] = center[i] + scale * (p[i] - center[i]);
                }
            }
        }
    }

    /// Whether the closed region contains `p`.
    pub fn contains(&self, p: &[f64]) -> bool {
        match *self {
            Primitive::Box { center, half, dim } => (0..dim).all(|i| (p[i] - center[i]).abs() <= half[i]),
            Primitive::Ball { .. } => self.signed_distance(p) <= 0.0,
        }
    }

    /// First fraction `s ∈ [0, 1]` of the segment `p → q` whose point is at least `depth ≥ 0`
    /// inside (signed distance ≤ −depth), or `None`. The points that deep form the box shrunk,
    /// or the ball of smaller radius: a slab test, or the smaller root of a quadratic.
    pub fn entry_at_depth(&self, p: &[f64], q: &[f64], depth: f64) -> Option<f64> {
        match *self {
            Primitive::Box { center, half, dim } => {
                let (mut t0, mut t1) = (0.0f64, 1.0f64);
                for i in 0..dim {
                    let (lo, hi) = (center[i] - half[i] + depth, center[i] + half[i] - depth);
                    if lo > hi {
                        return None;
                    }
                    let d = q[i] - p[i];
                    if d == 0.0 {
                        if p[i] < lo || p[i] > hi {
                            return None;
                        }
                        continue;
                    }
                    let (a, b) = ((lo - p[i]) / d, (hi - p[i]) / d);
                    t0 = t0.max(a.min(b));
                    t1 = t1.min(a.max(b));
                    if t0 > t1 {
                        return None;
                    }
                }
                Some(t0)
            }
            Primitive::Ball { center, radius, dim } => {
                let rho = radius - depth;
                if rho < 0.0 {
                    return None;
                }
                let (mut a, mut b, mut c) = (0.0, 0.0, -rho * rho);
                for i in 0..dim {
                    let (f, d) = (p[i] - center[i], q[i] - p[i]);
                    a += d * d;
                    b += 2.0 * f * d;
                    c += f * f;
                }
                if c <= 0.0 {
                    return Some(0.0);
                }
                let disc = b * b - 4.0 * a * c;
                if a == 0.0 || disc < 0.0 {
                    return None;
                }
                // The smaller root, in the form that does not cancel (b < 0 when it is ahead).
                let s = if b < 0.0 { 2.0 * c / (-b + disc.sqrt()) } else { return None };
                (s <= 1.0).then_some(s)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lcg(n: usize) -> Vec<f64> {
        crate::test_support::uniform_numbers(n, 11)
    }

    /// Points whose distances are known by hand: inside, beside a face, off a corner.
    #[test]
    fn signed_distances_at_known_points() {
        let b = Primitive::of(&Region::new_box(vec![0.0, 0.0], vec![2.0, 1.0]).unwrap()).unwrap();
        assert!((b.signed_distance(&[1.0, 0.5]) + 0.5).abs() < 1e-15);
        assert!((b.signed_distance(&[3.0, 0.5]) - 1.0).abs() < 1e-15);
        assert!((b.signed_distance(&[3.0, 2.0]) - 2f64.sqrt()).abs() < 1e-15);
        assert!((b.signed_distance(&[0.2, 0.9]) + 0.1).abs() < 1e-15);
        let c = Primitive::of(&Region::new_ball(vec![0.0, 0.0, 0.0], 0.5).unwrap()).unwrap();
        assert!((c.signed_distance(&[0.0, 0.0, 0.0]) + 0.5).abs() < 1e-15);
        assert!((c.signed_distance(&[0.0, 1.0, 0.0]) - 0.5).abs() < 1e-15);
        assert!(c.contains(&[0.28, 0.28, 0.28]) && !c.contains(&[0.29, 0.29, 0.29]));
    }

    /// The deep entry agrees with the first point of a fine walk along the segment whose signed
    /// distance is at most −depth.
    #[test]
    fn entry_at_depth_agrees_with_a_walk() {
        let shapes = [
            Primitive::of(&Region::new_box(vec![0.3, 0.2], vec![0.7, 0.6]).unwrap()).unwrap(),
            Primitive::of(&Region::new_ball(vec![0.5, 0.5], 0.25).unwrap()).unwrap(),
            Primitive::of(&Region::new_box(vec![0.3, 0.2, 0.1], vec![0.7, 0.6, 0.9]).unwrap()).unwrap(),
            Primitive::of(&Region::new_ball(vec![0.5, 0.5, 0.4], 0.3).unwrap()).unwrap(),
        ];
        let r = lcg(4000);
        let steps = 20_000;
        for (k, shape) in shapes.iter().enumerate() {
            let dim = if k < 2 { 2 } else { 3 };
            for t in 0..100 {
                let p: Vec<f64> = (0..dim).map(|i| r[(k * 100 + t) * 8 + i]).collect();
                let q: Vec<f64> = (0..dim).map(|i| r[(k * 100 + t) * 8 + 3 + i]).collect();
                let depth = 0.1 * r[(k * 100 + t) * 8 + 6];
                let walk = (0..=steps).map(|j| j as f64 / steps as f64).find(|&s| {
                    let x: Vec<f64> = (0..dim).map(|i| p[i] + s * (q[i] - p[i])).collect();
                    shape.signed_distance(&x) <= -depth
                });
                let got = shape.entry_at_depth(&p, &q, depth);
                match (got, walk) {
                    (Some(a), Some(b)) => assert!(a <= b && b - a <= 1.0 / steps as f64 + 1e-12, "{a} vs {b}"),
                    (None, None) => {}
                    // A segment that only just reaches the depth between two steps of the walk.
                    (Some(a), None) => {
                        let x: Vec<f64> = (0..dim).map(|i| p[i] + a * (q[i] - p[i])).collect();
                        assert!(shape.signed_distance(&x) <= -depth + 1e-9);
                    }
                    (None, Some(b)) => panic!("missed an entry at {b}"),
                }
            }
        }
    }
}
