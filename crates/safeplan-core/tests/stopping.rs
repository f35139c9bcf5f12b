//! `Problem::cannot_stop` against flown motions: in front of a flat wall a state is declared
//! lost exactly when the best evasive manoeuvre, integrated numerically under the constant
//! push of the full disturbance towards the wall, still crosses it.

use safeplan_core::dynamics::Dynamics;
use safeplan_core::problem::Problem;
use safeplan_core::sets::{DisturbanceSet, Region};
use safeplan_core::world::World;

const R: f64 = 0.12;

fn problem(dynamics: Dynamics) -> Problem {
    problem_with_goal(dynamics, Region::new_ball(vec![0.2, 1.0], 0.1).unwrap())
}

fn problem_with_goal(dynamics: Dynamics, goal: Region) -> Problem {
    let world = World::new(vec![0.0, 0.0], vec![2.0, 2.0], vec![], 0.0).unwrap();
    Problem::new(world, dynamics, goal, DisturbanceSet::Ball { radius: R, directions: 8 }).unwrap()
}

/// Integrates `x` under `policy` (a control for the state) and the push `(R, 0)`, and returns
/// the first coordinate where the motion stops moving towards the wall (its largest: for the
/// policies here that rate only falls).
fn furthest(dynamics: &Dynamics, x: &[f64], policy: impl Fn(&[f64]) -> Vec<f64>) -> f64 {
    let dt = 1e-4;
    let mut state = x.to_vec();
    let mut rate = vec![0.0; x.len()];
    for _ in 0..200_000 {
        let u = policy(&state);
        dynamics.rate(&state, &u, &[R, 0.0], &mut rate);
        if rate[0] <= 0.0 {
            break;
        }
        for (s, r) in state.iter_mut().zip(&rate) {
            *s += dt * r;
        }
    }
    state[0]
}

#[test]
fn a_double_integrator_is_lost_when_braking_cannot_stop_it_before_the_wall() {
    let dynamics = Dynamics::double_integrator(2, 1.0, 0.6).unwrap();
    let p = problem(dynamics.clone());
    let (mut lost, mut checked) = (0, 0);
    for i in 0..40 {
        for j in 0..12 {
            let x = [1.8 + 0.005 * i as f64, 1.0, 0.05 * j as f64, 0.3];
            // The best manoeuvre against a push along +x: full braking along −x.
            let reach = furthest(&dynamics, &x, |_| vec![-1.0, 0.0]);
            let crosses = reach > 2.0;
            if (reach - 2.0).abs() < 1e-3 {
                continue; // within the integration error of the wall
            }
            checked += 1;
            lost += usize::from(crosses);
            assert_eq!(p.cannot_stop(&x), crosses, "state {x:?} reaches {reach}");
        }
    }
    assert!(checked > 400 && lost > 50 && lost < checked - 50, "{lost} of {checked}");
}

#[test]
fn a_unicycle_is_lost_when_turning_away_at_full_rate_cannot_keep_it_off_the_wall() {
    let (speed, turn) = (1.0, 3.0);
    let dynamics = Dynamics::unicycle(speed, turn).unwrap();
    let p = problem(dynamics.clone());
    let (mut lost, mut checked) = (0, 0);
    for i in 0..40 {
        for j in 0..24 {
            let heading = -std::f64::consts::PI + std::f64::consts::TAU * j as f64 / 24.0;
            let x = [1.5 + 0.0125 * i as f64, 1.0, heading];
            // Turn away from +x at full rate until the push along +x is matched, then hold.
            let turn_away = |s: &[f64]| {
                if s[2].cos() * speed + R <= 0.0 {
                    vec![0.0]
                } else {
                    vec![if s[2].sin() >= 0.0 { turn } else { -turn }]
                }
            };
            let reach = furthest(&dynamics, &x, turn_away);
            if (reach - 2.0).abs() < 1e-3 {
                continue;
            }
            checked += 1;
            let crosses = reach > 2.0;
            lost += usize::from(crosses);
            assert_eq!(p.cannot_stop(&x), crosses, "state {x:?} reaches {reach}");
        }
    }
    assert!(checked > 800 && lost > 50 && lost < checked - 50, "{lost} of {checked}");
}

#[test]
fn a_single_integrator_stops_at_once() {
    let p = problem(Dynamics::single_integrator(2, 1.0).unwrap());
    assert!(!p.cannot_stop(&[1.999, 1.0]));
}

#[test]
fn a_goal_reached_before_the_wall_ends_the_game() {
    let dynamics = Dynamics::double_integrator(2, 1.0, 0.6).unwrap();
    let x = [1.85, 1.0, 0.55, 0.0];
    assert!(problem(dynamics.clone()).cannot_stop(&x));
    let by_the_wall = problem_with_goal(dynamics, Region::new_ball(vec![1.95, 1.0], 0.04).unwrap());
    assert!(!by_the_wall.cannot_stop(&x));
}
