//! Planner integration tests: exact solvers agree, seeds reproduce whatever the thread count,
//! solving resumes, saved planners restore, state-dependent disturbance sets work, and B1
//! accuracy against its closed form.

use safeplan_core::dynamics::Dynamics;
use safeplan_core::planner::{Knuth, Planner, PlannerSettings, Scheme, Solver, Sweeps};
use safeplan_core::sets::{ControlSet, DisturbanceSet, GridBoxField, Region};
use safeplan_core::world::World;
use std::time::{Duration, Instant};

fn b2_world() -> World {
    World::new(vec![0.0, 0.0], vec![1.0, 1.0], vec![Region::new_box(vec![0.4, -0.1], vec![0.6, 0.7]).unwrap()], 0.0).unwrap()
}

fn goal() -> Region {
    Region::new_ball(vec![0.8, 0.8], 0.1).unwrap()
}

fn planner(world: World, scheme: Scheme, settings: PlannerSettings, seed: u64) -> Planner {
    let settings = PlannerSettings { scheme, ..settings };
    Planner::new(
        world,
        Dynamics::single_integrator(2, 1.0).unwrap(),
        goal(),
        DisturbanceSet::Ball { radius: 0.3, directions: 8 },
        settings,
        seed,
    )
    .unwrap()
}

fn grid_points(k: usize) -> Vec<f64> {
    (0..k * k).flat_map(|i| [((i % k) as f64 + 0.5) / k as f64, ((i / k) as f64 + 0.5) / k as f64]).collect()
}

fn far() -> Option<Instant> {
    Some(Instant::now() + Duration::from_secs(3600))
}

#[test]
fn knuth_and_sweeps_reach_the_same_fixed_point() {
    for scheme in [Scheme::Igame, Scheme::Nearest] {
        let mut p = planner(b2_world(), scheme, PlannerSettings { initial_samples: 3000, ..Default::default() }, 1);
        p.solve(3000, None, &|| false).unwrap();
        let graph = p.graph().unwrap();
        let mut knuth = Solver::Knuth(Box::new(Knuth::new(&graph)));
        assert!(knuth.work(&graph, far().unwrap()));
        let mut sweeps = Solver::Sweeps(Sweeps::new(&graph, 100_000));
        assert!(sweeps.work(&graph, far().unwrap()));
        let (a, b) = (knuth.values(), sweeps.values());
        let finite = a.iter().filter(|v| v.is_finite()).count();
        assert!(finite > 2500, "{scheme:?}: only {finite} finite values");
        for i in 0..a.len() {
            assert!(a[i] == b[i] || (a[i] - b[i]).abs() < 1e-9, "{scheme:?} node {i}: knuth {} sweeps {}", a[i], b[i]);
        }
        // The planner's own solution is the same fixed point, with zero residual.
        assert_eq!(a, p.sample_times());
        assert_eq!(safeplan_core::planner::residual(&graph, a), 0.0);
        assert!(sweeps.sweeps() > 5);
    }
}

#[test]
fn same_seed_same_values_whatever_the_thread_count() {
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let mut p = planner(b2_world(), Scheme::Nearest, PlannerSettings::default(), 7);
            p.solve(2500, None, &|| false).unwrap();
            (p.sample_times().to_vec(), p.time_to_goal(&grid_points(20)).unwrap())
        })
    };
    let one = run(1);
    let two = run(2);
    assert_eq!(one.0, two.0);
    assert_eq!(one.1, two.1);
    let mut other = planner(b2_world(), Scheme::Nearest, PlannerSettings::default(), 8);
    other.solve(2500, None, &|| false).unwrap();
    assert_ne!(other.sample_times(), one.0.as_slice());
}

#[test]
fn two_half_solves_equal_one_full_solve() {
    for scheme in [Scheme::Igame, Scheme::Nearest] {
        let mut once = planner(b2_world(), scheme, PlannerSettings::default(), 3);
        once.solve(4000, None, &|| false).unwrap();
        let mut twice = planner(b2_world(), scheme, PlannerSettings::default(), 3);
        twice.solve(2000, None, &|| false).unwrap();
        twice.solve(4000, None, &|| false).unwrap();
        assert_eq!(once.samples(), twice.samples());
        assert_eq!(once.sample_times(), twice.sample_times());
        let pts = grid_points(15);
        assert_eq!(once.time_to_goal(&pts).unwrap(), twice.time_to_goal(&pts).unwrap());
    }
}

#[test]
fn interrupted_work_resumes_to_the_same_answer() {
    let mut whole = planner(b2_world(), Scheme::Nearest, PlannerSettings::default(), 4);
    whole.solve(6000, None, &|| false).unwrap();
    let mut pieces = planner(b2_world(), Scheme::Nearest, PlannerSettings::default(), 4);
    let mut calls = 0;
    loop {
        calls += 1;
        let r = pieces.solve(6000, Some(Instant::now() + Duration::from_millis(5)), &|| false).unwrap();
        if r.status != safeplan_core::planner::Status::TimeLimit {
            break;
        }
    }
    assert!(calls > 3, "the work should have needed several slices, took {calls}");
    assert_eq!(whole.sample_times(), pieces.sample_times());
}

#[test]
fn saved_planners_restore_exactly() {
    let mut p = planner(b2_world(), Scheme::Nearest, PlannerSettings::default(), 5);
    p.solve(2000, None, &|| false).unwrap();
    let q = Planner::from_bytes(&p.to_bytes()).unwrap();
    let pts = grid_points(12);
    assert_eq!(p.time_to_goal(&pts).unwrap(), q.time_to_goal(&pts).unwrap());
    assert_eq!(p.control(&pts).unwrap(), q.control(&pts).unwrap());
    assert!(Planner::from_bytes(&[1, 2, 3]).is_err());
}

#[test]
fn b1_nearest_scheme_is_accurate_and_improves() {
    let world = World::new(vec![0.0, 0.0], vec![1.0, 1.0], vec![], 0.0).unwrap();
    let pts: Vec<f64> = grid_points(30).chunks(2).filter(|x| ((x[0] - 0.8f64).hypot(x[1] - 0.8) - 0.1) > 0.05).flatten().copied().collect();
    let mut errors = Vec::new();
    for n in [2000, 8000] {
        let mut p = planner(world.clone(), Scheme::Nearest, PlannerSettings { initial_samples: n, ..Default::default() }, 0);
        p.solve(n, None, &|| false).unwrap();
        let t = p.time_to_goal(&pts).unwrap();
        let mut err = 0.0;
        for (k, x) in pts.chunks(2).enumerate() {
            let truth = (((x[0] - 0.8f64).hypot(x[1] - 0.8) - 0.1) / 0.7).max(0.0);
            assert!(t[k].is_finite(), "B1 is reachable everywhere, got inf at {x:?}");
            err += (t[k] - truth).abs();
        }
        errors.push(err / (pts.len() / 2) as f64);
    }
    // Measured: mean |ΔT| 0.051 at n = 2000 and 0.033 at n = 8000 (seed 0).
    assert!(errors[1] < errors[0], "{errors:?}");
    assert!(errors[1] < 0.05, "{errors:?}");
}

#[test]
fn state_dependent_boxes_drive_the_game() {
    // A degenerate box field at a constant d0 everywhere is a known drift: the same game as
    // linear dynamics with offset d0 and no disturbance.
    let d0 = [0.2, -0.1];
    let field = GridBoxField::new(vec![0.0, 0.0], vec![1.0, 1.0], vec![2, 2], d0.repeat(4), d0.repeat(4), 2).unwrap();
    let settings = PlannerSettings { scheme: Scheme::Nearest, ..Default::default() };
    let mut boxes =
        Planner::new(b2_world(), Dynamics::single_integrator(2, 1.0).unwrap(), goal(), DisturbanceSet::Grid(field), settings.clone(), 2)
            .unwrap();
    boxes.solve(3000, None, &|| false).unwrap();
    let drift = Dynamics::linear(
        vec![0.0; 4],
        2,
        vec![1.0, 0.0, 0.0, 1.0],
        2,
        d0.to_vec(),
        None,
        ControlSet::Ball { center: vec![0.0, 0.0], radius: 1.0 },
    )
    .unwrap();
    let mut linear = Planner::new(b2_world(), drift, goal(), DisturbanceSet::Ball { radius: 0.0, directions: 8 }, settings, 2).unwrap();
    linear.solve(3000, None, &|| false).unwrap();
    let pts = grid_points(20);
    let (a, b) = (boxes.time_to_goal(&pts).unwrap(), linear.time_to_goal(&pts).unwrap());
    let mut finite = 0;
    for k in 0..a.len() {
        assert_eq!(a[k].is_finite(), b[k].is_finite(), "point {k}");
        if a[k].is_finite() {
            finite += 1;
            assert!((a[k] - b[k]).abs() < 1e-9, "point {k}: {} vs {}", a[k], b[k]);
        }
    }
    assert!(finite > 300);
}
