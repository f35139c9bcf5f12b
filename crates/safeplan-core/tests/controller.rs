//! The learning loop's invariants, judged by the flown path (collision, exit, arrival: ground
//! truth that does not use the planner's values): the safety filter over the prior game never
//! lets a run leave it, even when the game it filters is badly over-optimistic and the
//! disturbance is the strongest the prior allows; without the filter the same game fails, so
//! the test can fail; and the pilot of a bank holding only the prior flies exactly what the
//! planner's own rollout flies.

use safeplan_core::controller::{Bank, GameKind, Guarantee, Pilot, SafetyFilter};
use safeplan_core::dynamics::Dynamics;
use safeplan_core::planner::{Planner, PlannerSettings};
use safeplan_core::sets::{DisturbanceSet, Region};
use safeplan_core::sim::adversary::{suite, Adversary, AdversaryKind, SuiteOptions};
use safeplan_core::sim::rollout::{rollout, RolloutDisturbance, Starts};
use safeplan_core::sim::{simulate, Rollout, SimTiming};
use safeplan_core::world::World;

const R: f64 = 0.3;

fn ball(r: f64) -> DisturbanceSet {
    DisturbanceSet::Ball { radius: r, directions: 8 }
}

/// The default world, and a wall with a gap of 0.16 (a robot of radius 0.02).
fn worlds() -> Vec<World> {
    vec![
        World::new(vec![0.0, 0.0], vec![1.0, 1.0], vec![Region::new_box(vec![0.4, -0.1], vec![0.6, 0.7]).unwrap()], 0.0).unwrap(),
        World::new(
            vec![0.0, 0.0],
            vec![1.0, 1.0],
            vec![Region::new_box(vec![0.45, -0.1], vec![0.55, 0.42]).unwrap(), Region::new_box(vec![0.45, 0.58], vec![0.55, 1.1]).unwrap()],
            0.02,
        )
        .unwrap(),
    ]
}

fn solved(world: World, set: DisturbanceSet, samples: usize) -> Planner {
    let goal = Region::new_ball(vec![0.8, 0.8], 0.1).unwrap();
    let mut p = Planner::new(world, Dynamics::single_integrator(2, 1.0).unwrap(), goal, set, PlannerSettings::default(), 0).unwrap();
    p.solve(samples, None, &|| false).unwrap();
    p
}

/// The constant members of the suite along the prior polygon's vertex directions and the
/// obstacle-seeking one, at 0.99 R.
fn strong_adversaries(prior: &Planner) -> Vec<Adversary> {
    suite(prior, &SuiteOptions::default())
        .unwrap()
        .into_iter()
        .filter(|a| a.name().starts_with("vertex") || matches!(a.kind(), AdversaryKind::ObstacleSeeking))
        .collect()
}

/// Starts the prior certifies, on a coarse grid.
fn starts(prior: &Planner) -> Vec<[f64; 2]> {
    let mut out = Vec::new();
    for &x in &[0.1, 0.25, 0.35] {
        for &y in &[0.1, 0.5, 0.9] {
            if prior.time_to_goal(&[x, y]).unwrap()[0].is_finite() {
                out.push([x, y]);
            }
        }
    }
    out
}

/// Flies the bank's pilot from `start` against `adversary`.
fn fly(bank: &mut Bank, planners: &[Option<&Planner>], start: &[f64], guarantee: Guarantee, adversary: &Adversary) -> (Rollout, Pilot) {
    let mut pilot = Pilot::start(bank, planners, start, guarantee, None).unwrap();
    let step = planners[bank.active()].unwrap().params().unwrap().step;
    let settings = SimTiming { max_time_secs: Some(10.0), ..Default::default() }.settings(step).unwrap();
    let problem = planners[0].unwrap().problem().clone();
    let run = {
        let pilot = &mut pilot;
        let mut controller = |t: f64, x: &[f64]| Ok(pilot.control(bank, planners, t, x)?.0);
        let mut field = |t: f64, p: &[f64], d: &mut [f64]| adversary.eval(t, p, d);
        simulate(&problem, start, &settings, &mut controller, &mut field).unwrap()
    };
    (run, pilot)
}

#[test]
fn the_filter_keeps_an_over_optimistic_game_safe_and_the_unfiltered_game_fails() {
    let (mut filtered_runs, mut unfiltered_failures, mut unfiltered_runs, mut learned_steps, mut steps) = (0, 0, 0, 0usize, 0usize);
    let mut worst_ratio: f64 = 0.0;
    for world in worlds() {
        let prior = solved(world, ball(R), 4000);
        // A learned game that believes |d| ≤ 0.02 everywhere: wrong by a factor 15.
        let mut optimistic = prior.derive(ball(0.02)).unwrap();
        let report = optimistic.solve(4000, None, &|| false).unwrap();
        for start in starts(&prior) {
            for adversary in strong_adversaries(&prior) {
                let mut bank = Bank::new(ball(R), 4000, 0.01).unwrap();
                bank.solved(0, prior.report().status, 4000).unwrap();
                let i = bank.add(GameKind::Ball, ball(0.02)).unwrap();
                bank.solved(i, report.status, report.samples).unwrap();
                let planners = [Some(&prior), Some(&optimistic)];
                let mut unfiltered = bank.clone();
                let (run, pilot) = fly(&mut bank, &planners, &start, Guarantee::Prior, &adversary);
                assert!(
                    !run.collided && !run.exited && run.reached,
                    "filtered run from {start:?} against {} failed: collided {} exited {} reached {}",
                    adversary.name(),
                    run.collided,
                    run.exited,
                    run.reached
                );
                // The guaranteed time is the prior's at the start.
                assert_eq!(pilot.guaranteed_time(), prior.time_to_goal(&start).unwrap()[0]);
                filtered_runs += 1;
                worst_ratio = worst_ratio.max(run.time_to_goal / pilot.guaranteed_time());
                steps += run.times.len();
                learned_steps += run.times.len().saturating_sub(pilot.interventions());
                if optimistic.time_to_goal(&start).unwrap()[0].is_finite() {
                    let (run, _) = fly(&mut unfiltered, &planners, &start, Guarantee::Confidence, &adversary);
                    unfiltered_failures += usize::from(run.collided || run.exited);
                    unfiltered_runs += 1;
                }
            }
        }
    }
    eprintln!(
        "{filtered_runs} filtered runs, learned inputs at {learned_steps} of {steps} periods, worst flown/guaranteed {worst_ratio:.3}; \
         unfiltered: {unfiltered_failures} failures in {unfiltered_runs}"
    );
    assert!(filtered_runs >= 100, "{filtered_runs} filtered runs");
    // Measured (162 runs): unfiltered, the optimistic game collides or exits in 75.
    assert!(unfiltered_failures >= 40, "only {unfiltered_failures} unfiltered failures: the adversaries are too weak to test the filter");
    // The filter is not the prior in disguise: measured, the learned game's inputs fly 86 % of
    // the control periods. (The flown time exceeded the prior's claim by at most 0.3 %: the
    // prior's own time certificate is an estimate, README "What a certificate means".)
    assert!(learned_steps * 2 >= steps, "learned inputs at {learned_steps} of {steps} control periods");
}

#[test]
fn a_proposer_seeking_obstacles_is_kept_out_of_them() {
    for world in worlds() {
        let prior = solved(world, ball(R), 4000);
        let problem = prior.problem().clone();
        for start in starts(&prior) {
            for adversary in strong_adversaries(&prior) {
                let mut filter = SafetyFilter::new(&prior, None).unwrap();
                filter.reset(&prior, None).unwrap();
                let settings = SimTiming { max_time_secs: Some(3.0), ..Default::default() }.settings(prior.params().unwrap().step).unwrap();
                let mut controller = |t: f64, x: &[f64]| {
                    // Full speed towards the nearest obstacle or the workspace's edge.
                    let (near, dist) = problem.world.nearest_obstacle_or_boundary(&x[..2]);
                    let u: Vec<f64> = (0..2).map(|i| (near[i] - x[i]) / dist.max(1e-9)).collect();
                    Ok(filter.filter(&prior, Some(t), x, &u)?.0)
                };
                let mut field = |t: f64, p: &[f64], d: &mut [f64]| adversary.eval(t, p, d);
                let run = simulate(&problem, &start, &settings, &mut controller, &mut field).unwrap();
                assert!(!run.collided && !run.exited, "from {start:?} against {}", adversary.name());
            }
        }
    }
}

#[test]
fn the_pilot_of_the_prior_alone_flies_the_planners_rollout() {
    let world = worlds().remove(1);
    let prior = solved(world, ball(R), 3000);
    for guarantee in [Guarantee::Prior, Guarantee::Confidence] {
        for start in starts(&prior) {
            for adversary in strong_adversaries(&prior).into_iter().take(4) {
                let mut bank = Bank::new(ball(R), 3000, 0.01).unwrap();
                bank.solved(0, prior.report().status, 3000).unwrap();
                let (flown, pilot) = fly(&mut bank, &[Some(&prior)], &start, guarantee, &adversary);
                let settings =
                    SimTiming { max_time_secs: Some(10.0), ..Default::default() }.settings(prior.params().unwrap().step).unwrap();
                let reference =
                    rollout(&prior, &start, &RolloutDisturbance::Adversary(Box::new(adversary.clone())), &settings, Starts::Certified)
                        .unwrap();
                assert_eq!(flown.states, reference.states, "held inputs differ from {start:?} against {}", adversary.name());
                assert_eq!(flown.controls, reference.controls);
                assert_eq!(pilot.guaranteed_time(), reference.certified_time);
                assert_eq!(pilot.interventions(), 0);
            }
        }
    }
}
