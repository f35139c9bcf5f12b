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
/// the settings beside the problem, and the last status. Version 5: a grid of boxes may be
/// intersected with the prior ball (`GridBoxField::ball`). Version 6: the problem keeps the
/// disturbance's norm and the stopping bounds of `Problem::cannot_stop`.
const SAVED_FORMAT: &[u8; 8] = b"spplan\x00\x06";

/// The saved form of a planner.
#[derive(Serialize, Deserialize)]
struct Saved {
    problem: Problem,
    settings: PlannerSettings,
    seed: u64,
    sampler: Sampler,
    store: Vec<f64>,
    solution: Option<(EpochParams, Vec<f64>, f64, usize)>,
    epochs: usize,
    sweeps: usize,
    seconds: f64,
    status: Status,
}

impl Planner {
    /// Saves the planner (the work of an unfinished epoch is redone after loading; the result
    /// is the same).
    pub fn to_bytes(&self) -> Vec<u8> {
        let saved = Saved {
            problem: self.problem.clone(),
            settings: self.settings.clone(),
            seed: self.seed,
            sampler: self.sampler.clone(),
            store: self.store.clone(),
            solution: self.solution.as_ref().map(|s| (s.epoch.params, s.values.clone(), s.residual, s.graph_bytes)),
            epochs: self.epochs,
            sweeps: self.sweeps,
            seconds: self.seconds,
            status: self.status,
        };
        let mut bytes = SAVED_FORMAT.to_vec();
        bytes.extend(postcard::to_allocvec(&saved).expect("serialisable"));
        bytes
    }

    /// Restores a planner saved by [`Planner::to_bytes`].
    ///
    /// # Errors
    /// Bytes that are not a saved planner.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self> {
        let body = bytes.strip_prefix(SAVED_FORMAT.as_slice()).ok_or_else(|| {
            Error::Corrupt("not a planner saved in this format (saved by another version of safeplan, or not a planner)".into())
        })?;
        let saved: Saved = postcard::from_bytes(body).map_err(|e| Error::Corrupt(e.to_string()))?;
        let mut p = Planner {
            problem: saved.problem,
            settings: saved.settings,
            seed: saved.seed,
            sampler: saved.sampler,
            store: saved.store,
            solution: None,
            work: None,
            epochs: saved.epochs,
            sweeps: saved.sweeps,
            seconds: saved.seconds,
            status: saved.status,
            stats: Vec::new(),
        };
        if let Some((params, values, residual, graph_bytes)) = saved.solution {
            let dim = p.problem.state_dim();
            let n = params.samples;
            if values.len() != n || p.store.len() < n * dim {
                return Err(Error::Corrupt("solution and samples disagree".into()));
            }
            let epoch = Epoch::restore(&p.problem, &p.settings, params, &p.store);
            let rebuilt_at = p.settings.params_samples(n);
            p.solution = Some(Solution { epoch, values, residual, graph_bytes, graph: None, rebuilt_at });
        }
        Ok(p)
    }
}
