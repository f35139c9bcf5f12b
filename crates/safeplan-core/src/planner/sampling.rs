//! Incremental sampling of the free state space (Halton or uniform, both seeded and resumable)
//! and the dispersion upper bound the planner's epoch parameters rest on.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::spatial::SpatialIndex;
use crate::sets::{radical_inverse, PRIMES};

/// How states are drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum SamplerKind {
    /// A randomly shifted Halton sequence (low dispersion).
    Halton,
    /// Independent uniform draws (the paper's).
    Uniform,
}

impl SamplerKind {
    /// Parses a sampler name.
    ///
    /// # Errors
    /// An unknown name.
    pub fn parse(name: &str) -> crate::error::Result<Self> {
        match name {
            "halton" => Ok(SamplerKind::Halton),
            "uniform" => Ok(SamplerKind::Uniform),
            other => Err(crate::error::Error::invalid("sampler", format!("expected 'halton' or 'uniform', got {other:?}"))),
        }
    }
}

/// A resumable stream of candidate states in the state box.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Sampler {
    kind: SamplerKind,
    lower: Vec<f64>,
    upper: Vec<f64>,
    shift: Vec<f64>,
    index: u64,
    rng: ChaCha8Rng,
}

impl Sampler {
    /// Whether this sampler (read from a saved planner) is of `kind` over `[lower, upper]`, with
    /// a Halton shift in `[0, 1)`.
    pub fn matches(&self, kind: SamplerKind, lower: &[f64], upper: &[f64]) -> bool {
        self.kind == kind
            && self.lower == lower
            && self.upper == upper
            && self.shift.len() == lower.len()
            && self.shift.iter().all(|s| (0.0..1.0).contains(s))
    }

    /// A sampler of the box `[lower, upper]` seeded by `seed`.
    pub fn new(kind: SamplerKind, lower: Vec<f64>, upper: Vec<f64>, seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let shift = (0..lower.len()).map(|_| rng.random::<f64>()).collect();
        Sampler { kind, lower, upper, shift, index: 0, rng }
    }

    /// The next candidate state (not yet checked for collision), written into `out`.
    pub fn next_into(&mut self, out: &mut [f64]) {
        self.index += 1;
        for (i, o) in out.iter_mut().enumerate() {
            let t = match self.kind {
                SamplerKind::Halton => (radical_inverse(self.index, PRIMES[i]) + self.shift[i]).fract(),
                SamplerKind::Uniform => self.rng.random::<f64>(),
            };
            *o = self.lower[i] + t * (self.upper[i] - self.lower[i]);
        }
    }
}

/// An upper bound on the dispersion `max_{x ∈ X_free} min_{s ∈ S} |x − s|` in the index's
/// weighted metric ([`SpatialIndex::weights`]).
///
/// A probe grid of spacing `δ_i` covers the box; every free state lies within the grid's half
/// diagonal `ρ` (weighted) of a probe whose position clearance exceeds `−ρ`, so
/// `max over those probes of the nearest-sample distance + ρ` bounds the dispersion. The grid
/// has about `probes` points, spaced evenly in the weighted metric. (The position weights are 1,
/// so a position clearance above `−ρ` is what a probe within `ρ` of a free state has.)
pub fn dispersion_bound(
    index: &SpatialIndex,
    lower: &[f64],
    upper: &[f64],
    probes: usize,
    clearance: impl Fn(&[f64]) -> f64 + Sync,
) -> f64 {
    let dim = lower.len();
    let w = index.weights();
    let volume: f64 = (0..dim).map(|i| (upper[i] - lower[i]) * w[i]).product();
    let spacing = (volume / probes.max(1) as f64).powf(1.0 / dim as f64);
    let counts: Vec<usize> = (0..dim).map(|i| (((upper[i] - lower[i]) * w[i] / spacing).ceil() as usize).max(1)).collect();
    let steps: Vec<f64> = (0..dim).map(|i| (upper[i] - lower[i]) / counts[i] as f64).collect();
    let rho = 0.5 * steps.iter().zip(w).map(|(s, w)| (s * w) * (s * w)).sum::<f64>().sqrt();
    let total: usize = counts.iter().product();
    let worst = (0..total)
        .into_par_iter()
        .map(|k| {
            let mut p = vec![0.0; dim];
            let mut r = k;
            for i in 0..dim {
                p[i] = lower[i] + ((r % counts[i]) as f64 + 0.5) * steps[i];
                r /= counts[i];
            }
            if clearance(&p) > -rho {
                index.nearest(&p).1
            } else {
                0.0
            }
        })
        .reduce(|| 0.0, f64::max);
    worst + rho
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resumed_sampler_continues_the_same_stream() {
        for kind in [SamplerKind::Halton, SamplerKind::Uniform] {
            let mut a = Sampler::new(kind, vec![0.0, 0.0], vec![1.0, 2.0], 3);
            let mut first = [[0.0; 2]; 10];
            first.iter_mut().for_each(|p| a.next_into(p));
            let mut b = Sampler::new(kind, vec![0.0, 0.0], vec![1.0, 2.0], 3);
            let mut p = [0.0; 2];
            for _ in 0..5 {
                b.next_into(&mut p);
            }
            let saved = postcard::to_allocvec(&b).unwrap();
            let mut c: Sampler = postcard::from_bytes(&saved).unwrap();
            for q in &first[5..] {
                c.next_into(&mut p);
                assert_eq!(&p, q);
                assert!(p[1] >= 0.0 && p[1] < 2.0);
            }
        }
    }

    #[test]
    fn dispersion_bound_bounds_the_dispersion() {
        let mut s = Sampler::new(SamplerKind::Halton, vec![0.0, 0.0], vec![1.0, 1.0], 0);
        let mut pts = vec![0.0; 2 * 500];
        pts.chunks_mut(2).for_each(|p| s.next_into(p));
        let idx = SpatialIndex::new(&pts, 2, &[0.0, 0.0], &[None, None], &[1.0, 1.0]);
        let bound = dispersion_bound(&idx, &[0.0, 0.0], &[1.0, 1.0], 20_000, |_| 1.0);
        // A much finer probe grid estimates the true dispersion from below.
        let n = 700;
        let mut fine: f64 = 0.0;
        for i in 0..=n {
            for j in 0..=n {
                fine = fine.max(idx.nearest(&[i as f64 / n as f64, j as f64 / n as f64]).1);
            }
        }
        assert!(bound >= fine, "bound {bound} < estimate {fine}");
        assert!(bound < 1.3 * fine, "bound {bound} is loose against {fine}");
    }
}
