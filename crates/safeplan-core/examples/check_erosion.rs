//! How much of the lookahead's basin the one-step check of queries refuses, and where
//! (for the notes of BENCHMARKS.md): `cargo run --release --example check_erosion -- 16000
//! [unicycle|double]`. Uniform random free states of the default world; for each, the
//! unchecked lookahead (`bellman_values`) and the certified time (`time_to_goal`).
use safeplan_core::{
    dynamics::Dynamics,
    planner::{BranchFate, Planner, PlannerSettings},
    sets::{DisturbanceSet, Region},
    world::World,
};

fn main() {
    let n: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(16000);
    let kind = std::env::args().nth(2).unwrap_or_else(|| "unicycle".into());
    let dynamics = match kind.as_str() {
        "double" => Dynamics::double_integrator(2, 1.0, 1.0).unwrap(),
        _ => Dynamics::unicycle(1.0, 2.0).unwrap(),
    };
    let world = World::new(vec![0.0, 0.0], vec![1.0, 1.0], vec![Region::new_box(vec![0.4, -0.1], vec![0.6, 0.7]).unwrap()], 0.0).unwrap();
    let goal = Region::new_ball(vec![0.8, 0.8], 0.1).unwrap();
    let settings = PlannerSettings { initial_samples: n, ..Default::default() };
    let mut p = Planner::new(world, dynamics, goal, DisturbanceSet::Ball { radius: 0.1, directions: 8 }, settings, 0).unwrap();
    p.solve(n, None, &|| false).unwrap();
    let dim = p.problem().state_dim();
    let (lo, hi) = (p.problem().lower.clone(), p.problem().upper.clone());
    let mut s = 12345u64;
    let mut uniform = || {
        s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut states = Vec::new();
    while states.len() < 20000 * dim {
        let x: Vec<f64> = (0..dim).map(|i| lo[i] + (hi[i] - lo[i]) * uniform()).collect();
        if p.problem().is_free(&x) && p.problem().goal.distance(&x[..2]) > 0.0 {
            states.extend(x);
        }
    }
    let looked = p.bellman_values(&states).unwrap();
    let checked = p.time_to_goal(&states).unwrap();
    let m = looked.len();
    let (mut both, mut refused, mut neither, mut odd) = (0, 0, 0, 0);
    let mut refused_clear = Vec::new();
    for i in 0..m {
        match (looked[i].is_finite(), checked[i].is_finite()) {
            (true, true) => both += 1,
            (true, false) => {
                refused += 1;
                let x = &states[i * dim..i * dim + 2];
                let edge = x[0].min(1.0 - x[0]).min(x[1]).min(1.0 - x[1]);
                refused_clear.push(p.problem().world.clearance(x).min(edge));
            }
            (false, false) => neither += 1,
            (false, true) => odd += 1,
        }
    }
    why(&p, &states, &looked, &checked);
    refused_clear.sort_by(f64::total_cmp);
    let q = |f: f64| refused_clear.get(((refused_clear.len() as f64 - 1.0) * f) as usize).copied().unwrap_or(f64::NAN);
    println!(
        "{kind} n = {n}: {m} free states; lookahead finite {:.2} %, certified {:.2} %; the check refuses {:.2} % of the lookahead's basin ({refused} states); {neither} neither, {odd} certified without a finite lookahead",
        100.0 * (both + refused) as f64 / m as f64,
        100.0 * both as f64 / m as f64,
        100.0 * refused as f64 / (both + refused).max(1) as f64,
    );
    println!(
        "distance of the refused states to the obstacle or the workspace's edge: quartiles {:.3} / {:.3} / {:.3}",
        q(0.25),
        q(0.5),
        q(0.75)
    );
}

/// For the refused states: the robust input's end states under the set's vertices and edge
/// midpoints, and which of them has no finite lookahead of its own (the check's reason).
fn why(p: &Planner, states: &[f64], looked: &[f64], checked: &[f64]) {
    let problem = p.problem();
    let dim = problem.state_dim();
    let h = p.params().unwrap().step;
    let stepper = problem.dynamics.stepper(h);
    let m = problem.dynamics.control_dim();
    let (mut vertex_fails, mut midpoint_fails, mut collide, mut outside_basin, mut examined) = (0, 0, 0, 0, 0);
    let mut reasons = std::collections::BTreeMap::new();
    for i in 0..looked.len() {
        if !looked[i].is_finite() || checked[i].is_finite() {
            continue;
        }
        examined += 1;
        let x = &states[i * dim..(i + 1) * dim];
        let u = p.control(x).unwrap();
        let mut pts = Vec::new();
        problem.disturbance.extreme_points(&x[..2], 2, &mut pts);
        let k = pts.len() / 2 - 1; // the centre is last
        let mut ds: Vec<[f64; 2]> = (0..k).map(|j| [pts[2 * j], pts[2 * j + 1]]).collect();
        for j in 0..k {
            let (a, b) = (ds[j], ds[(j + 1) % k]);
            ds.push([0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])]);
        }
        for (j, d) in ds.iter().enumerate() {
            let mut path = Vec::new();
            stepper.step(x, &u[..m], d, &mut path);
            let mut e = path[path.len() - dim..].to_vec();
            problem.wrap(&mut e);
            if !problem.is_free(&e) {
                collide += 1;
                break;
            }
            let v = p.bellman_values(&e).unwrap()[0];
            if !v.is_finite() {
                let fates = p.branch_fates(&e).unwrap();
                let nu = p.params().unwrap().inputs;
                for row in fates.chunks(fates.len() / nu) {
                    let has = |f: BranchFate| row.contains(&f);
                    let key = (has(BranchFate::Dead), has(BranchFate::CannotStop), has(BranchFate::Outside));
                    *reasons.entry(key).or_insert(0usize) += 1;
                }
                if j < k {
                    vertex_fails += 1;
                } else {
                    midpoint_fails += 1;
                }
                let samples = p.samples();
                let times = p.sample_times();
                let nearest = (0..times.len())
                    .min_by(|&a, &b| {
                        let da: f64 = (0..dim).map(|c| (samples[a * dim + c] - e[c]).powi(2)).sum();
                        let db: f64 = (0..dim).map(|c| (samples[b * dim + c] - e[c]).powi(2)).sum();
                        da.total_cmp(&db)
                    })
                    .unwrap();
                if !times[nearest].is_finite() {
                    outside_basin += 1;
                }
                break;
            }
        }
    }
    println!(
        "of {examined} refused states, the robust input's first failing end state: {vertex_fails} at a vertex, {midpoint_fails} at an edge midpoint, {collide} in collision; {outside_basin} of the failing end states have their nearest sample (Euclidean) outside the basin"
    );
    println!("the inputs at those end states, by what their branches hit (dead motion, cannot stop, successor outside the basin):");
    for ((dead, stop, outside), count) in reasons {
        println!("  dead {dead:5} cannot-stop {stop:5} outside {outside:5}: {count} inputs");
    }
}
