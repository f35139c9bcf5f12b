//! Builds and solves B2 once at a given size (for profilers): `cargo run --release --example profile_build -- 4000`.
use safeplan_core::{
    dynamics::Dynamics,
    planner::{Planner, PlannerSettings},
    sets::{DisturbanceSet, Region},
    world::World,
};

fn main() {
    let n: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(4000);
    let world = World::new(vec![0.0, 0.0], vec![1.0, 1.0], vec![Region::new_box(vec![0.4, -0.1], vec![0.6, 0.7]).unwrap()], 0.0).unwrap();
    let goal = Region::new_ball(vec![0.8, 0.8], 0.1).unwrap();
    let settings = PlannerSettings { initial_samples: n, ..Default::default() };
    let mut p = Planner::new(
        world,
        Dynamics::single_integrator(2, 1.0).unwrap(),
        goal,
        DisturbanceSet::Ball { radius: 0.3, directions: 8 },
        settings,
        0,
    )
    .unwrap();
    let t = std::time::Instant::now();
    let r = p.solve(n, None, &|| false).unwrap();
    println!("n = {n}: {:.3} s, residual {}", t.elapsed().as_secs_f64(), r.residual);
}
