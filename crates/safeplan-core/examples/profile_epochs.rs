//! Grows the default world's sample set epoch by epoch (default settings: 1000 initial samples,
//! growth 1.5) up to n and prints where each epoch's time went, the graph's memory per sample,
//! and the total against the last epoch alone (for BENCHMARKS.md):
//! `cargo run --release --example profile_epochs -- 100000 [single|unicycle|double] [rebuild_growth]`
//! (default 1: every epoch builds from scratch; 2: patching between rebuilds at a growth of 2);
//! kind `b1` (the free square) also prints the mean error against the closed form.
use safeplan_core::{
    dynamics::Dynamics,
    planner::{Planner, PlannerSettings},
    sets::{DisturbanceSet, Region},
    world::World,
};

fn main() {
    let n: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(20_000);
    let kind = std::env::args().nth(2).unwrap_or_else(|| "single".into());
    let (dynamics, r) = match kind.as_str() {
        "unicycle" => (Dynamics::unicycle(1.0, 2.0).unwrap(), 0.1),
        "double" => (Dynamics::double_integrator(2, 1.0, 1.0).unwrap(), 0.1),
        _ => (Dynamics::single_integrator(2, 1.0).unwrap(), 0.3),
    };
    // "b1": the free unit square (B1), whose times have a closed form, to measure accuracy.
    let obstacles = if kind == "b1" { vec![] } else { vec![Region::new_box(vec![0.4, -0.1], vec![0.6, 0.7]).unwrap()] };
    let world = World::new(vec![0.0, 0.0], vec![1.0, 1.0], obstacles, 0.0).unwrap();
    let goal = Region::new_ball(vec![0.8, 0.8], 0.1).unwrap();
    let mut settings = PlannerSettings::default();
    if let Some(g) = std::env::args().nth(3).and_then(|s| s.parse().ok()) {
        settings.rebuild_growth = g;
    }
    let mut p = Planner::new(world, dynamics, goal, DisturbanceSet::Ball { radius: r, directions: 8 }, settings, 0).unwrap();
    let t = std::time::Instant::now();
    let report = p.solve(n, None, &|| false).unwrap();
    let total = t.elapsed().as_secs_f64();
    println!(
        "{:>7} {:>6} {:>7} {:>8} {:>8} {:>8} {:>8} {:>8} {:>8} {:>8} {:>8} {:>9}",
        "n", "kind", "params", "sample", "index", "disp", "build", "(patch)", "solve", "verify", "total", "retarget"
    );
    for s in p.epoch_stats() {
        println!(
            "{:>7} {:>6} {:>7} {:>8.3} {:>8.3} {:>8.3} {:>8.3} {:>8.3} {:>8.3} {:>8.3} {:>8.3} {:>9}",
            s.samples,
            if s.patched { "patch" } else { "build" },
            s.params_at,
            s.sampling_secs,
            s.index_secs,
            s.dispersion_secs,
            s.build_secs,
            s.patch_secs,
            s.solve_secs,
            s.verify_secs,
            s.total_secs(),
            s.retargeted_branches
        );
    }
    if kind == "b1" {
        // Mean |ΔT| against T* = (|x − c| − 0.1) / (1 − 0.3) on a 30 × 30 grid, 0.05 off the goal.
        let pts: Vec<f64> = (0..900)
            .flat_map(|i| [((i % 30) as f64 + 0.5) / 30.0, ((i / 30) as f64 + 0.5) / 30.0])
            .collect::<Vec<_>>()
            .chunks(2)
            .filter(|x| (x[0] - 0.8f64).hypot(x[1] - 0.8) - 0.1 > 0.05)
            .flatten()
            .copied()
            .collect();
        let t = p.time_to_goal(&pts).unwrap();
        let err: f64 = pts.chunks(2).zip(&t).map(|(x, t)| (t - ((x[0] - 0.8f64).hypot(x[1] - 0.8) - 0.1) / 0.7).abs()).sum::<f64>();
        println!("B1 mean |dT| {:.4} over {} points, h = {:.5}", err / t.len() as f64, t.len(), p.params().unwrap().step);
    }
    let last = p.epoch_stats().last().map_or(0.0, |s| s.total_secs());
    let rebuilds = p.epoch_stats().iter().filter(|s| !s.patched).count();
    println!(
        "{kind} n = {n}: {} epochs ({rebuilds} full builds), total {total:.2} s, last epoch {last:.2} s ({:.2}× the last), \
         graph {:.1} MB = {:.0} B/sample, residual {}",
        report.epochs,
        total / last.max(1e-9),
        report.graph_bytes as f64 / 1e6,
        report.bytes_per_sample,
        report.residual
    );
}
