//! The saved form of a planner (postcard behind a format tag): enough to rebuild it exactly.

use serde::{Deserialize, Serialize};

use super::epoch::{Epoch, Solution};
use super::params::{EpochParams, PlannerSettings};
use super::report::Status;
use super::sampling::Sampler;
use super::Planner;
use crate::error::{Error, Result};
use crate::problem::Problem;

/// Prefix of a saved planner: a magic word and the format's version, bumped whenever [`Saved`]
/// (or what it holds, such as [`PlannerSettings`]) changes shape, so that old bytes are refused
/// with a clear error instead of being misread (postcard records no field names). Version 3:
/// the settings beside the problem, and the last status. Version 6: a CRC-32 at the end
/// (`crate::integrity`); a grid of boxes may be intersected with the prior ball
/// (`GridBoxField::ball`); the problem keeps the disturbance's norm and the stopping bounds of
/// `Problem::cannot_stop`. Version 7: the solution keeps the nearest rule's capture basin
/// (`GuardVeto::Nearest`) and the settings its `guard_veto`. Version 8: the problem keeps the
/// goal's bounds on the coordinates beyond the position (`Problem::goal_box`). Version 9: the
/// settings keep the cell probes' radius (`PlannerSettings::cell_radius`). Version 10: the
/// problem keeps its steering disc (`Problem::steering`) and the settings whether successors
/// carry steering margins (`PlannerSettings::steering`). Version 11: a solution with steering
/// margins keeps no capture basin (their rule is never below the nearest rule's, which needs
/// no veto), and its values follow the new rule.
const SAVED_FORMAT: &[u8; 8] = b"spplan\x00\x0c";

/// Samples at which a loaded solution's stored times are checked against the one-step lookahead
/// (all of them up to this many, else this many spread evenly over the set).
const CHECKED_SAMPLES: usize = 4096;

/// The saved form of a planner.
#[derive(Serialize, Deserialize)]
struct Saved {
    problem: Problem,
    settings: PlannerSettings,
    seed: u64,
    sampler: Sampler,
    store: Vec<f64>,
    solution: Option<SavedSolution>,
    epochs: usize,
    sweeps: usize,
    seconds: f64,
    status: Status,
}

/// The saved form of the last completed epoch's solution.
#[derive(Serialize, Deserialize)]
struct SavedSolution {
    params: EpochParams,
    values: Vec<f64>,
    residual: f64,
    graph_bytes: usize,
    basin: Vec<bool>,
}

impl Planner {
    /// Saves the planner (the work of an unfinished epoch is redone after loading; the result
    /// is the same).
    pub fn to_bytes(&self) -> Vec<u8> {
        let saved = Saved {
            problem: Problem::clone(&self.problem),
            settings: self.settings.clone(),
            seed: self.seed,
            sampler: self.sampler.clone(),
            store: self.store.clone(),
            solution: self.solution.as_ref().map(|s| SavedSolution {
                params: s.epoch.params,
                values: s.values.clone(),
                residual: s.residual,
                graph_bytes: s.graph_bytes,
                basin: s.basin.clone(),
            }),
            epochs: self.epochs,
            sweeps: self.sweeps,
            seconds: self.seconds,
            status: self.status,
        };
        crate::integrity::seal(SAVED_FORMAT, &postcard::to_allocvec(&saved).expect("serialisable"))
    }

    /// Restores a planner saved by [`Planner::to_bytes`].
    ///
    /// Besides the checksum, the contents are validated: the problem and the settings are
    /// validated again and must reproduce their stored derived constants, the samples must be
    /// finite and free, the epoch's parameters must follow from its stored dispersion bound, the
    /// times must be `≥ 0` (or `∞`), `0` on the goal's samples, and equal the one-step
    /// lookahead on the stored times (within the stored Bellman residual) at up to 4096 samples
    /// spread over the set.
    ///
    /// # Errors
    /// [`Error::Corrupt`] for bytes that are not a saved planner, whose checksum does not match
    /// (a damaged file), or whose contents fail one of these checks.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self> {
        let body = crate::integrity::open(SAVED_FORMAT, bytes, "a planner")?;
        let saved: Saved = postcard::from_bytes(body).map_err(|e| Error::Corrupt(format!("the saved planner cannot be read: {e}")))?;
        check_saved(&saved)?;
        let mut p = Planner {
            problem: std::sync::Arc::new(saved.problem),
            settings: saved.settings,
            seed: saved.seed,
            sampler: saved.sampler,
            store: saved.store,
            solution: None,
            cached_graph: None,
            work: None,
            epochs: saved.epochs,
            sweeps: saved.sweeps,
            seconds: saved.seconds,
            status: saved.status,
            stats: Vec::new(),
        };
        if let Some(SavedSolution { params, values, residual, graph_bytes, basin }) = saved.solution {
            let dim = p.problem.state_dim();
            let n = params.samples;
            if values.len() != n || p.store.len() < n * dim {
                return Err(Error::Corrupt("solution and samples disagree".into()));
            }
            let epoch = Epoch::restore(&p.problem, &p.settings, params, &p.store);
            let rebuilt_at = p.settings.params_samples(n);
            p.solution = Some(std::sync::Arc::new(Solution { epoch, values, residual, graph_bytes, rebuilt_at, basin }));
            p.check_solution()?;
        }
        Ok(p)
    }

    /// Whether the loaded solution's times are no lower than the one-step lookahead on them (the
    /// Bellman equation the solve left them in, up to its residual) at up to
    /// [`CHECKED_SAMPLES`] samples.
    ///
    /// Why one-sided: times with `T ≥ B(T)` are upper bounds of the game's (follow the
    /// minimising inputs: each step costs at least `κ > 0` of `T` and ends in the goal), so a
    /// forged time below the lookahead is what makes a certificate false. Times above it are
    /// conservative, and the cell probes' second pass leaves some there: it skips the probes of
    /// the inputs the first pass found worth ∞.
    fn check_solution(&self) -> Result<()> {
        let Some(sol) = &self.solution else { return Ok(()) };
        let dim = self.problem.state_dim();
        let n = sol.epoch.params.samples;
        let rows: Vec<usize> =
            if n <= CHECKED_SAMPLES { (0..n).collect() } else { (0..CHECKED_SAMPLES).map(|j| j * n / CHECKED_SAMPLES).collect() };
        let states: Vec<f64> = rows.iter().flat_map(|&i| self.store[i * dim..(i + 1) * dim].iter().copied()).collect();
        let looked = self.sample_bellman_values(&states)?;
        for (&i, &t) in rows.iter().zip(&looked) {
            let v = sol.values[i];
            let agrees = v.is_infinite() || (t.is_finite() && v >= t - sol.residual - 1e-9 * (1.0 + t));
            if !agrees {
                return Err(Error::Corrupt(format!(
                    "inconsistent planner: the stored time to goal of sample {i} ({v}) is below the one-step lookahead on the stored times ({t})"
                )));
            }
        }
        Ok(())
    }
}

/// The checks of a saved planner that need no rebuilt epoch.
fn check_saved(saved: &Saved) -> Result<()> {
    let bad = |what: String| Err(Error::Corrupt(format!("inconsistent planner: {what}")));
    let problem = &saved.problem;
    problem.check_rebuilds()?;
    let dim = problem.state_dim();
    let settings = &saved.settings;
    if settings.validate().is_err() || settings.clone().resolved(dim, problem.steering.is_some()) != *settings {
        return bad("settings out of range".into());
    }
    if let crate::sets::DisturbanceSet::Ball { directions, .. } = &problem.disturbance {
        if *directions != settings.disturbance_directions {
            return bad("the disturbance set and the settings disagree".into());
        }
    }
    if !saved.sampler.matches(settings.sampler, &problem.lower, &problem.upper) {
        return bad("the sampler does not sample the state box".into());
    }
    if !(saved.seconds.is_finite() && saved.seconds >= 0.0) {
        return bad(format!("solve time {}", saved.seconds));
    }
    if saved.store.len() % dim != 0 {
        return bad(format!("{} sample coordinates for {dim}-D states", saved.store.len()));
    }
    if let Some(i) = saved.store.chunks(dim).position(|x| !x.iter().all(|v| v.is_finite()) || !problem.is_free(x)) {
        return bad(format!("sample {i} is not a free state"));
    }
    if let Some(SavedSolution { params, values, residual, basin, .. }) = &saved.solution {
        let n = params.samples;
        if n == 0 || values.len() != n || saved.store.len() < n * dim || saved.epochs == 0 {
            return bad("solution and samples disagree".into());
        }
        let basin_len = if settings.vetoes_by_nearest() { n } else { 0 };
        if basin.len() != basin_len || basin.iter().zip(values).any(|(&inside, v)| v.is_finite() && !inside) {
            return bad("the capture basin and the times disagree".into());
        }
        if !(params.dispersion.is_finite() && params.dispersion > 0.0) {
            return bad(format!("dispersion bound {}", params.dispersion));
        }
        let expected = EpochParams {
            samples: n,
            ..EpochParams::new(
                settings,
                settings.params_samples(n),
                params.dispersion,
                problem.speed_bound,
                problem.lipschitz,
                problem.length_scale,
                problem.speed_scale,
            )
        };
        if expected != *params {
            return bad("the epoch's parameters do not follow from its dispersion bound".into());
        }
        if !(residual.is_finite() && *residual >= 0.0) {
            return bad(format!("Bellman residual {residual}"));
        }
        for (i, (&v, x)) in values.iter().zip(saved.store.chunks(dim)).enumerate() {
            let goal = settings.is_goal_state(problem, x, params.goal_dilation);
            if v.is_nan() || v < 0.0 || (goal && v != 0.0) {
                return bad(format!("time to goal {v} at sample {i}{}", if goal { " in the goal" } else { "" }));
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::Dynamics;
    use crate::planner::Scheme;
    use crate::sets::{DisturbanceSet, Region};
    use crate::world::World;

    fn solved(dynamics: Dynamics, scheme: Scheme, n: usize) -> Planner {
        let wall = Region::new_box(vec![0.4, -0.1], vec![0.6, 0.7]).unwrap();
        let world = World::new(vec![0.0, 0.0], vec![1.0, 1.0], vec![wall], 0.0).unwrap();
        let goal = Region::new_ball(vec![0.8, 0.8], 0.1).unwrap();
        let settings = PlannerSettings { scheme, ..Default::default() };
        let disturbance = DisturbanceSet::Ball { radius: 0.2, directions: settings.disturbance_directions };
        let mut p = Planner::new(world, dynamics, goal, disturbance, settings, 3).unwrap();
        p.solve(n, None, &|| false).unwrap();
        p
    }

    fn saved(p: &Planner) -> Saved {
        postcard::from_bytes(crate::integrity::open(SAVED_FORMAT, &p.to_bytes(), "a planner").unwrap()).unwrap()
    }

    /// The bytes of `s`, sealed with a correct checksum (a forgery, not a damaged file).
    fn forged(s: &Saved) -> Vec<u8> {
        crate::integrity::seal(SAVED_FORMAT, &postcard::to_allocvec(s).unwrap())
    }

    fn refused(s: &Saved) -> String {
        match Planner::from_bytes(&forged(s)) {
            Err(Error::Corrupt(msg)) => msg,
            Ok(_) => panic!("a forged planner was accepted"),
            Err(e) => panic!("refused with the wrong error: {e}"),
        }
    }

    #[test]
    fn honest_planners_pass_every_check_of_every_scheme() {
        for (dynamics, scheme, n) in [
            (Dynamics::single_integrator(2, 1.0).unwrap(), Scheme::Nearest, 2000),
            (Dynamics::single_integrator(2, 1.0).unwrap(), Scheme::Igame, 1500),
            (Dynamics::single_integrator(2, 1.0).unwrap(), Scheme::Barycentric, 1500),
            (Dynamics::unicycle(0.5, 3.0).unwrap(), Scheme::Nearest, 1500),
        ] {
            let p = solved(dynamics, scheme, n);
            let q = Planner::from_bytes(&p.to_bytes()).unwrap_or_else(|e| panic!("{scheme:?}: {e}"));
            assert_eq!(q.sample_times(), p.sample_times());
        }
    }

    #[test]
    fn planners_of_learned_sets_clipped_to_the_prior_ball_reload() {
        // A learned game's set: boxes on a grid, intersected with the prior ball.
        let p = solved(Dynamics::single_integrator(2, 1.0).unwrap(), Scheme::Nearest, 1000);
        let boxes =
            crate::sets::GridBoxField::new(vec![0.0, 0.0], vec![1.0, 1.0], vec![3, 3], [-0.1, 0.0].repeat(9), [0.05, 0.1].repeat(9), 2)
                .unwrap()
                .with_ball(0.2, 8)
                .unwrap();
        let mut learned = p.derive(DisturbanceSet::Grid(boxes)).unwrap();
        learned.solve(1000, None, &|| false).unwrap();
        let back = Planner::from_bytes(&learned.to_bytes()).unwrap();
        assert_eq!(back.sample_times(), learned.sample_times());
    }

    #[test]
    fn forged_contents_are_refused() {
        // A unicycle heading into a wall cannot turn away in time: some samples are outside the
        // capture basin. One claimed reachable (the kernel grown by forgery) is refused.
        let u = solved(Dynamics::unicycle(0.5, 3.0).unwrap(), Scheme::Nearest, 1500);
        let mut s = saved(&u);
        let sol = s.solution.as_mut().unwrap();
        let outside = sol.values.iter().position(|v| v.is_infinite()).expect("some samples are outside the capture basin");
        sol.values[outside] = 2.0;
        assert_eq!(sol.basin.len(), sol.values.len(), "the 3-D default keeps the nearest rule's basin");
        if sol.basin[outside] {
            // Inside the nearest rule's basin (lost in a cycle of guards): the lookahead says ∞.
            assert!(refused(&s).contains("one-step lookahead"));
        } else {
            assert!(refused(&s).contains("the capture basin and the times disagree"));
        }
        // A sample inside the basin claimed reachable where the lookahead says it is not, and a
        // reachable sample taken out of the basin, are refused too.
        let mut s = saved(&u);
        let sol = s.solution.as_mut().unwrap();
        if let Some(lost) = (0..sol.values.len()).find(|&i| sol.basin[i] && sol.values[i].is_infinite()) {
            sol.values[lost] = 2.0;
            assert!(refused(&s).contains("one-step lookahead"));
        }
        let mut s = saved(&u);
        let sol = s.solution.as_mut().unwrap();
        let inside = sol.values.iter().position(|v| v.is_finite() && *v > 0.0).expect("some samples are reachable");
        sol.basin[inside] = false;
        assert!(refused(&s).contains("the capture basin and the times disagree"));

        let p = solved(Dynamics::single_integrator(2, 1.0).unwrap(), Scheme::Nearest, 2000);
        let base = saved(&p);
        let values = &base.solution.as_ref().unwrap().values;
        let reachable = values.iter().position(|v| v.is_finite() && *v > 0.5).expect("some far reachable samples");

        // A time made shorter.
        let mut s = saved(&p);
        s.solution.as_mut().unwrap().values[reachable] *= 0.5;
        assert!(refused(&s).contains("one-step lookahead"));
        // Every time scaled down at once is not a fixed point either.
        let mut s = saved(&p);
        s.solution.as_mut().unwrap().values.iter_mut().for_each(|v| *v *= 0.5);
        refused(&s);
        // A negative or NaN time; a goal sample with a positive time.
        for bad in [-1.0, f64::NAN] {
            let mut s = saved(&p);
            s.solution.as_mut().unwrap().values[reachable] = bad;
            refused(&s);
        }
        let mut s = saved(&p);
        let goal = values.iter().position(|v| *v == 0.0).unwrap();
        s.solution.as_mut().unwrap().values[goal] = 0.1;
        refused(&s);
        // A sample moved into the wall, or out of the box.
        for x in [0.5, 1.5] {
            let mut s = saved(&p);
            s.store[2 * reachable] = x;
            s.store[2 * reachable + 1] = 0.3;
            assert!(refused(&s).contains("not a free state"));
        }
        // Parameters that do not follow from the dispersion bound; the bound changed.
        let mut s = saved(&p);
        s.solution.as_mut().unwrap().params.step *= 2.0;
        assert!(refused(&s).contains("dispersion bound"));
        let mut s = saved(&p);
        s.solution.as_mut().unwrap().params.dispersion *= 0.5;
        refused(&s);
        // Lengths that disagree.
        let mut s = saved(&p);
        s.solution.as_mut().unwrap().values.pop();
        refused(&s);
        let mut s = saved(&p);
        s.store.pop();
        refused(&s);
        // A problem whose derived constants or dynamics were changed.
        let mut s = saved(&p);
        s.problem.speed_bound *= 0.5;
        assert!(refused(&s).contains("problem"));
        let mut s = saved(&p);
        s.problem.dynamics = Dynamics::SingleIntegrator { dim: 2, max_speed: -1.0 };
        assert!(refused(&s).contains("problem"));
        // Settings out of range.
        let mut s = saved(&p);
        s.settings.theta = -1.0;
        refused(&s);
        // The untouched bytes still load.
        assert!(Planner::from_bytes(&forged(&base)).is_ok());
    }

    #[test]
    fn every_byte_flip_of_a_saved_planner_is_refused() {
        let p = solved(Dynamics::single_integrator(2, 1.0).unwrap(), Scheme::Nearest, 1000);
        let bytes = p.to_bytes();
        for i in (0..bytes.len()).step_by(bytes.len() / 300 + 1) {
            let mut bad = bytes.clone();
            bad[i] ^= 0x10;
            assert!(matches!(Planner::from_bytes(&bad), Err(Error::Corrupt(_))), "byte {i} flipped was accepted");
        }
    }
}
