//! One full value-iteration sweep on the default world (B2 of docs/design.md, "Benchmarks with ground truth") at n = 1k, 10k and
//! 100k samples, 16 inputs × 8 disturbance directions (plus the centre), for each scheme; the
//! Knuth one-pass solve of the same graph, and sweeps from `T = ∞` to convergence. Memory of the graph is printed once per size.
//!
//! `cargo bench -p safeplan-core --bench sweep`

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use safeplan_core::dynamics::Dynamics;
use safeplan_core::planner::{Knuth, Planner, PlannerSettings, Scheme, Solver, Sweeps};
use safeplan_core::sets::{DisturbanceSet, Region};
use safeplan_core::world::World;
use std::time::{Duration, Instant};

fn planner(n: usize, scheme: Scheme) -> Planner {
    let world = World::new(vec![0.0, 0.0], vec![1.0, 1.0], vec![Region::new_box(vec![0.4, -0.1], vec![0.6, 0.7]).unwrap()], 0.0).unwrap();
    let goal = Region::new_ball(vec![0.8, 0.8], 0.1).unwrap();
    let settings =
        PlannerSettings { scheme, initial_samples: n, min_inputs: 16, max_inputs: 16, disturbance_directions: 8, ..Default::default() };
    let mut p = Planner::new(
        world,
        Dynamics::single_integrator(2, 1.0).unwrap(),
        goal,
        DisturbanceSet::Ball { radius: 0.3, directions: 8 },
        settings,
        0,
    )
    .unwrap();
    let t = Instant::now();
    p.solve(n, None, &|| false).unwrap();
    eprintln!("[{}] n = {n}: solve (sampling + graph + Knuth) {:.2} s", scheme.name(), t.elapsed().as_secs_f64());
    p
}

fn sweeps(c: &mut Criterion) {
    let mut group = c.benchmark_group("sweep");
    group.sample_size(10).measurement_time(Duration::from_secs(5));
    for (scheme, sizes) in [(Scheme::Nearest, vec![1_000usize, 10_000, 100_000]), (Scheme::Igame, vec![1_000, 10_000])] {
        for n in sizes {
            let p = planner(n, scheme);
            let mut graph = p.graph().unwrap();
            eprintln!(
                "[{}] n = {n}: graph {:.1} MB ({} candidates, {} branches), samples and solution {:.1} MB",
                scheme.name(),
                graph.memory_bytes() as f64 / 1e6,
                graph.candidates.len(),
                graph.offsets.len() - 1,
                p.memory_bytes() as f64 / 1e6
            );
            let mut s = Sweeps::new(&graph, usize::MAX);
            s.t.copy_from_slice(p.sample_times());
            group.bench_with_input(BenchmarkId::new(format!("{}/jacobi", scheme.name()), n), &n, |b, _| b.iter(|| s.sweep(&graph)));
            if n <= 10_000 {
                // Sweeps from T = ∞ until nothing changes: what Knuth's one pass replaces.
                group.bench_with_input(BenchmarkId::new(format!("{}/sweeps_to_convergence", scheme.name()), n), &n, |b, _| {
                    b.iter(|| {
                        let mut s = Solver::Sweeps(Sweeps::new(&graph, usize::MAX));
                        s.work(&mut graph, Instant::now() + Duration::from_secs(3600));
                        s.sweeps()
                    })
                });
            }
            group.bench_with_input(BenchmarkId::new(format!("{}/knuth", scheme.name()), n), &n, |b, _| {
                b.iter(|| {
                    let mut k = Solver::Knuth(Box::new(Knuth::new(&graph)));
                    k.work(&mut graph, Instant::now() + Duration::from_secs(3600));
                    k
                })
            });
        }
    }
    group.finish();
}

criterion_group!(benches, sweeps);
criterion_main!(benches);
