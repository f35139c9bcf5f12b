//! Planner integration tests: exact solvers agree, seeds reproduce whatever the thread count,
//! solving resumes, saved planners restore, state-dependent disturbance sets work, and B1
//! accuracy against its closed form.

use safeplan_core::dynamics::Dynamics;
use safeplan_core::planner::{BranchFate, Knuth, Planner, PlannerSettings, Scheme, Solver, Sweeps};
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
    // The nearest rule with its steering margins (the single integrator's default) and without.
    for (scheme, steering) in [(Scheme::Igame, None), (Scheme::Nearest, None), (Scheme::Nearest, Some(false))] {
        let mut p = planner(b2_world(), scheme, PlannerSettings { initial_samples: 3000, steering, ..Default::default() }, 1);
        assert_eq!(p.settings().steers(), scheme == Scheme::Nearest && steering.is_none());
        p.solve(3000, None, &|| false).unwrap();
        let mut graph = p.graph().unwrap();
        let mut knuth = Solver::Knuth(Box::new(Knuth::new(&graph)));
        assert!(knuth.work(&mut graph, far().unwrap()));
        let mut sweeps = Solver::Sweeps(Sweeps::new(&graph, 100_000));
        assert!(sweeps.work(&mut graph, far().unwrap()));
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
fn one_epoch_at_a_time_reaches_the_same_answer() {
    let mut whole = planner(b2_world(), Scheme::Nearest, PlannerSettings::default(), 4);
    let all = whole.solve(6000, None, &|| false).unwrap();
    let mut stepwise = planner(b2_world(), Scheme::Nearest, PlannerSettings::default(), 4);
    let mut epochs = Vec::new();
    loop {
        let r = stepwise.solve_one_epoch(6000, None, &|| false).unwrap();
        // Without a deadline each call ends with exactly one more completed epoch.
        assert_eq!(r.epochs, epochs.len() + 1);
        epochs.push(r.samples);
        if r.status != safeplan_core::planner::Status::TimeLimit {
            break;
        }
    }
    assert_eq!(epochs.len(), all.epochs);
    assert_eq!(*epochs.last().unwrap(), 6000);
    assert_eq!(whole.sample_times(), stepwise.sample_times());
}

#[test]
fn branch_fates_say_why_a_state_is_or_is_not_certified() {
    let mut p = planner(b2_world(), Scheme::Nearest, PlannerSettings::default(), 4);
    p.solve(4000, None, &|| false).unwrap();
    let nu = p.params().unwrap().inputs;
    // Beside the wall: the inputs toward it die, others reach certified successors.
    let x = [0.39, 0.3];
    let fates = p.branch_fates(&x).unwrap();
    assert_eq!(fates.len() % nu, 0);
    let rows: Vec<&[BranchFate]> = fates.chunks(fates.len() / nu).collect();
    assert!(rows.iter().any(|r| r.contains(&BranchFate::Dead)));
    assert!(rows.iter().any(|r| r.iter().all(|f| matches!(f, BranchFate::Certified | BranchFate::Hit))));
    assert!(p.time_to_goal(&x).unwrap()[0].is_finite());
    // Beside the goal: some branch enters it.
    assert!(p.branch_fates(&[0.8, 0.68]).unwrap().contains(&BranchFate::Hit));
    // The lookahead is finite exactly where some input has no failing branch.
    let clean = |fates: &[BranchFate], nu: usize| {
        fates.chunks(fates.len() / nu).any(|r| r.iter().all(|f| matches!(f, BranchFate::Certified | BranchFate::Hit)))
    };
    for y in [[0.1, 0.1], [0.7, 0.2], [0.3, 0.9]] {
        assert_eq!(clean(&p.branch_fates(&y).unwrap(), nu), p.bellman_values(&y).unwrap()[0].is_finite());
    }
    // A unicycle 0.02 from the wall and facing it: every input dies or cannot stop.
    let goal = Region::new_ball(vec![0.8, 0.8], 0.1).unwrap();
    let mut car = Planner::new(
        b2_world(),
        Dynamics::unicycle(1.0, 2.0).unwrap(),
        goal,
        DisturbanceSet::Ball { radius: 0.1, directions: 8 },
        PlannerSettings::default(),
        0,
    )
    .unwrap();
    car.solve(4000, None, &|| false).unwrap();
    let fates = car.branch_fates(&[0.38, 0.3, 0.0]).unwrap();
    let nu = car.params().unwrap().inputs;
    assert!(fates.chunks(fates.len() / nu).all(|r| r.iter().any(|f| matches!(f, BranchFate::Dead | BranchFate::CannotStop))));
    assert!(!clean(&fates, nu) && !car.bellman_values(&[0.38, 0.3, 0.0]).unwrap()[0].is_finite());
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
    // linear dynamics with offset d0 and no disturbance. Compared without steering margins: a
    // box set's margins take the set's largest norm, not the drift's direction, so with them
    // the box game is only conservative against the linear one.
    let d0 = [0.2, -0.1];
    let field = GridBoxField::new(vec![0.0, 0.0], vec![1.0, 1.0], vec![2, 2], d0.repeat(4), d0.repeat(4), 2).unwrap();
    let settings = PlannerSettings { scheme: Scheme::Nearest, steering: Some(false), ..Default::default() };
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

/// The default settings with patching between rebuilds at a growth of 2.
fn patching() -> PlannerSettings {
    PlannerSettings { rebuild_growth: 2.0, ..Default::default() }
}

/// Solves to `n` with the default epochs (patching between full builds if asked) and checks that the
/// patched graph equals a graph built from scratch on the same samples and parameters, bit for
/// bit, and that the values equal a from-scratch solve of it.
fn check_patched_graph(mut p: Planner, n: usize) {
    p.solve(n, None, &|| false).unwrap();
    let stats = p.epoch_stats();
    assert!(stats.last().unwrap().patched, "the last epoch should patch: {stats:?}");
    assert!(stats.iter().filter(|s| s.patched).all(|s| s.retargeted_branches > 0));
    let patched = p.cached_graph().expect("the nearest rule keeps its graph");
    let mut fresh = p.graph().unwrap();
    assert_eq!(patched.offsets, fresh.offsets);
    assert_eq!(patched.candidates, fresh.candidates);
    assert_eq!(patched.hits.iter().map(|h| h.to_bits()).collect::<Vec<_>>(), fresh.hits.iter().map(|h| h.to_bits()).collect::<Vec<_>>());
    assert_eq!(patched.hidden, fresh.hidden);
    assert_eq!(patched.goal, fresh.goal);
    assert!(patched == &fresh);
    let mut knuth = Solver::Knuth(Box::new(Knuth::new(&fresh)));
    assert!(knuth.work(&mut fresh, far().unwrap()));
    assert_eq!(knuth.values(), p.sample_times());
    assert_eq!(safeplan_core::planner::residual(&fresh, p.sample_times()), 0.0);
}

#[test]
fn patched_graphs_equal_fresh_builds_at_the_same_parameters() {
    // B2: walls hide nearest samples; 1000 and 2250 are full builds, 1500, 3375 and 4000 patches.
    check_patched_graph(planner(b2_world(), Scheme::Nearest, patching(), 11), 4000);
    // Small increments between full builds.
    let fine = PlannerSettings { epoch_growth: 1.1, rebuild_growth: 3.0, ..Default::default() };
    check_patched_graph(planner(b2_world(), Scheme::Nearest, fine, 12), 2800);
    // A periodic heading and several pieces per step (the unicycle), and a 4-D state.
    for dynamics in [Dynamics::unicycle(1.0, 2.0).unwrap(), Dynamics::double_integrator(2, 1.0, 1.0).unwrap()] {
        let p = Planner::new(b2_world(), dynamics, goal(), DisturbanceSet::Ball { radius: 0.1, directions: 8 }, patching(), 13).unwrap();
        check_patched_graph(p, 3000);
    }
}

#[test]
fn patching_keeps_the_parameters_until_the_rebuild_factor() {
    let mut p = planner(b2_world(), Scheme::Nearest, patching(), 14);
    p.solve(5063, None, &|| false).unwrap();
    let kinds: Vec<(usize, bool, usize)> = p.epoch_stats().iter().map(|s| (s.samples, s.patched, s.params_at)).collect();
    assert_eq!(kinds, vec![(1000, false, 1000), (1500, true, 1000), (2250, false, 2250), (3375, true, 2250), (5063, false, 5063)]);
    // The default rebuild_growth = 1 rebuilds every epoch, as the other rules always do.
    let settings = PlannerSettings::default();
    let mut q = planner(b2_world(), Scheme::Nearest, settings, 14);
    q.solve(3375, None, &|| false).unwrap();
    assert!(q.epoch_stats().iter().all(|s| !s.patched && s.params_at == s.samples));
    let mut r = planner(b2_world(), Scheme::Igame, patching(), 14);
    r.solve(1500, None, &|| false).unwrap();
    assert!(r.epoch_stats().iter().all(|s| !s.patched) && r.cached_graph().is_none());
    // The report's memory per sample is the graph's bytes over the samples, within the bound.
    let report = p.report();
    assert_eq!(report.bytes_per_sample, report.graph_bytes as f64 / 5063.0);
    assert!(report.bytes_per_sample < (17 * 32 * 9 + 5) as f64, "{}", report.bytes_per_sample);
}

#[test]
fn a_saved_planner_continues_a_patch_epoch_to_the_same_result() {
    let mut whole = planner(b2_world(), Scheme::Nearest, patching(), 15);
    whole.solve(3375, None, &|| false).unwrap();
    let mut first = planner(b2_world(), Scheme::Nearest, patching(), 15);
    first.solve(2250, None, &|| false).unwrap();
    // The loaded planner has no graph to patch: it builds 3375 from scratch at the kept parameters.
    let mut back = Planner::from_bytes(&first.to_bytes()).unwrap();
    back.solve(3375, None, &|| false).unwrap();
    assert!(!back.epoch_stats()[0].patched && back.epoch_stats()[0].params_at == 2250);
    assert_eq!(whole.params(), back.params());
    assert_eq!(whole.sample_times(), back.sample_times());
    let pts = grid_points(15);
    assert_eq!(whole.time_to_goal(&pts).unwrap(), back.time_to_goal(&pts).unwrap());
    // A split solve whose first part ends between rebuild sizes (2000: parameters of 1000) gets
    // the parameters of 2250 at 3375 all the same; an epoch of 3000 samples has the parameters
    // a single epoch on the first 2250 samples computes.
    let mut split = planner(b2_world(), Scheme::Nearest, patching(), 15);
    split.solve(2000, None, &|| false).unwrap();
    assert_eq!(split.epoch_stats().last().unwrap().params_at, 1000);
    split.solve(3375, None, &|| false).unwrap();
    assert_eq!(whole.sample_times(), split.sample_times());
    let mut short = planner(b2_world(), Scheme::Nearest, PlannerSettings { initial_samples: 2250, epoch_growth: 3.0, ..patching() }, 15);
    short.solve(2250, None, &|| false).unwrap();
    let at_2250 = *short.params().unwrap();
    let mut skip = planner(b2_world(), Scheme::Nearest, PlannerSettings { initial_samples: 1000, epoch_growth: 2.25, ..patching() }, 15);
    skip.solve(3000, None, &|| false).unwrap();
    assert_eq!(
        skip.epoch_stats().iter().map(|s| (s.samples, s.params_at)).collect::<Vec<_>>(),
        vec![(1000, 1000), (2250, 2250), (3000, 2250)]
    );
    assert_eq!(skip.params().unwrap().step, at_2250.step);
}

#[test]
fn a_derived_game_solves_the_shared_samples_in_one_epoch_and_is_faster() {
    let settings = PlannerSettings::default();
    let mut parent = planner(b2_world(), Scheme::Nearest, settings.clone(), 3);
    parent.solve(6000, far(), &|| false).unwrap();
    let mut child = parent.derive(DisturbanceSet::Ball { radius: 0.1, directions: settings.disturbance_directions }).unwrap();
    let report = child.solve(6000, far(), &|| false).unwrap();
    assert_eq!((report.samples, report.epochs), (6000, 1));
    assert_eq!(child.samples(), parent.samples());
    // The same game as a planner that starts at 6000 samples with the same seed.
    let fresh_settings = PlannerSettings { initial_samples: 6000, ..settings.clone() };
    let mut fresh = Planner::new(
        b2_world(),
        Dynamics::single_integrator(2, 1.0).unwrap(),
        goal(),
        DisturbanceSet::Ball { radius: 0.1, directions: settings.disturbance_directions },
        fresh_settings,
        3,
    )
    .unwrap();
    fresh.solve(6000, far(), &|| false).unwrap();
    assert_eq!(fresh.sample_times(), child.sample_times());
    // Nested sets: the smaller disturbance is faster at every shared sample.
    assert!(child.sample_times().iter().zip(parent.sample_times()).all(|(c, p)| c <= p));
}

#[test]
fn a_snapshot_taken_mid_epoch_reads_and_continues_as_the_last_completed_epoch() {
    // Solve in 5 ms slices; at every slice, a snapshot must answer every query as the planner
    // itself does (the last completed epoch), and solving a snapshot on must reach what one
    // uninterrupted solve reaches (it resumes from the start of the epoch in progress).
    let pts = grid_points(6);
    let mut whole = planner(b2_world(), Scheme::Nearest, patching(), 9);
    whole.solve(5063, None, &|| false).unwrap();
    let mut p = planner(b2_world(), Scheme::Nearest, patching(), 9);
    assert!(matches!(p.snapshot().time_to_goal(&pts), Err(safeplan_core::Error::NotSolved)));
    let mut mid_epoch = 0;
    let mut snapshots = Vec::new();
    loop {
        let r = p.solve(5063, Some(Instant::now() + Duration::from_millis(5)), &|| false).unwrap();
        let s = p.snapshot();
        assert!(!s.has_pending_work());
        assert_eq!(s.report().samples, r.samples);
        assert_eq!(s.samples(), p.samples());
        assert_eq!(s.sample_times(), p.sample_times());
        if p.params().is_some() {
            assert_eq!(s.time_to_goal(&pts).unwrap(), p.time_to_goal(&pts).unwrap());
            assert_eq!(s.control(&pts).unwrap(), p.control(&pts).unwrap());
        }
        if p.has_pending_work() && p.params().is_some() {
            mid_epoch += 1;
            if snapshots.len() < 2 {
                snapshots.push(s);
            }
        }
        if r.status != safeplan_core::planner::Status::TimeLimit {
            break;
        }
    }
    assert!(mid_epoch >= 3, "only {mid_epoch} snapshots were taken in the middle of an epoch");
    for mut s in snapshots {
        // Saved and loaded, and solved on: the same answer as the uninterrupted solve.
        let mut back = Planner::from_bytes(&s.to_bytes()).unwrap();
        s.solve(5063, None, &|| false).unwrap();
        back.solve(5063, None, &|| false).unwrap();
        assert_eq!(s.samples(), whole.samples());
        assert_eq!(s.sample_times(), whole.sample_times());
        assert_eq!(back.sample_times(), whole.sample_times());
    }
}

/// Squared Euclidean distance (no metric weights, no wrapping: a rough nearest sample).
fn dist(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum::<f64>()
}

/// A slow unicycle behind a wall (world c of `benches/soundness.py`), with the given settings.
fn slow_unicycle(settings: PlannerSettings) -> Planner {
    let world = World::new(vec![0.0, 0.0], vec![1.0, 1.0], vec![Region::new_box(vec![0.4, -0.1], vec![0.6, 0.5]).unwrap()], 0.0).unwrap();
    Planner::new(
        world,
        Dynamics::unicycle(0.5, 3.0).unwrap(),
        Region::new_ball(vec![0.8, 0.8], 0.15).unwrap(),
        DisturbanceSet::Ball { radius: 0.03, directions: 8 },
        settings,
        0,
    )
    .unwrap()
}

#[test]
fn a_certified_sample_certifies_its_cell_probes_with_no_larger_time() {
    let mut p = slow_unicycle(PlannerSettings::default());
    assert_eq!(p.settings().cell_radius, Some(PlannerSettings::default_cell_radius(3)));
    p.solve(3000, None, &|| false).unwrap();
    let (t, dim) = (p.sample_times().to_vec(), 3);
    let zeta = p.params().unwrap().dispersion;
    let r = p.settings().cell_radius.unwrap() * zeta;
    let metric = p.problem().metric.clone();
    let (lower, upper) = (p.problem().lower.clone(), p.problem().upper.clone());
    let mut probes = Vec::new();
    let mut owners = Vec::new();
    for (i, &ti) in t.iter().enumerate().filter(|(_, t)| t.is_finite() && **t > 0.0).step_by(7) {
        for k in 0..2 * dim {
            let mut y = p.samples()[i * dim..(i + 1) * dim].to_vec();
            y[k / 2] += if k % 2 == 0 { -r } else { r } / metric[k / 2];
            if k / 2 < 2 {
                y[k / 2] = y[k / 2].clamp(lower[k / 2], upper[k / 2]);
            }
            if p.problem().is_free(&y) {
                probes.extend_from_slice(&y);
                owners.push(ti);
            }
        }
    }
    assert!(owners.len() > 500, "{} probes", owners.len());
    // The sample's robust input is certified from each probe: the probe's own one-step
    // lookahead (unchecked) is at most the sample's time.
    let looked = p.bellman_values(&probes).unwrap();
    for (v, ti) in looked.iter().zip(&owners) {
        assert!(*v <= ti + 1e-9, "probe {v} above its sample's {ti}");
    }
    // Without the probes some certified sample's cell does not keep its time.
    let mut plain = slow_unicycle(PlannerSettings { cell_radius: Some(0.0), ..Default::default() });
    plain.solve(3000, None, &|| false).unwrap();
    // Probes only add branches to a sample's row: no sample outside the plain game's basin
    // is certified. (Times can fall where the nearest guard's veto drops a guard.)
    assert!(
        plain.sample_times().iter().zip(&t).all(|(a, b)| a.is_finite() || b.is_infinite()),
        "probes only add branches to a sample's row"
    );
    let mut owners_plain = Vec::new();
    let mut probes_plain = Vec::new();
    let tp = plain.sample_times();
    for y in probes.chunks_exact(dim) {
        // The probe's nearest finite sample of the plain planner, by brute force.
        let near = (0..tp.len())
            .filter(|&i| tp[i].is_finite() && tp[i] > 0.0)
            .min_by(|&a, &b| {
                dist(&plain.samples()[a * dim..(a + 1) * dim], y).total_cmp(&dist(&plain.samples()[b * dim..(b + 1) * dim], y))
            })
            .unwrap();
        probes_plain.extend_from_slice(y);
        owners_plain.push(tp[near]);
    }
    let looked_plain = plain.bellman_values(&probes_plain).unwrap();
    let broken = looked_plain.iter().zip(&owners_plain).filter(|(v, t)| **v > **t + 1e-9).count();
    assert!(broken > 0, "without probes every probe kept its nearest sample's time");
    // A saved planner with probes passes the loading check on its rows and restores exactly.
    let q = Planner::from_bytes(&p.to_bytes()).unwrap();
    assert_eq!(q.time_to_goal(&probes).unwrap(), p.time_to_goal(&probes).unwrap());
}

#[test]
fn probed_graphs_solve_to_the_same_values_by_knuth_and_by_sweeps() {
    // The second pass's branches are segments of guards, each vetoed by its own nearest: the
    // sweeps read them through `Graph::branch_value`, Knuth's passes through what they wait for.
    let mut knuth = slow_unicycle(PlannerSettings::default());
    let mut sweeps = slow_unicycle(PlannerSettings { solver: safeplan_core::planner::SolverKind::Sweeps, ..Default::default() });
    knuth.solve(2000, None, &|| false).unwrap();
    sweeps.solve(2000, None, &|| false).unwrap();
    let (a, b) = (knuth.sample_times(), sweeps.sample_times());
    assert!(a.iter().filter(|t| t.is_finite() && **t > 0.0).count() > 500);
    assert_eq!(a, b);
    let mut graph = knuth.graph().unwrap();
    assert!(graph.segment > 0);
    let mut solver = Solver::for_graph(knuth.settings(), &graph);
    assert!(solver.work(&mut graph, Instant::now() + Duration::from_secs(3600)));
    assert_eq!(solver.values(), a, "the rebuilt graph reproduces the times");
}

#[test]
fn a_state_just_short_of_the_goal_heading_at_it_is_certified() {
    // A goal 0.08 from the workspace's top edge: a unicycle 0.01 below it, heading up, enters
    // it at once, but a whole step would carry it on out of the workspace. The swept check of
    // every disturbance stops where all the motions are in the goal; it once swept the whole
    // step and refused every input.
    let world = World::new(vec![0.0, 0.0], vec![1.0, 1.0], vec![Region::new_box(vec![0.4, 0.0], vec![0.6, 0.55]).unwrap()], 0.0).unwrap();
    let goal = Region::new_ball(vec![0.8, 0.8], 0.12).unwrap();
    let mut car = Planner::new(
        world,
        Dynamics::unicycle(1.0, 2.0).unwrap(),
        goal,
        DisturbanceSet::Ball { radius: 0.1, directions: 8 },
        PlannerSettings::default(),
        0,
    )
    .unwrap();
    car.solve(6000, None, &|| false).unwrap();
    let step = car.params().unwrap().step;
    assert!(step > 0.2, "a long step is what made the sweep leave the box: {step}");
    for y in [0.67, 0.675, 0.679] {
        let t = car.time_to_goal(&[0.8, y, std::f64::consts::FRAC_PI_2]).unwrap()[0];
        // At worst 0.9 of the speed up, and the hit counts a little inside (the bulge).
        assert!(t.is_finite() && t < (0.68 - y) / 0.9 + 0.003, "y = {y}: {t}");
    }
}

#[test]
fn step_levels_only_add_branches_and_the_feedback_holds_each_input_for_its_own_step() {
    // The plain nearest rule (no margins, no guard): a game with the step 2h besides h has
    // every branch of the one-step game, so its least fixed point is at most the other's at
    // every sample and its capture basin contains the other's.
    let plain = PlannerSettings { initial_samples: 3000, steering: Some(false), ..Default::default() };
    let mut one = planner(b2_world(), Scheme::Nearest, plain.clone(), 3);
    let mut two = planner(b2_world(), Scheme::Nearest, PlannerSettings { step_levels: Some(2), ..plain }, 3);
    one.solve(3000, None, &|| false).unwrap();
    two.solve(3000, None, &|| false).unwrap();
    assert_eq!(one.params().unwrap().step, two.params().unwrap().step);
    let (a, b) = (one.sample_times(), two.sample_times());
    let mut lower = 0;
    for i in 0..a.len() {
        assert!(b[i] <= a[i] + 1e-12, "sample {i}: two levels {} above one level {}", b[i], a[i]);
        lower += (b[i] < a[i] - 1e-9) as usize;
    }
    assert!(lower > a.len() / 10, "the long step lowered only {lower} of {} values", a.len());
    // Knuth's pass and sweeps agree on the mixed costs.
    let mut graph = two.graph().unwrap();
    let mut sweeps = Solver::Sweeps(Sweeps::new(&graph, 100_000));
    assert!(sweeps.work(&mut graph, far().unwrap()));
    for (i, (&k, &s)) in b.iter().zip(sweeps.values()).enumerate() {
        assert!(k == s || (k - s).abs() < 1e-9, "node {i}: knuth {k} sweeps {s}");
    }
    // Each chosen input is held for its own level's step, and both levels are used.
    let h = two.params().unwrap().step;
    let pts = grid_points(12);
    let steps = two.control_steps(&pts).unwrap();
    assert!(steps.iter().all(|&s| s == h || s == 2.0 * h), "{steps:?}");
    assert!(steps.contains(&h) && steps.contains(&(2.0 * h)), "{steps:?}");
    assert!(one.control_steps(&pts).unwrap().iter().all(|&s| s == h));
}

#[test]
fn step_levels_are_refused_where_the_rule_cannot_mix_them() {
    let bad = |settings: PlannerSettings| {
        Planner::new(
            b2_world(),
            Dynamics::single_integrator(2, 1.0).unwrap(),
            goal(),
            DisturbanceSet::Ball { radius: 0.3, directions: 8 },
            settings,
            0,
        )
        .err()
        .map(|e| e.to_string())
    };
    for settings in [
        PlannerSettings { step_levels: Some(0), ..Default::default() },
        PlannerSettings { step_levels: Some(5), ..Default::default() },
        PlannerSettings { step_levels: Some(2), scheme: Scheme::Igame, ..Default::default() },
        PlannerSettings { step_levels: Some(2), steering: Some(true), ..Default::default() },
        PlannerSettings {
            step_levels: Some(2),
            rebuild_growth: 2.0,
            steering: Some(false),
            nearest_candidates: Some(1),
            ..Default::default()
        },
    ] {
        let err = bad(settings.clone()).unwrap_or_else(|| panic!("accepted {settings:?}"));
        assert!(err.contains("step_levels"), "{err}");
    }
    // The default by the state's dimension: three levels for 3-D states only.
    let levels = |dim: usize, steer: bool| PlannerSettings::default().resolved(dim, steer).levels();
    assert_eq!((levels(2, true), levels(2, false), levels(3, false), levels(4, false)), (1, 1, 3, 1));
    let patched = PlannerSettings { rebuild_growth: 2.0, nearest_candidates: Some(1), ..Default::default() };
    assert_eq!(patched.resolved(3, false).levels(), 1);
    // Left to its default, steering is off with several levels, not an error.
    let p = planner(b2_world(), Scheme::Nearest, PlannerSettings { step_levels: Some(2), ..Default::default() }, 0);
    assert!(!p.settings().steers());
}
