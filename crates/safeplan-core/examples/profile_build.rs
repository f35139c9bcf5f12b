//! Builds and solves the default world once (for profilers and the memory figures of
//! BENCHMARKS.md):
//! `cargo run --release --example profile_build -- 16000 [single|unicycle|double] [cell_radius]
//! [steering|no-steering]`.
use safeplan_core::{
    dynamics::Dynamics,
    planner::{Planner, PlannerSettings},
    sets::{DisturbanceSet, Region},
    world::World,
};

fn main() {
    let n: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(4000);
    let kind = std::env::args().nth(2).unwrap_or_else(|| "single".into());
    let (dynamics, r) = match kind.as_str() {
        "unicycle" => (Dynamics::unicycle(1.0, 2.0).unwrap(), 0.1),
        "double" => (Dynamics::double_integrator(2, 1.0, 1.0).unwrap(), 0.1),
        _ => (Dynamics::single_integrator(2, 1.0).unwrap(), 0.3),
    };
    let world = World::new(vec![0.0, 0.0], vec![1.0, 1.0], vec![Region::new_box(vec![0.4, -0.1], vec![0.6, 0.7]).unwrap()], 0.0).unwrap();
    let goal = Region::new_ball(vec![0.8, 0.8], 0.1).unwrap();
    // A third argument sets the cell probes' radius (default: the dimension's).
    let cell_radius = std::env::args().nth(3).and_then(|s| s.parse().ok());
    // A fourth argument turns the steering margins on or off (default: the dynamics').
    let steering = match std::env::args().nth(4).as_deref() {
        Some("steering") => Some(true),
        Some("no-steering") => Some(false),
        _ => None,
    };
    let settings = PlannerSettings { initial_samples: n, cell_radius, steering, ..Default::default() };
    let mut p = Planner::new(world, dynamics, goal, DisturbanceSet::Ball { radius: r, directions: 8 }, settings, 0).unwrap();
    let t = std::time::Instant::now();
    let report = p.solve(n, None, &|| false).unwrap();
    let finite = p.sample_times().iter().filter(|v| v.is_finite()).count();
    println!(
        "{kind} n = {n}: {:.2} s, graph {:.1} MB, residual {}, {:.1} % of samples in the capture basin",
        t.elapsed().as_secs_f64(),
        report.graph_bytes as f64 / 1e6,
        report.residual,
        100.0 * finite as f64 / n as f64
    );
    for e in p.epoch_stats() {
        println!(
            "  epoch of {}: index {:.2} s, dispersion {:.2} s, build {:.2} s, solve {:.2} s, verify {:.2} s",
            e.samples, e.index_secs, e.dispersion_secs, e.build_secs, e.solve_secs, e.verify_secs
        );
    }
}
