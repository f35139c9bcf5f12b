//! Nearest-neighbour and ball queries on a sample set (kiddo k-d trees), with periodic
//! coordinates (a unicycle's heading) handled by querying the wrapped images of the query point.

use std::num::NonZero;

use kiddo::float::distance::SquaredEuclidean;
use kiddo::immutable::float::kdtree::ImmutableKdTree;

/// Largest state dimension the index supports.
pub const MAX_DIM: usize = 6;

/// Leaves of 8 points: measured against 16 and 32 on the graph builds at 16 000 samples
/// (`profile_build`, three alternating runs), 15–20 % faster in 2-D, the same in 3-D and 4-D.
type Tree<const K: usize> = ImmutableKdTree<f64, u32, K, 8>;

enum Trees {
    D1(Tree<1>),
    D2(Tree<2>),
    D3(Tree<3>),
    D4(Tree<4>),
    D5(Tree<5>),
    D6(Tree<6>),
}

/// Runs `$body` with `$t` bound to the tree and `$q` to the query as a fixed-size array.
macro_rules! with_tree {
    ($trees:expr, $query:expr, |$t:ident, $q:ident| $body:expr) => {
        match $trees {
            Trees::D1($t) => {
                let $q: [f64; 1] = $query.try_into().expect("dim");
                $body
            }
            Trees::D2($t) => {
                let $q: [f64; 2] = $query.try_into().expect("dim");
                $body
            }
            Trees::D3($t) => {
                let $q: [f64; 3] = $query.try_into().expect("dim");
                $body
            }
            Trees::D4($t) => {
                let $q: [f64; 4] = $query.try_into().expect("dim");
                $body
            }
            Trees::D5($t) => {
                let $q: [f64; 5] = $query.try_into().expect("dim");
                $body
            }
            Trees::D6($t) => {
                let $q: [f64; 6] = $query.try_into().expect("dim");
                $body
            }
        }
    };
}

fn build<const K: usize>(points: &[f64]) -> Tree<K> {
    let rows: Vec<[f64; K]> = points.chunks_exact(K).map(|c| c.try_into().expect("row")).collect();
    Tree::<K>::new_from_slice(&rows)
}

/// A static index over `n` points of dimension `dim` (row-major), built once per epoch.
///
/// Distances are taken in a weighted metric: coordinate `c` counts `weights[c]` times (see
/// `Dynamics::metric_weights`), so that a heading or a velocity is compared with positions in
/// the units of length the robot covers while it changes them. Every distance the index takes
/// or returns is in that metric.
pub struct SpatialIndex {
    dim: usize,
    len: usize,
    weights: Vec<f64>,
    /// `(coordinate, lower, period)` of each periodic coordinate.
    periodic: Vec<(usize, f64, f64)>,
    trees: Trees,
}

impl SpatialIndex {
    /// Builds the index. `periodic[c] = Some(period)` makes coordinate `c` wrap, with points
    /// expected in `[lower[c], lower[c] + period)`; `weights` are the metric's (positive, one
    /// per coordinate).
    pub fn new(points: &[f64], dim: usize, lower: &[f64], periodic: &[Option<f64>], weights: &[f64]) -> Self {
        assert!((1..=MAX_DIM).contains(&dim), "dimension {dim} not supported");
        debug_assert_eq!(weights.len(), dim);
        let unit = weights.iter().all(|&w| w == 1.0);
        let scaled: Vec<f64>;
        let points = if unit {
            points
        } else {
            scaled = points.chunks_exact(dim).flat_map(|x| x.iter().zip(weights).map(|(v, w)| v * w)).collect();
            &scaled
        };
        let trees = match dim {
            1 => Trees::D1(build::<1>(points)),
            2 => Trees::D2(build::<2>(points)),
            3 => Trees::D3(build::<3>(points)),
            4 => Trees::D4(build::<4>(points)),
            5 => Trees::D5(build::<5>(points)),
            _ => Trees::D6(build::<6>(points)),
        };
        let periodic = periodic.iter().enumerate().filter_map(|(c, p)| p.map(|p| (c, lower[c] * weights[c], p * weights[c]))).collect();
        SpatialIndex { dim, len: points.len() / dim, weights: weights.to_vec(), periodic, trees }
    }

    /// The metric's weights, one per coordinate.
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }

    /// `q` in the index's weighted coordinates.
    fn scaled(&self, q: &[f64]) -> [f64; MAX_DIM] {
        let mut out = [0.0; MAX_DIM];
        for (o, (v, w)) in out.iter_mut().zip(q.iter().zip(&self.weights)) {
            *o = v * w;
        }
        out
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether the index is empty.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The images of `q` under the periodic shifts that can lie within `radius` of a point.
    fn images(&self, q: &[f64], radius: f64, mut f: impl FnMut(&[f64])) {
        f(q);
        if self.periodic.is_empty() {
            return;
        }
        let mut shifted = q.to_vec();
        for &(c, lo, period) in &self.periodic {
            let orig = q[c];
            if orig - lo < radius {
                shifted[c] = orig + period;
                f(&shifted);
            }
            if lo + period - orig < radius {
                shifted[c] = orig - period;
                f(&shifted);
            }
            shifted[c] = orig;
        }
    }

    /// Index of and distance to the nearest point.
    pub fn nearest(&self, q: &[f64]) -> (u32, f64) {
        debug_assert_eq!(q.len(), self.dim);
        let buf = self.scaled(q);
        let q = &buf[..self.dim];
        let (mut best, mut best_d2) = with_tree!(&self.trees, q, |t, a| {
            let nn = t.nearest_one::<SquaredEuclidean>(&a);
            (nn.item, nn.distance)
        });
        if !self.periodic.is_empty() {
            let r = best_d2.sqrt();
            let mut first = true;
            self.images(q, r, |img| {
                if std::mem::take(&mut first) {
                    return;
                }
                let (i, d2) = with_tree!(&self.trees, img, |t, a| {
                    let nn = t.nearest_one::<SquaredEuclidean>(&a);
                    (nn.item, nn.distance)
                });
                if d2 < best_d2 || (d2 == best_d2 && i < best) {
                    best = i;
                    best_d2 = d2;
                }
            });
        }
        (best, best_d2.sqrt())
    }

    /// The `k` nearest points as `(index, distance)`, nearest first (ties by index).
    pub fn nearest_k(&self, q: &[f64], k: usize, out: &mut Vec<(u32, f64)>) {
        out.clear();
        let buf = self.scaled(q);
        let q = &buf[..self.dim];
        let k = NonZero::new(k.max(1)).expect("k ≥ 1");
        let mut radius = f64::INFINITY;
        let first = q.to_vec();
        let collect = |img: &[f64], out: &mut Vec<(u32, f64)>| {
            with_tree!(&self.trees, img, |t, a| {
                for nn in t.nearest_n::<SquaredEuclidean>(&a, k) {
                    out.push((nn.item, nn.distance));
                }
            });
        };
        collect(q, out);
        if !self.periodic.is_empty() {
            radius = out.iter().map(|p| p.1).fold(0.0, f64::max).sqrt();
            let mut extra = Vec::new();
            self.images(q, radius, |img| {
                if img != first.as_slice() {
                    collect(img, &mut extra);
                }
            });
            out.extend(extra);
        }
        let _ = radius;
        out.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
        out.dedup_by_key(|p| p.0);
        out.truncate(k.get());
        out.iter_mut().for_each(|p| p.1 = p.1.sqrt());
    }

    /// Appends the indices of all points within `radius` (inclusive) of `q` to `out`, sorted.
    pub fn within(&self, q: &[f64], radius: f64, out: &mut Vec<u32>) {
        let start = out.len();
        let buf = self.scaled(q);
        let q = &buf[..self.dim];
        let r2 = radius * radius;
        self.images(q, radius, |img| {
            with_tree!(&self.trees, img, |t, a| {
                for nn in t.within_unsorted::<SquaredEuclidean>(&a, r2) {
                    out.push(nn.item);
                }
            });
        });
        out[start..].sort_unstable();
        let mut tail = out.split_off(start);
        tail.dedup();
        out.extend(tail);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lcg_points(n: usize, dim: usize) -> Vec<f64> {
        crate::test_support::uniform_numbers(n * dim, 7)
    }

    fn wrapped_dist(a: &[f64], b: &[f64], periodic: &[Option<f64>]) -> f64 {
        a.iter()
            .zip(b)
            .zip(periodic)
            .map(|((x, y), p)| {
                let mut d = (x - y).abs();
                if let Some(p) = p {
                    d = d.min(p - d);
                }
                d * d
            })
            .sum::<f64>()
            .sqrt()
    }

    #[test]
    fn queries_agree_with_brute_force_including_wrap() {
        let dim = 3;
        let pts = lcg_points(3000, dim);
        let periodic = [None, None, Some(1.0)];
        let idx = SpatialIndex::new(&pts, dim, &[0.0; 3], &periodic, &[1.0; 3][..dim]);
        let queries = lcg_points(200, dim);
        let mut got = Vec::new();
        for q in queries.chunks(dim) {
            let brute: Vec<f64> = pts.chunks(dim).map(|p| wrapped_dist(p, q, &periodic)).collect();
            let (i, d) = idx.nearest(q);
            let best = brute.iter().cloned().fold(f64::INFINITY, f64::min);
            assert!((d - best).abs() < 1e-12 && (brute[i as usize] - best).abs() < 1e-12);
            got.clear();
            idx.within(q, 0.08, &mut got);
            let want: Vec<u32> = (0..brute.len() as u32).filter(|&k| brute[k as usize] <= 0.08).collect();
            assert_eq!(got, want);
            let mut knn = Vec::new();
            idx.nearest_k(q, 5, &mut knn);
            let mut sorted = brute.clone();
            sorted.sort_by(f64::total_cmp);
            for (j, (_, d)) in knn.iter().enumerate() {
                assert!((d - sorted[j]).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn weighted_queries_agree_with_brute_force() {
        let dim = 3;
        let pts = lcg_points(2000, dim);
        let periodic = [None, None, Some(1.0)];
        let weights = [1.0, 2.0, 0.25];
        let idx = SpatialIndex::new(&pts, dim, &[0.0; 3], &periodic, &weights);
        let scale = |p: &[f64]| -> Vec<f64> { p.iter().zip(&weights).map(|(v, w)| v * w).collect() };
        let scaled_periodic = [None, None, Some(0.25)];
        for q in lcg_points(100, dim).chunks(dim) {
            let brute: Vec<f64> = pts.chunks(dim).map(|p| wrapped_dist(&scale(p), &scale(q), &scaled_periodic)).collect();
            let best = brute.iter().cloned().fold(f64::INFINITY, f64::min);
            let (i, d) = idx.nearest(q);
            assert!((d - best).abs() < 1e-12 && (brute[i as usize] - best).abs() < 1e-12);
            let mut got = Vec::new();
            idx.within(q, 0.1, &mut got);
            let want: Vec<u32> = (0..brute.len() as u32).filter(|&k| brute[k as usize] <= 0.1).collect();
            assert_eq!(got, want);
        }
    }
}
