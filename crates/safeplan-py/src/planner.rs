//! `Planner` and `SolveReport`: the anytime game solver, with the GIL released during work,
//! Ctrl-C answered between chunks of about 50 ms, and pickling through the core's saved form.
//!
//! A `Planner` holds its solving state apart from what it can be read by: `solve` locks the
//! former for the whole call, and publishes a snapshot of the planner as of its last completed
//! epoch ([`Planner::snapshot`]) whenever an epoch completes. Every other method reads the
//! snapshot, so queries from other threads or from `solve`'s callback answer at once, from the
//! last completed epoch, and never wait for the solve.

use std::sync::{Arc, Mutex, MutexGuard, PoisonError, TryLockError};
use std::time::{Duration, Instant};

use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};
use safeplan_core::planner::{EpochParams, SolveReport};
use safeplan_core::planner::{OptionValue, Planner, PlannerSettings, Status, SAMPLES_WITHOUT_LIMIT};
use safeplan_core::sets::DisturbanceSet;
use safeplan_core::sim::rollout::{rollout, Starts};

use crate::convert::{py_float, py_float_sig, states, to_matrix, vector, VectorPair};
use crate::disturbance::PyDisturbanceBoxes;
use crate::dynamics::{dynamics_object, dynamics_of};
use crate::errors::{DimensionError, IntoPy, InvalidParameterError, PlannerBusyError};
use crate::geometry::{region_of, shape_object, PyWorld};
use crate::sim::{native_disturbance, not_native, sim_settings, PyRollout};
use pyo3::types::{PyBool, PyString};

/// Length of one piece of work between checks for Ctrl-C.
const SLICE: Duration = Duration::from_millis(50);
/// States evaluated between checks for Ctrl-C.
const QUERY_CHUNK: usize = 4096;
/// Least time between progress callbacks.
const CALLBACK_EVERY: Duration = Duration::from_millis(200);

/// What a call to :meth:`Planner.solve` achieved (also :attr:`Planner.report`).
///
/// Reports are returned by the planner and passed to ``solve``'s callback; they
/// cannot be constructed from Python. Counters are totals over the planner's life,
/// across calls to ``solve`` (and across pickling).
#[pyclass(module = "safeplan._core", name = "SolveReport", frozen, from_py_object)]
#[derive(Clone)]
pub struct PySolveReport {
    report: SolveReport,
}

#[pymethods]
impl PySolveReport {
    /// How the call ended (``"time_limit"`` in the progress reports of a callback:
    /// the work so far stopped at the end of a slice).
    ///
    /// ``"converged"``
    ///     All requested samples are in and their fixed point is solved.
    /// ``"time_limit"``
    ///     The time budget ran out first; calling ``solve`` again continues.
    /// ``"unreachable"``
    ///     Solved, but no sample outside the goal is guaranteed to reach it (the
    ///     capture basin holds only the goal).
    ///
    /// Running out of time is a status, not an error.
    #[getter]
    fn status(&self) -> &'static str {
        self.report.status.name()
    }

    /// Samples of the solution that queries read (the last completed epoch; 0 before).
    #[getter]
    fn samples(&self) -> usize {
        self.report.samples
    }

    /// Epochs completed so far, over all calls to ``solve``.
    #[getter]
    fn epochs(&self) -> usize {
        self.report.epochs
    }

    /// Value-iteration sweeps over all epochs (a one-pass Knuth solve counts as one).
    #[getter]
    fn sweeps(&self) -> usize {
        self.report.sweeps
    }

    /// Bellman residual ``max_i |B(T)_i - T_i|`` of the current solution, in seconds.
    ///
    /// 0 at the exact fixed point, which ``solver="knuth"`` reaches, and ``"sweeps"``
    /// too unless ``max_sweeps`` stops it; ``inf`` before the first epoch or if a
    /// sample's time would change between finite and infinite.
    #[getter]
    fn residual(&self) -> f64 {
        self.report.residual
    }

    /// Wall-clock seconds spent solving, over all calls.
    #[getter]
    fn seconds(&self) -> f64 {
        self.report.seconds
    }

    /// Bytes of the last completed epoch's successor graph (0 before the first).
    #[getter]
    fn graph_bytes(&self) -> usize {
        self.report.graph_bytes
    }

    /// ``graph_bytes / samples``, the graph's memory per sample (0.0 before the first epoch).
    ///
    /// Bounded by the shape of the game: with ``B = |U_n| * |D_n|`` branches per sample
    /// (inputs times disturbance extreme points), an unguarded ``"nearest"`` graph holds at
    /// most ``17 B + 5`` bytes per sample (``B + 1`` 4-byte offsets, at most one 4-byte
    /// candidate and one 8-byte goal-hit cost per branch, a bit per branch when patching,
    /// and the goal flag): 4.9 kB with the defaults' 32 inputs and 9 disturbance points,
    /// measured 2.9 kB on the default world; a guard of ``k`` (``nearest_candidates``)
    /// stores up to ``k`` candidates per branch. ``"igame"`` keeps every visible ball
    /// member, about 15 times more; ``"barycentric"`` up to ``d + 1`` weighted vertices
    /// per branch for a ``d``-dimensional state.
    #[getter]
    fn bytes_per_sample(&self) -> f64 {
        self.report.bytes_per_sample
    }

    fn __repr__(&self) -> String {
        let r = &self.report;
        format!(
            "SolveReport(status='{}', samples={}, epochs={}, sweeps={}, residual={}, seconds={}, graph_bytes={})",
            r.status.name(),
            r.samples,
            r.epochs,
            r.sweeps,
            py_float(r.residual),
            py_float_sig(r.seconds, 4),
            r.graph_bytes
        )
    }

    /// Pickle support: ``(_solve_report_from_bytes, (saved bytes,))``.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<crate::convert::Reduced<'py>> {
        let f = py.import("safeplan._core")?.getattr("_solve_report_from_bytes")?;
        Ok((f, (safeplan_core::integrity::seal_value(REPORT_FORMAT, &self.report),).into_pyobject(py)?))
    }
}

const REPORT_FORMAT: &[u8; 8] = b"spreport";

/// Rebuild a :class:`SolveReport` from the bytes of its ``__reduce__`` (unpickling).
///
/// Raises
/// ------
/// InvalidParameterError
///     ``data`` is not a report saved by this version of safeplan, or is damaged (its
///     checksum does not match).
#[pyfunction]
pub fn _solve_report_from_bytes(data: Vec<u8>) -> PyResult<PySolveReport> {
    Ok(PySolveReport { report: safeplan_core::integrity::open_value(REPORT_FORMAT, &data, "a solve report").py()? })
}

/// A Python value as the core's option parser reads it.
fn option_value(value: &Bound<'_, PyAny>) -> OptionValue {
    if value.is_none() {
        OptionValue::Absent
    } else if let Ok(b) = value.cast::<PyBool>() {
        OptionValue::Bool(b.is_true())
    } else if let Ok(text) = value.cast::<PyString>() {
        OptionValue::Text(text.to_string_lossy().into_owned())
    } else if let Ok(i) = value.extract::<i64>() {
        OptionValue::Int(i)
    } else if let Ok(f) = value.extract::<f64>() {
        OptionValue::Float(f)
    } else {
        OptionValue::Other(value.get_type().name().map_or_else(|_| "?".into(), |n| n.to_string()))
    }
}

/// Reads the keyword options into settings (the core parses each; unknown names are errors).
fn settings_from(options: Option<&Bound<'_, PyDict>>) -> PyResult<PlannerSettings> {
    let mut s = PlannerSettings::default();
    let Some(options) = options else { return Ok(s) };
    for (key, value) in options.iter() {
        let key: String = key.extract()?;
        s.set(&key, &option_value(&value)).py()?;
    }
    Ok(s)
}

/// The anytime solver of the time-optimal approach–evasion game.
///
/// The robot, driven by ``dynamics`` in ``world``, must reach ``goal`` in minimum time
/// while an unknown disturbance ``|d| <= disturbance_bound`` does its worst. The
/// planner samples free states in epochs of growing size (``initial_samples``, then
/// ``epoch_growth`` times more each epoch); for each epoch it bounds the samples'
/// dispersion ``zeta``, chooses the time step ``h`` (see ``theta``) and the
/// input set ``U_n``, builds the sampled game graph and solves its fixed point. The
/// queries (:meth:`time_to_goal`, :meth:`value`, :meth:`in_kernel`, :meth:`control`)
/// evaluate a one-step lookahead on the last *completed* epoch at any state, so they
/// are consistent at every moment.
///
/// Construction only validates; no work is done until :meth:`solve`.
///
/// Parameters
/// ----------
/// world : World
///     The workspace; its dimension must be the dynamics' position dimension.
/// dynamics : SingleIntegrator, LinearDynamics, Unicycle or DoubleIntegrator
///     The known part of the dynamics.
/// goal : Box, Ball, Polygon or Polyhedron
///     The goal region on the position coordinates, of the world's dimension; it must
///     have a free point. A ball goal needs a positive radius.
/// disturbance_bound : float, default 0.0, keyword-only
///     The bound ``r`` on the Euclidean norm of the disturbance ``d``, finite and
///     ``>= 0`` (length/s for the velocity disturbances of SingleIntegrator and
///     Unicycle, length/s² for DoubleIntegrator). It must be below the control
///     authority (``max_speed``, ``speed`` or ``max_accel``). ``None`` means 0 unless
///     ``disturbance`` is given.
/// disturbance : DisturbanceBoxes, optional, keyword-only
///     A state-dependent disturbance set ``D(x)`` (boxes on a grid of positions, e.g.
///     from :meth:`Estimator.disturbance_field`) in place of the ball
///     ``|d| <= disturbance_bound``; give one or the other. The robust maximum is taken
///     over the corners of the box at each sample's position.
/// seed : int, default 0, keyword-only
///     Seed of every random choice (sampler shift or draws): a seed reproduces a run
///     exactly. ``0 <= seed < 2**64``.
/// goal_lower, goal_upper : array_like, shape (state_dim - position_dim,), optional, keyword-only
///     Bounds the goal also puts on the state coordinates beyond the position (``inf`` /
///     ``-inf`` leave one free): a double integrator asked to arrive at rest gives
///     ``goal_lower=[-0.05, -0.05], goal_upper=[0.05, 0.05]`` on its velocity, a unicycle a
///     heading interval in ``[-π, π]``. The goal is then the region times this box. Give both
///     or neither.
/// **options
///     Settings of the algorithm, keyword-only, each with its default:
///
///     scheme : {"nearest", "igame", "barycentric"}, default "nearest"
///         The successor rule of the Bellman step; with both, a step that collides or
///         leaves the state box is worth ``inf``. ``"igame"`` is the paper's scheme:
///         the successor value is the minimum over the values of the samples in the
///         ball ``B(x + h f, ball_radius)`` around the step's end point that are
///         visible from it (a free straight line), states within ``M h + zeta`` of the
///         goal count as arrived (goal dilation, ``M`` the speed bound), the step
///         costs ``kappa = h - zeta`` (at least ``0.1 h``), and the value is the lower
///         value ``max_d min_u`` (the disturbance moves first). It is optimistic at practical
///         sample counts and kept to reproduce the paper. ``"nearest"`` takes the value
///         of the nearest visible sample (of the 4 nearest, the first the robot can
///         move to in a straight line), hits the goal exactly (a motion entering it at
///         fraction ``s`` costs ``s h``), costs ``kappa = h`` per step, and uses the
///         controller's order ``min_u max_d``, which the feedback actually guarantees;
///         it is the default, chosen by measurement (BENCHMARKS.md). With every scheme
///         an input whose motion could collide under *any* disturbance of the bound
///         (the convex hull the vertex motions sweep, not only the vertices) is
///         excluded. ``"barycentric"`` interpolates linearly on a simplex of samples
///         containing the successor (for 2-D states a triangle of the samples' Delaunay
///         triangulation; in other dimensions the Delaunay simplex of the successor's
///         ``8 d`` nearest samples, found by a small linear program), a successor being
///         unreachable if any stencil vertex is (a sound but conservative rule: its
///         capture basin can be much smaller than ``"nearest"``'s); where no simplex
///         contains the successor, or a vertex is out of sight, as ``"nearest"``.
///     solver : {"auto", "knuth", "sweeps"}, default "auto"
///         How each epoch's fixed point is computed: ``"knuth"``, Knuth's
///         generalisation of Dijkstra's algorithm (exact, one pass, the guarded
///         ``"nearest"`` included; not for ``"barycentric"``); ``"sweeps"``, parallel
///         Jacobi value-iteration sweeps from ``T = inf`` until nothing changes or
///         ``max_sweeps`` is reached (for interpolation: from the max-vertex rule's
///         exact solution, down to the fixed point);
///         ``"auto"``, Knuth where it applies, else sweeps. They reach the same fixed
///         point.
///     sampler : {"halton", "uniform"}, default "halton"
///         How states are drawn: a randomly shifted Halton sequence (low dispersion)
///         or independent uniform draws (the paper's). Draws in collision are
///         rejected.
///     theta : float, default 0.5
///         Time-step exponent ``theta > 0`` in ``h = (L / v) (zeta / L) ** (1 / (1 + theta))``,
///         with ``L`` the workspace's largest side and ``v`` the position's speed under
///         full control: the paper's ``h = zeta ** (1 / (1 + theta))`` made independent of
///         the unit of length (the two agree on a unit workspace at unit speed). The
///         paper's 1 gives a square root; 0.5, measured more accurate on B2 and B3, the
///         power 2/3.
///     initial_samples : int, default 1000
///         Samples of the first epoch, ``>= 10``.
///     epoch_growth : float, default 1.5
///         Factor by which each epoch grows the sample set, finite and ``>= 1.001``.
///     rebuild_growth : float, default 1.0
///         With ``"nearest"``, rebuild the successor graph (new dispersion bound, time
///         step and inputs) only when the samples have grown by this factor since the last
///         rebuild, and patch the previous graph in the epochs between (only the branches
///         a new sample may have become the nearest of are re-targeted). ``1.0`` rebuilds
///         every epoch: patched epochs are 2–3 times cheaper but keep the time step, and at
///         equal solve time rebuilding was measured more accurate (BENCHMARKS.md).
///     nearest_candidates : int or None, default None
///         With ``"nearest"``, how many nearest samples visible from a successor point guard
///         its value: the successor is worth the largest value of these samples (of those in
///         the capture basin, see ``guard_veto``). ``None`` picks by the state's dimension: 1
///         (the nearest alone) for 2-D states, 2 above (1 with ``rebuild_growth > 1``, which
///         patches the nearest sample alone). The largest value, not the nearest sample's:
///         with the nearest's the 3-D unicycle's values were optimistic and stopped improving
///         with more samples; with the largest they are conservative, and 2 guards were twice
///         as accurate as 3. In 2-D the nearest sample's value is already conservative, and a
///         guard only adds to its error (BENCHMARKS.md). In
///         ``[1, 64]``; above 1 it needs ``rebuild_growth = 1``.
///     guard_veto : {"nearest", "any"}, default "nearest"
///         With a guard (``nearest_candidates > 1``), which guards make a successor
///         unreachable: ``"nearest"``, the nearest visible sample alone (the guards outside
///         the capture basin are then left out of the max), or ``"any"``, any of them. A veto
///         by any guard erodes the capture basin by a guard's radius on every step: it called
///         16–20 % of the 3-D unicycle's and 19–20 % of the 4-D double integrator's reachable
///         states unreachable at every sample count. Certificates are checked one step
///         further at every query, and with the nearest's veto the adversary suite found no
///         failure (10 400 certified runs per system), the double integrator's kernels grew
///         from 0.60 and 0.42 to 0.74 and 0.69 of the free states, and the false negatives
///         fell to 7–9 % (3-D) and 14 % (4-D) (BENCHMARKS.md, "The nearest guard's veto").
///         Solved by two of Knuth's passes (the basin, then the values inside it), so not
///         with ``solver="sweeps"``.
///     cell_radius : float or None, default None
///         With ``"nearest"`` or ``"barycentric"`` (and ``rebuild_growth = 1``), the radius
///         of each sample's cell probes, in dispersion bounds, in ``[0, 1]``: a sample's
///         input must be certified not only from the sample but from the ``2 N`` states this
///         far from it along each axis of the state metric (``N`` the state's dimension), the
///         same input from all of them, so that a sample's time holds for the states around
///         it that queries and closed loops reach. ``0`` turns the probes off. ``None`` picks
///         by the state's dimension: 0.15 for 3-D states, 0 otherwise (and 0 with ``steering``).
///         Without probes a slow unicycle between a wall and the goal lost 85 of 5 200
///         certified runs to the
///         adversaries (the capture basin was a sliver there, thinner than the sample spacing);
///         with them none, for a kernel 12 % smaller and a solve about twice as long. In 2-D
///         and 4-D no certified run has failed without them, and on the 4-D double integrator
///         they cut the kernel from 0.74 to 0.29 of the free states (BENCHMARKS.md, "Cell
///         probes").
///     steering : bool or None, default None
///         With ``"nearest"`` (no guard, no cell probes, ``rebuild_growth = 1``): whether a
///         successor is worth, instead of its nearest visible sample's time, the larger of that
///         time and the least over its 4 nearest visible samples of the sample's time plus the
///         time to steer to it in a straight line against every disturbance of the set. The
///         capture basin is the nearest rule's. Only for a control that sets the state's
///         velocity and can hold the robot still (:class:`SingleIntegrator`,
///         :class:`LinearDynamics` with ``A = 0``, ``B`` of full row rank and a drift the
///         control can stem); ``None`` turns it on there. With the nearest sample's time alone
///         the minimum over the inputs seeks the successors whose nearest sample lies a little
///         nearer the goal, and where the disturbance set is small nothing offsets it:
///         certified times came out below the true minimum and were exceeded by up to 12 % in
///         closed loop; the margins raise them (BENCHMARKS.md, "Steering margins"). They never
///         lower the nearest sample's time: taking the least alone let samples behind the
///         nearest one lend times the robot could not reach near obstacles, and flights took up
///         to 13.8 times their claim (``benches/steering_claims.py``).
///     step_levels : int or None, default None
///         With ``"nearest"`` (no steering, ``rebuild_growth = 1``): how many step lengths
///         ``h, 2h, ..., 2**(step_levels - 1) h`` a branch may hold its input for, in
///         ``[1, 4]``. Each input of ``U_n`` is tried at each length, its step cost the
///         length held; :meth:`control_steps` says how long the feedback holds the input
///         it chose. ``None`` picks by the state's dimension: 3 for 3-D states, 1 otherwise.
///         Beyond 2-D the error is mostly the successor rule's conservative bias, paid once
///         per step, and the capture basin erodes by about a sample spacing per step near
///         barriers: longer steps pay both less often, and the short step remains where long
///         ones die near walls. On the 3-D unicycle three levels cut the mean error against
///         hj-reachability from 0.034 to 0.009 s at 16 000 samples; in 4-D the double
///         integrator's long holds die against its speed box (BENCHMARKS.md, "Step levels").
///     min_inputs : int, default 8
///         Fewest inputs in ``U_n``, ``>= 2``.
///     max_inputs : int, default 32
///         Most inputs in ``U_n``, ``min_inputs <= max_inputs <= 4096``. In between,
///         ``|U_n|`` is ``4 ln n`` rounded down to a power of two (evenly spread nested
///         directions) at ``n`` samples.
///     disturbance_directions : int, default 8
///         Vertices of the regular polygon circumscribing the disturbance disc over
///         which the robust maximum is taken (2-D disturbances; in other dimensions
///         the bounding cube's corners are used), in ``[3, 256]``.
///     probes_per_sample : float, default 16.0
///         Dispersion probes per sample for the bound ``zeta``, finite and ``> 0``.
///     max_probes : int, default 2_000_000
///         Cap on the dispersion probes, in ``[100, 100_000_000]`` (the probes of an
///         epoch are one piece of work, which Ctrl-C does not interrupt).
///     max_sweeps : int, default 100_000
///         Sweeps per epoch before ``solver="sweeps"`` stops short of convergence,
///         ``>= 1``.
///
/// Raises
/// ------
/// InvalidParameterError
///     An unknown option name (the message lists the known ones); an option of the
///     wrong type or out of its range; an unknown scheme, solver or sampler name;
///     ``disturbance_bound`` negative or not finite; ``dynamics`` or ``goal`` not of
///     the classes above; a ball goal of radius 0.
/// DimensionError
///     The dynamics' position dimension or the goal's dimension differs from the
///     world's.
/// InvalidProblemError
///     The goal lies outside the workspace or has no free point (it is inside
///     obstacles grown by the robot radius), or ``disturbance_bound`` is at least the
///     control authority, so that the goal cannot be guaranteed from anywhere.
/// TypeError
///     ``world`` is not a :class:`World`.
/// OverflowError
///     ``seed`` is negative or ``>= 2**64``.
///
/// Notes
/// -----
/// The long calls release the GIL and check for Ctrl-C between pieces of work of about
/// 50 ms (``solve``) or 4096 states (the queries); the queries use every core.
///
/// The planner can be read at any moment, from any thread: while ``solve`` runs (in
/// another thread, or from its callback), every query, property, :meth:`rollout`,
/// :meth:`derive` and pickling reads the last completed epoch, as they do between
/// solves, and answers without waiting for the solve (the solve publishes each epoch as
/// it completes; a query already running finishes on the epoch it began with). Before
/// the first epoch completes, the queries raise ``NotFittedError`` as on a planner never
/// solved. One solve at a time: ``solve`` while another ``solve`` of the same planner
/// runs (in another thread, or from the callback) raises :class:`PlannerBusyError`.
///
/// Pickling saves the problem, the settings, the seed, the samples and the last
/// completed solution; an epoch in progress is redone after loading, with the same
/// result (pickled during a solve, the planner is saved as it was when its epoch in
/// progress began).
///
/// Examples
/// --------
/// >>> import numpy as np
/// >>> import safeplan as sp
/// >>> world = sp.World(lower=[0, 0], upper=[1, 1],
/// ...                  obstacles=[sp.Box(lower=[0.4, -0.1], upper=[0.6, 0.7])])
/// >>> goal = sp.Ball(center=[0.8, 0.8], radius=0.1)
/// >>> planner = sp.Planner(world, sp.SingleIntegrator(dim=2, max_speed=1.0), goal,
/// ...                      disturbance_bound=0.3, seed=0, scheme="nearest")
/// >>> planner.solve(max_samples=2000, time_limit_secs=30.0).status
/// 'converged'
/// >>> planner.solve(max_samples=4000, time_limit_secs=30.0).samples  # continues
/// 4000
/// >>> t = planner.time_to_goal([0.1, 0.1])  # one state: a float, in seconds
/// >>> bool(1.4 < t < 3.0)
/// True
/// >>> planner.in_kernel(np.array([[0.1, 0.1], [0.5, 0.5]]))  # (0.5, 0.5) is in the wall
/// array([ True, False])
/// >>> planner.control([0.1, 0.1]).shape
/// (2,)
/// >>> import pickle
/// >>> pickle.loads(pickle.dumps(planner)).time_to_goal([0.1, 0.1]) == t
/// True
#[pyclass(module = "safeplan._core", name = "Planner", frozen)]
pub struct PyPlanner {
    /// The solving state, locked by `solve` for the whole call (never waited for: a second
    /// `solve` is refused, everything else reads `readable`).
    solver: Mutex<Planner>,
    /// What every other method reads, locked only to clone or replace it.
    readable: Mutex<Readable>,
}

/// The planner as of its last completed epoch and the report of the latest slice of work.
struct Readable {
    planner: Arc<Planner>,
    report: SolveReport,
}

/// Locks `m`; a panic while it was held (none is expected) leaves data that is still whole.
fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

impl PyPlanner {
    fn from_planner(planner: Planner) -> Self {
        let readable = Readable { report: planner.report(), planner: Arc::new(planner.snapshot()) };
        PyPlanner { solver: Mutex::new(planner), readable: Mutex::new(readable) }
    }

    /// The planner as of its last completed epoch, for reading (shared, never waited for long).
    pub(crate) fn view(&self) -> Arc<Planner> {
        Arc::clone(&lock(&self.readable).planner)
    }

    /// Publishes `solver`'s state to the readers: its report, and a new snapshot if an epoch
    /// completed since the last one.
    fn publish(&self, py: Python<'_>, solver: &Planner) {
        let report = solver.report();
        let stale = lock(&self.readable).planner.report().epochs != report.epochs;
        let snapshot = stale.then(|| Arc::new(py.detach(|| solver.snapshot())));
        let old = {
            let mut readable = lock(&self.readable);
            readable.report = report;
            snapshot.map(|s| std::mem::replace(&mut readable.planner, s))
        };
        // The old snapshot (maybe the last owner of an epoch's index) is freed unlocked.
        drop(old);
    }

    /// The whole planner, epoch in progress included, if no solve holds it; else its snapshot.
    fn with_planner<R>(&self, f: impl FnOnce(&Planner) -> R) -> R {
        match self.solver.try_lock() {
            Ok(solver) => f(&solver),
            Err(TryLockError::Poisoned(e)) => f(&e.into_inner()),
            Err(TryLockError::WouldBlock) => f(&self.view()),
        }
    }

    fn evaluate<'py, T: Send>(
        &self,
        py: Python<'py>,
        obj: &Bound<'py, PyAny>,
        f: impl Fn(&Planner, &[f64]) -> safeplan_core::Result<Vec<T>> + Sync,
    ) -> PyResult<(Vec<T>, bool)> {
        // One snapshot for the whole call: its chunks read the same epoch.
        let view = self.view();
        let inner = &*view;
        let dim = inner.problem().state_dim();
        let (data, _, single) = states(obj, "states", dim)?;
        let mut out = Vec::with_capacity(data.len() / dim);
        for chunk in data.chunks(QUERY_CHUNK * dim) {
            out.extend(py.detach(|| f(inner, chunk)).py()?);
            py.check_signals()?;
        }
        if data.is_empty() {
            f(inner, &[]).py()?;
        }
        Ok((out, single))
    }

    fn params(&self) -> Option<EpochParams> {
        self.view().params().copied()
    }

    /// The slices of `solve`: epochs run with the GIL released, each completed one published,
    /// reported to the callback and to `watch`, and Ctrl-C answered between slices.
    #[allow(clippy::too_many_arguments)]
    fn solve_slices(
        &self,
        py: Python<'_>,
        solver: &mut Planner,
        max: usize,
        end: Option<Instant>,
        callback: Option<&Bound<'_, PyAny>>,
        until: Option<&Bound<'_, PyAny>>,
        last_callback: &mut Instant,
        watch: &mut SolveWatch<'_>,
    ) -> PyResult<PySolveReport> {
        let mut epochs_seen = self.view().epoch_stats().len();
        loop {
            let slice = Instant::now() + SLICE;
            let slice = end.map_or(slice, |e| e.min(slice));
            let inner = &mut *solver;
            // One epoch at most per slice: the log, the bar and `until` see every epoch.
            let result = py.detach(|| inner.solve_one_epoch(max, Some(slice), &|| false));
            // Published before the callback, on every way out: readers see each completed epoch.
            self.publish(py, solver);
            let report = result.py()?;
            let mut finished = report.status != Status::TimeLimit || end.is_some_and(|e| Instant::now() >= e);
            watch.update(&report)?;
            // The condition can only change when an epoch completes (queries read the last one).
            let epochs = self.view().epoch_stats().len();
            if let Some(stop) = until {
                if epochs > epochs_seen && !finished {
                    finished = stop.call1((PySolveReport { report },))?.is_truthy()?;
                }
            }
            epochs_seen = epochs;
            if let Some(cb) = callback {
                if finished || last_callback.elapsed() >= CALLBACK_EVERY {
                    cb.call1((PySolveReport { report },))?;
                    *last_callback = Instant::now();
                }
            }
            if finished {
                return Ok(PySolveReport { report });
            }
            py.check_signals()?;
        }
    }
}

/// What `solve` shows besides its callback: a tqdm bar over the samples (`progress=True`) and
/// an INFO record on the `safeplan` logger per completed epoch.
struct SolveWatch<'py> {
    bar: Option<Bound<'py, PyAny>>,
    logger: Option<Bound<'py, PyAny>>,
    epochs: usize,
}

impl<'py> SolveWatch<'py> {
    fn new(py: Python<'py>, progress: bool, total: Option<usize>) -> PyResult<Self> {
        let logger = py.import("logging")?.call_method1("getLogger", ("safeplan",))?;
        // `isEnabledFor(logging.INFO)`: no record is built for a logger that drops it.
        let logger = logger.call_method1("isEnabledFor", (20,))?.is_truthy()?.then_some(logger);
        let bar = if progress {
            let kwargs = PyDict::new(py);
            kwargs.set_item("total", total)?;
            kwargs.set_item("unit", "samples")?;
            kwargs.set_item("desc", "solve")?;
            kwargs.set_item("leave", false)?;
            Some(py.import("tqdm.auto")?.getattr("tqdm")?.call((), Some(&kwargs))?)
        } else {
            None
        };
        Ok(SolveWatch { bar, logger, epochs: 0 })
    }

    fn update(&mut self, report: &SolveReport) -> PyResult<()> {
        if let Some(bar) = &self.bar {
            bar.setattr("n", report.samples)?;
            bar.call_method1("set_postfix_str", (format!("epoch {}, {}", report.epochs, report.status.name()),))?;
            bar.call_method0("refresh")?;
        }
        if report.epochs > self.epochs {
            self.epochs = report.epochs;
            if let Some(logger) = &self.logger {
                logger.call_method1(
                    "info",
                    ("epoch %d: %d samples, %.3f s in all, status %s", report.epochs, report.samples, report.seconds, report.status.name()),
                )?;
            }
        }
        Ok(())
    }

    fn close(&self) -> PyResult<()> {
        if let Some(bar) = &self.bar {
            bar.call_method0("close")?;
        }
        Ok(())
    }
}

/// Bounds of a goal box: a 1-D sequence of real numbers, infinities allowed.
fn bounds(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<f64>> {
    let v: Vec<f64> = obj.extract().map_err(|_| DimensionError::new_err(format!("{name} must be a 1-D sequence of numbers")))?;
    Ok(v)
}

fn scalar_or_array<'py>(py: Python<'py>, v: Vec<f64>, single: bool) -> PyResult<Bound<'py, PyAny>> {
    if single {
        Ok(v[0].into_pyobject(py)?.into_any())
    } else {
        Ok(PyArray1::from_vec(py, v).into_any())
    }
}

#[pymethods]
impl PyPlanner {
    #[new]
    #[pyo3(signature = (world, dynamics, goal, *, disturbance_bound = None, disturbance = None, seed = 0, goal_lower = None, goal_upper = None, **options))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        world: PyRef<'_, PyWorld>,
        dynamics: &Bound<'_, PyAny>,
        goal: &Bound<'_, PyAny>,
        #[pyo3(from_py_with = crate::convert::optional_real)] disturbance_bound: Option<f64>,
        disturbance: Option<PyRef<'_, PyDisturbanceBoxes>>,
        seed: u64,
        goal_lower: Option<&Bound<'_, PyAny>>,
        goal_upper: Option<&Bound<'_, PyAny>>,
        options: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let settings = settings_from(options)?;
        let dynamics = dynamics_of(dynamics)?;
        let goal = region_of(goal, "goal")?;
        let disturbance = match (disturbance_bound, disturbance) {
            (Some(_), Some(_)) => {
                return Err(InvalidParameterError::new_err("give disturbance_bound or disturbance, not both"));
            }
            (None, Some(boxes)) => boxes.set_for(settings.disturbance_directions),
            (r, None) => DisturbanceSet::Ball { radius: r.unwrap_or(0.0), directions: settings.disturbance_directions },
        };
        let mut planner = Planner::new(world.world.clone(), dynamics, goal, disturbance, settings, seed).py()?;
        match (goal_lower, goal_upper) {
            (None, None) => {}
            (Some(lo), Some(hi)) => planner = planner.with_goal_box(bounds(lo, "goal_lower")?, bounds(hi, "goal_upper")?).py()?,
            _ => return Err(InvalidParameterError::new_err("give goal_lower and goal_upper together")),
        }
        Ok(PyPlanner::from_planner(planner))
    }

    /// The goal's bounds on the state coordinates beyond the position, ``(lower, upper)``, or
    /// ``None`` when the goal is a region of positions only.
    #[getter]
    fn goal_bounds<'py>(&self, py: Python<'py>) -> Option<VectorPair<'py>> {
        let view = self.view();
        let b = view.problem().goal_box.as_ref()?;
        Some((PyArray1::from_vec(py, b.lower.clone()), PyArray1::from_vec(py, b.upper.clone())))
    }

    /// Grow the samples in epochs and solve each epoch's game, within the budgets.
    ///
    /// Resumable (anytime): a later call continues where the last stopped, keeping the
    /// samples and the work of an unfinished epoch, so two calls give the same result
    /// as one longer call. The queries read the last completed epoch throughout.
    ///
    /// Parameters
    /// ----------
    /// max_samples : int, optional
    ///     Total sample budget, ``> 0``: epochs stop growing at this size. An epoch
    ///     left unfinished by an earlier call is finished first, even if it is larger
    ///     than the budget; otherwise a budget at or below the current solution's size
    ///     returns at once. Samples are never removed. Without a budget the samples
    ///     grow until the time runs out (up to ``2**26``), and the status is
    ///     ``"time_limit"``.
    /// time_limit_secs : float, optional
    ///     Wall-clock budget of this call in seconds, finite and ``>= 0``; a budget
    ///     longer than the system clock can count (about ``9e18`` s) is no limit.
    /// callback : callable, optional
    ///     Called as ``callback(report)`` with a :class:`SolveReport` about every
    ///     0.2 s (between pieces of work of about 50 ms, once at least 0.2 s have
    ///     passed since the call began or since the last callback) and once at the end
    ///     with the returned report, in the calling thread with the GIL held. It may
    ///     query the planner (which reads the last completed epoch, as queries from
    ///     other threads do) but not solve it (:class:`PlannerBusyError`); an exception
    ///     it raises stops the solve and propagates, keeping the work done.
    /// progress : bool, default False
    ///     Show a tqdm bar of the samples solved, with the epoch and the status.
    ///     Independently, each completed epoch is logged at ``INFO`` on the
    ///     ``logging.getLogger("safeplan")`` logger (samples, seconds, status).
    /// until : callable, optional
    ///     A termination condition, as in OMPL: called as ``until(report)`` after each
    ///     epoch that completes before the budgets are spent (in the calling thread, with
    ///     the GIL held; it may query the planner, which then reads that epoch); a true
    ///     result ends the call there, with that report (``status`` ``"time_limit"`` while
    ///     samples remain). For example ``until=lambda r: planner.in_kernel(start)``
    ///     stops once ``start`` is certified. An exception it raises stops the solve and
    ///     propagates, keeping the work done.
    ///
    /// Returns
    /// -------
    /// SolveReport
    ///     The state after the call; ``status`` is ``"time_limit"`` when the time ran
    ///     out before ``max_samples`` were solved.
    ///
    /// Raises
    /// ------
    /// InvalidParameterError
    ///     Neither ``max_samples`` nor ``time_limit_secs`` is given, ``max_samples``
    ///     is 0, ``time_limit_secs`` is negative or not finite, or ``callback`` or
    ///     ``until`` is not callable.
    /// InvalidProblemError
    ///     The free space is too small to sample (almost every state collides).
    /// PlannerBusyError
    ///     This planner is already solving, in another thread or in the call whose
    ///     callback this is: one solve at a time (queries may run meanwhile).
    /// MemoryError
    ///     An epoch's successor graph exceeds ``2**31`` entries.
    /// KeyboardInterrupt
    ///     Ctrl-C, within about 50 ms. The work done so far is kept: the planner
    ///     stays usable and a new call continues.
    /// OverflowError
    ///     ``max_samples`` is negative.
    ///
    /// Examples
    /// --------
    /// >>> import safeplan as sp
    /// >>> world = sp.World(lower=[0, 0], upper=[1, 1])
    /// >>> planner = sp.Planner(world, sp.SingleIntegrator(), sp.Ball([0.8, 0.8], 0.1))
    /// >>> seen = []
    /// >>> report = planner.solve(max_samples=1500, callback=seen.append)
    /// >>> report.status, report.samples, report.epochs
    /// ('converged', 1500, 2)
    /// >>> seen[-1].samples
    /// 1500
    #[pyo3(signature = (max_samples = None, time_limit_secs = None, callback = None, progress = false, until = None))]
    fn solve(
        &self,
        py: Python<'_>,
        max_samples: Option<usize>,
        #[pyo3(from_py_with = crate::convert::optional_real)] time_limit_secs: Option<f64>,
        callback: Option<Bound<'_, PyAny>>,
        progress: bool,
        until: Option<Bound<'_, PyAny>>,
    ) -> PyResult<PySolveReport> {
        if let Some(t) = time_limit_secs {
            if !(t.is_finite() && t >= 0.0) {
                return Err(InvalidParameterError::new_err(format!("time_limit_secs must be finite and ≥ 0, got {t}")));
            }
        }
        let max = match (max_samples, time_limit_secs) {
            (None, None) => return Err(InvalidParameterError::new_err("give max_samples, time_limit_secs or both")),
            (Some(0), _) => return Err(InvalidParameterError::new_err("max_samples must be positive")),
            (Some(n), _) => n,
            (None, Some(_)) => SAMPLES_WITHOUT_LIMIT,
        };
        for (name, f) in [("callback", &callback), ("until", &until)] {
            if f.as_ref().is_some_and(|f| !f.is_callable()) {
                return Err(InvalidParameterError::new_err(format!("{name} must be callable")));
            }
        }
        let mut solver = match self.solver.try_lock() {
            Ok(solver) => solver,
            Err(TryLockError::Poisoned(e)) => e.into_inner(),
            Err(TryLockError::WouldBlock) => {
                return Err(PlannerBusyError::new_err(
                    "this planner is already solving (in another thread, or this is a call from its solve's callback): one solve at a time",
                ));
            }
        };
        // A budget beyond what a clock can hold (about 5.8e11 years for `Duration`, less for an
        // `Instant` on some platforms) is no limit at all: saturate instead of panicking.
        let end = time_limit_secs.and_then(deadline_after);
        let mut last_callback = Instant::now();
        let mut watch = SolveWatch::new(py, progress, (max != SAMPLES_WITHOUT_LIMIT).then_some(max))?;
        let outcome = self.solve_slices(py, &mut solver, max, end, callback.as_ref(), until.as_ref(), &mut last_callback, &mut watch);
        watch.close()?;
        outcome
    }

    /// Guaranteed time to reach the goal from each state, in seconds.
    ///
    /// The one-step lookahead on the last completed epoch, with the scheme's successor
    /// rule and order (``max_d min_u`` for ``"igame"``, ``min_u max_d`` for
    /// ``"nearest"``): 0 in the goal (for ``"igame"``, within the goal dilation
    /// ``M h + zeta``), ``inf`` outside the capture basin, in collision or outside the
    /// state box. Periodic coordinates (a unicycle's heading) are wrapped first.
    ///
    /// Parameters
    /// ----------
    /// states : array_like, shape (m, state_dim) or (state_dim,)
    ///     States, one per row, or one state.
    ///
    /// Returns
    /// -------
    /// numpy.ndarray of float64, shape (m,), or float
    ///     The times; a Python ``float`` for a single state of shape ``(state_dim,)``.
    ///
    /// Raises
    /// ------
    /// NotFittedError
    ///     No epoch has completed yet: call :meth:`solve` first.
    /// DimensionError
    ///     ``states`` is not of shape ``(m, state_dim)`` or ``(state_dim,)``.
    /// InvalidParameterError
    ///     ``states`` holds a value that is not a finite number.
    /// KeyboardInterrupt
    ///     Ctrl-C, checked every 4096 states.
    ///
    /// Notes
    /// -----
    /// What a finite time certifies: from ``x``, the robust feedback (:meth:`control`, applied
    /// with the held-input rule of :class:`HoldRule` at a control period of at most
    /// :attr:`step_secs`, as :meth:`rollout` does) reaches the goal within about ``T`` seconds
    /// without touching an obstacle (with the world's robot radius) or leaving the state box,
    /// whatever the disturbance does inside the planner's set, if the model ``g`` is exact. It is
    /// the value of the sampled game, not a proof: between samples the values of the nearest
    /// samples stand in (guarded beyond 2-D), and the robust input is checked one step further
    /// (each end state of its motion under the set's extreme points and edge midpoints that does
    /// not reach the goal must certify an input of its own, else the next input is tried), so
    /// the claim converges with the samples; flown times can exceed ``T`` by some percent. The
    /// measured evidence (certified starts flown
    /// against constant, switching, obstacle-seeking and gradient adversaries; accuracy against
    /// grid solvers) is in the README's "What a certificate means" and BENCHMARKS.md. Cell
    /// probes (``cell_radius``, on by default for 3-D states) removed the one failure found,
    /// a slower unicycle at the basin's edge; check a new system against :func:`adversaries`
    /// with :func:`monte_carlo` before relying on it.
    fn time_to_goal<'py>(&self, py: Python<'py>, states: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        let (v, single) = self.evaluate(py, states, |p, s| p.time_to_goal(s))?;
        scalar_or_array(py, v, single)
    }

    /// Kruzkov value ``1 - exp(-T)`` of the time to goal ``T`` at each state.
    ///
    /// A bounded form of :meth:`time_to_goal`: 0 in the goal, 1 outside the capture
    /// basin.
    ///
    /// Parameters
    /// ----------
    /// states : array_like, shape (m, state_dim) or (state_dim,)
    ///     States, one per row, or one state.
    ///
    /// Returns
    /// -------
    /// numpy.ndarray of float64, shape (m,), or float
    ///     Values in ``[0, 1]``; a Python ``float`` for a single state of shape
    ///     ``(state_dim,)``.
    ///
    /// Raises
    /// ------
    /// NotFittedError
    ///     No epoch has completed yet: call :meth:`solve` first.
    /// DimensionError
    ///     ``states`` is not of shape ``(m, state_dim)`` or ``(state_dim,)``.
    /// InvalidParameterError
    ///     ``states`` holds a value that is not a finite number.
    /// KeyboardInterrupt
    ///     Ctrl-C, checked every 4096 states.
    fn value<'py>(&self, py: Python<'py>, states: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        let (v, single) = self.evaluate(py, states, |p, s| p.time_to_goal(s))?;
        scalar_or_array(py, v.into_iter().map(|t| -(-t).exp_m1()).collect(), single)
    }

    /// Whether each state lies in the capture basin (a finite guaranteed time to goal).
    ///
    /// Parameters
    /// ----------
    /// states : array_like, shape (m, state_dim) or (state_dim,)
    ///     States, one per row, or one state.
    ///
    /// Returns
    /// -------
    /// numpy.ndarray of bool, shape (m,), or bool
    ///     ``isfinite(time_to_goal(states))``; a Python ``bool`` for a single state of
    ///     shape ``(state_dim,)``.
    ///
    /// Raises
    /// ------
    /// NotFittedError
    ///     No epoch has completed yet: call :meth:`solve` first.
    /// DimensionError
    ///     ``states`` is not of shape ``(m, state_dim)`` or ``(state_dim,)``.
    /// InvalidParameterError
    ///     ``states`` holds a value that is not a finite number.
    /// KeyboardInterrupt
    ///     Ctrl-C, checked every 4096 states.
    ///
    /// Notes
    /// -----
    /// The capture basin is the set of states with a finite :meth:`time_to_goal`; see there for
    /// what that certifies and how far the claim was measured to hold.
    fn in_kernel<'py>(&self, py: Python<'py>, states: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        let (v, single) = self.evaluate(py, states, |p, s| p.time_to_goal(s))?;
        if single {
            return Ok(pyo3::types::PyBool::new(py, v[0].is_finite()).to_owned().into_any());
        }
        Ok(PyArray1::from_vec(py, v.into_iter().map(f64::is_finite).collect::<Vec<bool>>()).into_any())
    }

    /// Why ``state`` is not certified, in one sentence, or ``None`` if it is.
    ///
    /// Not a free state; no input of :attr:`inputs` whose every branch (under the extreme
    /// points of the disturbance set) stays free and ends at a certified state, with how many
    /// inputs have a motion that collides or leaves the state box, end where the robot cannot
    /// stop or turn away before a barrier, or lead outside the capture basin; or inputs that the
    /// one-step lookahead certifies but the check one step further refuses (the capture basin's
    /// edge).
    ///
    /// Parameters
    /// ----------
    /// state : array_like, shape (state_dim,)
    ///
    /// Returns
    /// -------
    /// str or None
    ///
    /// Raises
    /// ------
    /// NotFittedError
    ///     No epoch has completed yet.
    /// DimensionError
    ///     ``state`` is not of shape ``(state_dim,)``.
    /// InvalidParameterError
    ///     ``state`` holds a value that is not a finite number.
    fn why_uncertified(&self, py: Python<'_>, state: &Bound<'_, PyAny>) -> PyResult<Option<String>> {
        let view = self.view();
        let x = vector(state, "state", Some(view.problem().state_dim()))?;
        let inner = &*view;
        py.detach(|| inner.why_uncertified(&x)).py()
    }

    /// The robust feedback control at each state.
    ///
    /// The input of ``U_n`` (:attr:`inputs`) minimising the worst case over the
    /// disturbances of the one-step lookahead (``min_u max_d``, for both schemes);
    /// ties go to fewer unreachable branches, then the lower mean, then the lower value
    /// without disturbance. For ``"nearest"`` and ``"barycentric"`` it is the first input in
    /// that order whose certificate passes the check one step further (see
    /// :meth:`time_to_goal`). Hold it for at most its step (:meth:`control_steps`).
    /// Outside the capture basin the control is a best effort, not a guarantee.
    ///
    /// Parameters
    /// ----------
    /// states : array_like, shape (m, state_dim) or (state_dim,)
    ///     States, one per row, or one state.
    ///
    /// Returns
    /// -------
    /// numpy.ndarray of float64, shape (m, control_dim) or (control_dim,)
    ///     One control per state; shape ``(control_dim,)`` for a single state of shape
    ///     ``(state_dim,)``.
    ///
    /// Raises
    /// ------
    /// NotFittedError
    ///     No epoch has completed yet: call :meth:`solve` first.
    /// DimensionError
    ///     ``states`` is not of shape ``(m, state_dim)`` or ``(state_dim,)``.
    /// InvalidParameterError
    ///     ``states`` holds a value that is not a finite number.
    /// KeyboardInterrupt
    ///     Ctrl-C, checked every 4096 states.
    ///
    /// Notes
    /// -----
    /// The input is certified for its step (:meth:`control_steps`) from ``x`` (against every
    /// disturbance of the set) only where :meth:`time_to_goal` is finite; elsewhere it is the
    /// input with the fewest unreachable outcomes, with no guarantee. Applied more often than
    /// once per step, hold the last certified input where a state certifies none
    /// (:class:`HoldRule`).
    fn control<'py>(&self, py: Python<'py>, states: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        let m = self.view().problem().dynamics.control_dim();
        let (v, single) = self.evaluate(py, states, |p, s| p.control(s))?;
        if single {
            return Ok(PyArray1::from_vec(py, v).into_any());
        }
        Ok(to_matrix(py, v, m)?.into_any())
    }

    /// How long :meth:`control` holds its input at each state, seconds.
    ///
    /// The step of the chosen input's level: :attr:`step_secs` with one step level, one of
    /// ``step_secs * 2**k`` with ``step_levels`` (an input is certified for its own step). A
    /// closed loop driven from Python passes it to :meth:`HoldRule.apply`.
    ///
    /// Parameters
    /// ----------
    /// states : array_like, shape (m, state_dim) or (state_dim,)
    ///     States, one per row, or one state.
    ///
    /// Returns
    /// -------
    /// numpy.ndarray of float64, shape (m,), or float
    ///     One step per state; a float for a single state of shape ``(state_dim,)``.
    ///
    /// Raises
    /// ------
    /// NotFittedError
    ///     No epoch has completed yet: call :meth:`solve` first.
    /// DimensionError
    ///     ``states`` is not of shape ``(m, state_dim)`` or ``(state_dim,)``.
    /// InvalidParameterError
    ///     ``states`` holds a value that is not a finite number.
    /// KeyboardInterrupt
    ///     Ctrl-C, checked every 4096 states.
    fn control_steps<'py>(&self, py: Python<'py>, states: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        let (v, single) = self.evaluate(py, states, |p, s| p.control_steps(s))?;
        scalar_or_array(py, v, single)
    }

    /// Drive the robust feedback from ``start`` in closed loop.
    ///
    /// The dynamics ``g(x, u) + E d_true(x)`` are integrated with RK4 at ``dt_secs``;
    /// :meth:`control` is evaluated every ``control_period_secs`` and held in between,
    /// except where it certifies no input (``time_to_goal`` is ``inf`` at the state,
    /// which can happen between certified states: a finite value certifies its input for
    /// a whole step ``h`` from where it was chosen); there the last certified input is
    /// held until its step has elapsed. The state is recorded every
    /// ``sensor_period_secs``. Every RK4 step is checked
    /// for collision (exact swept test) and for leaving the state box; the run stops at
    /// goal entry, collision, exit or ``max_time_secs``.
    ///
    /// Parameters
    /// ----------
    /// start : array_like, shape (state_dim,)
    ///     A free start state.
    /// disturbance : UniformField, VortexField, GridField, Adversary, "adversarial" or None
    ///     The true disturbance. An :class:`Adversary` is a member of the suite of
    ///     :func:`adversaries`. ``"adversarial"`` pushes with the set's full extent
    ///     (norm :attr:`disturbance_bound` for a ball) against the steepest descent of
    ///     the planner's own time to goal (``E^T grad T``, central differences),
    ///     re-aimed every control period. ``None``: no disturbance.
    /// dt_secs : float, optional
    ///     RK4 step; default a tenth of the control period.
    /// control_period_secs : float, optional
    ///     How long a control is held; default ``step_secs / 2``.
    /// sensor_period_secs : float, optional
    ///     Recording period; default the control period. Rounded to a divisor of the
    ///     control period when finer, to a multiple when coarser, so that no recorded
    ///     interval straddles a control update (what :func:`residuals` needs).
    /// max_time_secs : float, optional
    ///     Time-out; default 20 s.
    /// allow_uncertified : bool, default False
    ///     Fly a start the planner does not certify (``time_to_goal(start)`` is ``inf``)
    ///     instead of raising; the result's :attr:`Rollout.certified` is then ``False``.
    ///
    /// Returns
    /// -------
    /// Rollout
    ///     With :attr:`Rollout.certified` and :attr:`Rollout.certified_time` of the start.
    ///
    /// Raises
    /// ------
    /// NotFittedError
    ///     No epoch has completed yet.
    /// InvalidProblemError
    ///     ``start`` is in collision or outside the state box.
    /// UncertifiedStartError
    ///     The planner does not certify ``start`` and ``allow_uncertified`` is false.
    /// DimensionError
    ///     ``start`` has the wrong length, or the field the wrong dimension.
    /// InvalidParameterError
    ///     Non-finite values, non-positive periods, or an unknown ``disturbance``.
    #[pyo3(signature = (start, disturbance = None, *, dt_secs = None, control_period_secs = None, sensor_period_secs = None, max_time_secs = None, allow_uncertified = false))]
    #[allow(clippy::too_many_arguments)]
    fn rollout(
        &self,
        py: Python<'_>,
        start: &Bound<'_, PyAny>,
        disturbance: Option<&Bound<'_, PyAny>>,
        #[pyo3(from_py_with = crate::convert::optional_real)] dt_secs: Option<f64>,
        #[pyo3(from_py_with = crate::convert::optional_real)] control_period_secs: Option<f64>,
        #[pyo3(from_py_with = crate::convert::optional_real)] sensor_period_secs: Option<f64>,
        #[pyo3(from_py_with = crate::convert::optional_real)] max_time_secs: Option<f64>,
        allow_uncertified: bool,
    ) -> PyResult<PyRollout> {
        let view = self.view();
        let inner = &*view;
        let dim = inner.problem().state_dim();
        let start = crate::convert::vector(start, "start", Some(dim))?;
        let settings = sim_settings(inner, dt_secs, control_period_secs, sensor_period_secs, max_time_secs)?;
        let disturbance = native_disturbance(disturbance, inner)?.ok_or_else(not_native)?;
        let starts = if allow_uncertified { Starts::Any } else { Starts::Certified };
        let rollout = py.detach(|| rollout(inner, &start, &disturbance, &settings, starts)).py()?;
        Ok(PyRollout { rollout, state_dim: dim, control_dim: inner.problem().dynamics.control_dim(), guarantee: None })
    }

    /// A planner for the same problem and samples against another disturbance set.
    ///
    /// Same world, dynamics, goal, options and seed; the new planner takes over every
    /// sample drawn so far (no re-sampling, no repeated collision checks), so the two
    /// games are solved on the same states (during a solve, the samples of the last
    /// completed epoch). With a nested set (a smaller ball, or boxes
    /// inside this planner's set) its time to goal is at most this one's at every shared
    /// sample once both are solved at the same size. The new planner starts unsolved.
    ///
    /// Parameters
    /// ----------
    /// disturbance_bound : float, optional
    ///     A ball ``|d| <= disturbance_bound``.
    /// disturbance : DisturbanceBoxes, optional
    ///     A state-dependent set. Give exactly one of the two.
    ///
    /// Returns
    /// -------
    /// Planner
    ///
    /// Raises
    /// ------
    /// InvalidParameterError
    ///     Neither or both given, or an invalid bound.
    /// InvalidProblemError
    ///     A bound at least the control authority.
    #[pyo3(signature = (*, disturbance_bound = None, disturbance = None))]
    fn derive(
        &self,
        #[pyo3(from_py_with = crate::convert::optional_real)] disturbance_bound: Option<f64>,
        disturbance: Option<PyRef<'_, PyDisturbanceBoxes>>,
    ) -> PyResult<Self> {
        let directions = self.view().settings().disturbance_directions;
        let set = match (disturbance_bound, disturbance) {
            (Some(r), None) => DisturbanceSet::Ball { radius: r, directions },
            (None, Some(boxes)) => boxes.set_for(directions),
            _ => return Err(InvalidParameterError::new_err("give exactly one of disturbance_bound and disturbance")),
        };
        Ok(PyPlanner::from_planner(self.with_planner(|p| p.derive(set)).py()?))
    }

    /// Samples of the current solution, shape ``(n, state_dim)``; ``n = 0`` before.
    #[getter]
    fn samples<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let view = self.view();
        to_matrix(py, view.samples().to_vec(), view.problem().state_dim())
    }

    /// Times to goal at the :attr:`samples` in seconds, shape ``(n,)``.
    ///
    /// ``inf`` at the samples outside the capture basin; empty before the first epoch.
    #[getter]
    fn sample_times<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.view().sample_times())
    }

    /// The current input set ``U_n``, shape ``(k, control_dim)``; ``k = 0`` before.
    #[getter]
    fn inputs<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let view = self.view();
        to_matrix(py, view.inputs().to_vec(), view.problem().dynamics.control_dim())
    }

    /// Time step ``h`` of the current solution in seconds; ``None`` before.
    #[getter]
    fn step_secs(&self) -> Option<f64> {
        self.params().map(|p| p.step)
    }

    /// Dispersion upper bound ``zeta`` of the current samples; ``None`` before.
    ///
    /// An upper bound on ``max over free states x of min over samples s of |x - s|``,
    /// measured in the state coordinates.
    #[getter]
    fn dispersion(&self) -> Option<f64> {
        self.params().map(|p| p.dispersion)
    }

    /// Ball radius ``epsilon`` of the iGame successor rule; ``None`` before.
    ///
    /// ``2 zeta + l h zeta + M l h**2`` with ``l`` the Lipschitz constant and ``M`` the
    /// speed bound of the dynamics; computed for both schemes, used by ``"igame"``.
    #[getter]
    fn ball_radius(&self) -> Option<f64> {
        self.params().map(|p| p.ball_radius)
    }

    /// The cost ``kappa`` of a step to a sampled successor, seconds; ``None`` before.
    ///
    /// ``h`` for ``scheme="nearest"``, ``max(h - zeta, 0.1 h)`` for ``"igame"``.
    #[getter]
    fn kappa(&self) -> Option<f64> {
        self.params().map(|p| p.kappa)
    }

    /// The successor scheme, ``"nearest"``, ``"igame"`` or ``"barycentric"``.
    #[getter]
    fn scheme(&self) -> &'static str {
        self.view().settings().scheme.name()
    }

    /// The nearest rule's guard in use: the option, or the default for this state's
    /// dimension (1 in 2-D, 2 above); 1 for the other schemes.
    #[getter]
    fn nearest_candidates(&self) -> usize {
        self.view().settings().guard()
    }

    /// Which guards make a successor unreachable, ``"nearest"`` or ``"any"`` (no effect
    /// without a guard).
    #[getter]
    fn guard_veto(&self) -> &'static str {
        self.view().settings().guard_veto.name()
    }

    /// The radius of the cell probes in use, in dispersion bounds: the option, or the
    /// default for this state's dimension (0.15 in 3-D, 0 otherwise); 0 without probes.
    #[getter]
    fn cell_radius(&self) -> f64 {
        self.view().settings().cell_radius.unwrap_or(0.0)
    }

    /// The step levels in use: the option, or the default for this state's dimension (3 in
    /// 3-D, 1 otherwise); 1 where the rule does not mix them.
    #[getter]
    fn step_levels(&self) -> usize {
        self.view().settings().levels()
    }

    /// Whether successors carry steering margins (the option, or its default: on for a
    /// control that sets the state's velocity, with the plain nearest rule).
    #[getter]
    fn steering(&self) -> bool {
        self.view().settings().steers()
    }

    /// The seed of every random choice (sampler shift or draws), as given.
    #[getter]
    fn seed(&self) -> u64 {
        self.view().seed()
    }

    /// The disturbance bound ``r`` (for a :class:`DisturbanceBoxes` set, its ``sup_norm``).
    #[getter]
    pub(crate) fn disturbance_bound(&self) -> f64 {
        self.view().problem().disturbance.bound()
    }

    /// The state box, ``(lower, upper)``, each of shape ``(state_dim,)``: the workspace for the
    /// positions, then ``[-pi, pi)`` for a unicycle's heading (periodic: never left) or
    /// ``[-max_speed, max_speed]`` for a double integrator's velocities. A state outside it is
    /// not free. New arrays on every access.
    #[getter]
    fn state_bounds<'py>(&self, py: Python<'py>) -> (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>) {
        let view = self.view();
        let problem = view.problem();
        (PyArray1::from_slice(py, &problem.lower), PyArray1::from_slice(py, &problem.upper))
    }

    /// Dimension of the state.
    #[getter]
    fn state_dim(&self) -> usize {
        self.view().problem().state_dim()
    }

    /// Dimension of a control.
    #[getter]
    fn control_dim(&self) -> usize {
        self.view().problem().dynamics.control_dim()
    }

    /// The world (a new, equal object).
    #[getter]
    fn world(&self) -> PyWorld {
        PyWorld { world: self.view().problem().world.clone() }
    }

    /// The goal region (a new, equal shape object).
    #[getter]
    fn goal(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        shape_object(py, self.view().problem().goal.region())
    }

    /// The dynamics (a new, equal object).
    #[getter]
    fn dynamics(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        dynamics_object(py, &self.view().problem().dynamics)
    }

    /// A report of the planner as it is, without solving.
    ///
    /// Its ``status`` is the one the last :meth:`solve` returned (``"time_limit"`` before any
    /// solve). During a solve, the report of its latest piece of work (about 50 ms old at
    /// most), whose ``samples`` are those of the last completed epoch, which queries read.
    #[getter]
    fn report(&self) -> PySolveReport {
        PySolveReport { report: lock(&self.readable).report }
    }

    fn __repr__(&self) -> String {
        let view = self.view();
        let p = view.problem();
        let set = match &p.disturbance {
            DisturbanceSet::Ball { radius, .. } => format!("disturbance_bound={}", py_float(*radius)),
            DisturbanceSet::Grid(g) => {
                format!("disturbance=DisturbanceBoxes(shape={:?}, dim={}, sup_norm={})", g.shape, g.dim, py_float_sig(g.sup_norm(), 4))
            }
        };
        format!(
            "Planner(dynamics={}, scheme='{}', {set}, seed={}, samples={})",
            crate::dynamics::repr(&p.dynamics),
            view.settings().scheme.name(),
            view.seed(),
            view.samples().len() / p.state_dim()
        )
    }

    /// Pickle support: ``(_planner_from_bytes, (saved bytes,))``.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyTuple>)> {
        let f = py.import("safeplan._core")?.getattr("_planner_from_bytes")?;
        let bytes = pyo3::types::PyBytes::new(py, &self.with_planner(Planner::to_bytes));
        Ok((f, PyTuple::new(py, [bytes])?))
    }
}

/// Rebuild a planner from the bytes of its ``__reduce__`` (unpickling).
///
/// Raises
/// ------
/// InvalidParameterError
///     ``data`` is not a planner saved by this version of safeplan, is damaged (its
///     checksum does not match) or is inconsistent (a problem, samples, parameters or
///     times that a solve cannot have produced).
#[pyfunction]
pub fn _planner_from_bytes(data: &[u8]) -> PyResult<PyPlanner> {
    Ok(PyPlanner::from_planner(Planner::from_bytes(data).py()?))
}

/// The instant `secs` seconds from now, or `None` when it lies beyond what the clock can
/// represent (finite, `>= 0` checked by the caller): such a budget is no limit.
fn deadline_after(secs: f64) -> Option<Instant> {
    Duration::try_from_secs_f64(secs).ok().and_then(|d| Instant::now().checked_add(d))
}
