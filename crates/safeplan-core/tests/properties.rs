//! Property tests of the laws the solver rests on, over seeded random inputs (one fixed seed
//! per law, so a failure reproduces; `SAFEPLAN_PROPERTY_CASES` runs more cases):
//!
//! - the Bellman operator is monotone: `T1 <= T2` elementwise gives `B(T1) <= B(T2)` at every
//!   node, for every successor scheme and the guarded nearest rule (what makes Knuth's pass and
//!   the sweeps converge to the same fixed point, and nested disturbance sets give ordered
//!   values);
//! - the planner's times are a fixed point of its operator: `B(T) = T` at every sample.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use safeplan_core::dynamics::Dynamics;
use safeplan_core::planner::{Planner, PlannerSettings, Scheme};
use safeplan_core::sets::{DisturbanceSet, Region};
use safeplan_core::world::World;

/// Random cases per law: 20 by default (a second or two in release builds).
fn cases() -> usize {
    std::env::var("SAFEPLAN_PROPERTY_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(20)
}

fn solved(scheme: Scheme, guard: Option<usize>, n: usize) -> Planner {
    let wall = Region::new_box(vec![0.4, -0.1], vec![0.6, 0.7]).unwrap();
    let world = World::new(vec![0.0, 0.0], vec![1.0, 1.0], vec![wall], 0.0).unwrap();
    let goal = Region::new_ball(vec![0.8, 0.8], 0.1).unwrap();
    let settings = PlannerSettings { scheme, nearest_candidates: guard, initial_samples: n, ..Default::default() };
    let disturbance = DisturbanceSet::Ball { radius: 0.3, directions: settings.disturbance_directions };
    let mut p = Planner::new(world, Dynamics::single_integrator(2, 1.0).unwrap(), goal, disturbance, settings, 11).unwrap();
    p.solve(n, None, &|| false).unwrap();
    p
}

/// A random value vector: the planner's times scaled, with some entries 0 or unreachable.
fn random_values(rng: &mut ChaCha8Rng, base: &[f64]) -> Vec<f64> {
    base.iter()
        .map(|&t| {
            let u: f64 = rng.random();
            if u < 0.1 {
                f64::INFINITY
            } else if u < 0.15 {
                0.0
            } else {
                let t = if t.is_finite() { t } else { 3.0 };
                t * (0.25 + 1.5 * rng.random::<f64>())
            }
        })
        .collect()
}

#[test]
fn the_bellman_operator_is_monotone_for_every_scheme() {
    let mut rng = ChaCha8Rng::seed_from_u64(2026);
    for (scheme, guard) in [(Scheme::Nearest, None), (Scheme::Nearest, Some(3)), (Scheme::Igame, None), (Scheme::Barycentric, None)] {
        let p = solved(scheme, guard, 1200);
        let graph = p.graph().unwrap();
        let base = p.sample_times();
        for i in 0..graph.len() {
            let b = graph.node_value(i, base);
            assert!(b == base[i] || (b - base[i]).abs() <= 1e-9 * (1.0 + base[i]), "{scheme:?}/{guard:?}: not a fixed point at {i}");
        }
        for case in 0..cases() {
            let low = random_values(&mut rng, base);
            // `high >= low` elementwise: raised by a random amount, some entries made unreachable.
            let high: Vec<f64> = low
                .iter()
                .map(|&t| {
                    let u: f64 = rng.random();
                    if u < 0.1 {
                        f64::INFINITY
                    } else if u < 0.5 {
                        t
                    } else {
                        t + rng.random::<f64>()
                    }
                })
                .collect();
            for i in 0..graph.len() {
                let (a, b) = (graph.node_value(i, &low), graph.node_value(i, &high));
                assert!(a <= b, "{scheme:?}/{guard:?} case {case}: B(low) = {a} > B(high) = {b} at node {i}");
            }
        }
    }
}
