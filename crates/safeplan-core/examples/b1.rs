//! Quick accuracy and timing check on the free-space benchmark B1.
use safeplan_core::{
    dynamics::Dynamics,
    planner::{Planner, PlannerSettings, Scheme},
    sets::{DisturbanceSet, Region},
    world::World,
};
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let scheme = Scheme::parse(args.get(1).map_or("igame", |s| s.as_str())).unwrap();
    let obstacle = args.get(2).is_some_and(|s| s == "box");
    for n in [2000usize, 8000, 32000] {
        let obstacles = if obstacle {
            vec![Region::new_box(vec![0.4, -0.1], vec![0.6, 0.7]).unwrap()]
        } else {
            vec![]
        };
        let world = World::new(vec![0.0, 0.0], vec![1.0, 1.0], obstacles, 0.0).unwrap();
        let goal = Region::new_ball(vec![0.8, 0.8], 0.1).unwrap();
        let settings = PlannerSettings {
            scheme,
            initial_samples: n,
            ..Default::default()
        };
        let mut p = Planner::new(
            world,
            Dynamics::single_integrator(2, 1.0).unwrap(),
            goal,
            DisturbanceSet::Ball {
                radius: 0.3,
                directions: 8,
            },
            settings,
            0,
        )
        .unwrap();
        let t0 = Instant::now();
        let rep = p.solve(n, None, &|| false).unwrap();
        let solve = t0.elapsed().as_secs_f64();
        let mut pts = Vec::new();
        for i in 0..40 {
            for j in 0..40 {
                let x = [0.0125 + i as f64 / 40.0, 0.0125 + j as f64 / 40.0];
                let dc = ((x[0] - 0.8f64).powi(2) + (x[1] - 0.8f64).powi(2)).sqrt();
                if dc > 0.15 && (!obstacle || x[0] < 0.38 || x[0] > 0.62 || x[1] > 0.72) {
                    pts.extend_from_slice(&x);
                }
            }
        }
        let t1 = Instant::now();
        let t = p.time_to_goal(&pts).unwrap();
        let q = t1.elapsed().as_secs_f64();
        let mut err = 0.0;
        let mut cnt = 0;
        let mut inf = 0;
        for (k, x) in pts.chunks(2).enumerate() {
            if obstacle {
                if !t[k].is_finite() {
                    inf += 1;
                }
                continue;
            }
            let truth =
                ((((x[0] - 0.8f64).powi(2) + (x[1] - 0.8f64).powi(2)).sqrt() - 0.1) / 0.7).max(0.0);
            if t[k].is_finite() {
                err += (t[k] - truth) / truth;
                cnt += 1;
            } else {
                inf += 1;
            }
        }
        let pr = p.params().unwrap();
        println!("n={n} solve={solve:.2}s query({})={q:.2}s zeta={:.4} h={:.3} eps={:.4} mean_rel_err={:.3} inf={inf} T(0.1,0.1)={:.4} graph={}MB residual={}", pts.len()/2, pr.dispersion, pr.step, pr.ball_radius, err / cnt.max(1) as f64, p.time_to_goal(&[0.1, 0.1]).unwrap()[0], rep.graph_bytes / 1_000_000, rep.residual);
    }
}
