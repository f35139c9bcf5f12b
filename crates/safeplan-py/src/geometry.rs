//! World and shapes: `World`, `Box`, `Ball`, `Polygon`, `Polyhedron`.

use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::PyList;
use safeplan_core::sets::Region;
use safeplan_core::world::{check_points, GoalRegion};

use crate::convert::{matrix, py_float, py_floats, py_rows, to_matrix, vector, Reduced};
use crate::errors::{IntoPy, InvalidParameterError};

/// The Python repr of a shape: `Box(lower=[0.0, 0.0], upper=[1.0, 1.0])`, `Ball(...)`, ...
pub fn region_repr(region: &Region) -> String {
    match region {
        Region::Box { lower, upper } => format!("Box(lower={}, upper={})", py_floats(lower), py_floats(upper)),
        Region::Ball { center, radius } => format!("Ball(center={}, radius={})", py_floats(center), py_float(*radius)),
        Region::Polygon { vertices } => {
            format!("Polygon(vertices={})", py_rows(&vertices.iter().flatten().copied().collect::<Vec<_>>(), 2))
        }
        Region::Polyhedron { vertices } => {
            format!("Polyhedron(vertices={})", py_rows(&vertices.iter().flatten().copied().collect::<Vec<_>>(), 3))
        }
    }
}

fn contains<'py>(py: Python<'py>, region: &Region, points: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray1<bool>>> {
    if let Some(inside) = simple_contains(region, points)? {
        return Ok(PyArray1::from_vec(py, inside));
    }
    let goal = GoalRegion::new(region.clone()).py()?;
    let dim = region.dim();
    let (data, _, _) = matrix(points, "points", Some(dim))?;
    check_points("points", &data, dim).py()?;
    Ok(PyArray1::from_vec(py, data.chunks(dim).map(|p| goal.contains(p)).collect()))
}

/// Membership for boxes and balls of any dimension, without a collider.
fn simple_contains(region: &Region, points: &Bound<'_, PyAny>) -> PyResult<Option<Vec<bool>>> {
    if !matches!(region, Region::Box { .. } | Region::Ball { .. }) {
        return Ok(None);
    }
    let dim = region.dim();
    let (data, _, _) = matrix(points, "points", Some(dim))?;
    Ok(Some(data.chunks(dim).map(|p| region.contains_simple(p).unwrap_or(false)).collect()))
}

/// Axis-aligned box ``lower <= x <= upper``: an obstacle, a goal or a control set.
///
/// The box is closed. As an obstacle or a goal it must have the world's dimension (2
/// or 3); as the control set of :class:`LinearDynamics` it may have any dimension
/// (the number of columns of ``B``).
///
/// Parameters
/// ----------
/// lower : array_like, shape (k,)
///     Lower corner, ``k >= 1``.
/// upper : array_like, shape (k,)
///     Upper corner; ``lower[i] <= upper[i]`` for every ``i`` (a flat box, with
///     ``lower[i] == upper[i]``, is allowed).
///
/// Raises
/// ------
/// DimensionError
///     ``lower`` is not one-dimensional or empty, or ``upper`` has another length.
/// InvalidParameterError
///     A value is not a finite number, or ``lower[i] > upper[i]``.
///
/// Examples
/// --------
/// >>> import safeplan as sp
/// >>> wall = sp.Box(lower=[0.4, -0.1], upper=[0.6, 0.7])
/// >>> wall.contains([[0.5, 0.0], [0.0, 0.0]])
/// array([ True, False])
#[pyclass(module = "safeplan._core", name = "Box", frozen, from_py_object)]
#[derive(Clone)]
pub struct PyBox {
    pub(crate) region: Region,
}

#[pymethods]
impl PyBox {
    #[new]
    #[pyo3(signature = (lower, upper))]
    fn new(lower: &Bound<'_, PyAny>, upper: &Bound<'_, PyAny>) -> PyResult<Self> {
        let lo = vector(lower, "lower", None)?;
        let hi = vector(upper, "upper", Some(lo.len()))?;
        Ok(PyBox { region: Region::new_box(lo, hi).py()? })
    }

    /// Lower corner, shape ``(k,)`` (a new array).
    #[getter]
    fn lower<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        match &self.region {
            Region::Box { lower, .. } => PyArray1::from_slice(py, lower),
            _ => unreachable!("a Box holds a box"),
        }
    }

    /// Upper corner, shape ``(k,)`` (a new array).
    #[getter]
    fn upper<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        match &self.region {
            Region::Box { upper, .. } => PyArray1::from_slice(py, upper),
            _ => unreachable!("a Box holds a box"),
        }
    }

    /// Whether each point lies in the closed box.
    ///
    /// Parameters
    /// ----------
    /// points : array_like, shape (m, k)
    ///     Points, one per row; ``k`` is the box's dimension, which must be 2 or 3.
    ///
    /// Returns
    /// -------
    /// numpy.ndarray of bool, shape (m,)
    ///     ``True`` where the point is inside or on the boundary.
    ///
    /// Raises
    /// ------
    /// DimensionError
    ///     ``points`` is not of shape ``(m, k)``, or the box is not 2- or 3-D.
    /// InvalidParameterError
    ///     ``points`` holds a value that is not a finite number.
    fn contains<'py>(&self, py: Python<'py>, points: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray1<bool>>> {
        contains(py, &self.region, points)
    }

    fn __repr__(&self) -> String {
        region_repr(&self.region)
    }

    /// ``True`` if ``value`` is a :class:`Box` with exactly the same corners.
    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other.extract::<PyBox>().is_ok_and(|o| o.region == self.region)
    }

    /// Pickle support: ``(Box, (lower, upper))``.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Reduced<'py>> {
        Ok((py.get_type::<PyBox>().into_any(), (self.lower(py), self.upper(py)).into_pyobject(py)?))
    }
}

/// Euclidean ball ``|x - center| <= radius``: an obstacle, a goal or a control set.
///
/// The ball is closed. As an obstacle or a goal it must have the world's dimension (2
/// or 3); a goal needs ``radius > 0``. As the control set of :class:`LinearDynamics` it
/// may have any dimension and needs ``radius > 0``.
///
/// Parameters
/// ----------
/// center : array_like, shape (k,)
///     Centre, ``k >= 1``.
/// radius : float
///     Radius, finite and ``>= 0``.
///
/// Raises
/// ------
/// DimensionError
///     ``center`` is not one-dimensional or is empty.
/// InvalidParameterError
///     A value is not a finite number, or ``radius < 0``.
///
/// Examples
/// --------
/// >>> import safeplan as sp
/// >>> goal = sp.Ball(center=[0.8, 0.8], radius=0.1)
/// >>> goal.contains([[0.8, 0.85], [0.5, 0.5]])
/// array([ True, False])
#[pyclass(module = "safeplan._core", name = "Ball", frozen, from_py_object)]
#[derive(Clone)]
pub struct PyBall {
    pub(crate) region: Region,
}

#[pymethods]
impl PyBall {
    #[new]
    #[pyo3(signature = (center, radius))]
    fn new(center: &Bound<'_, PyAny>, #[pyo3(from_py_with = crate::convert::real)] radius: f64) -> PyResult<Self> {
        Ok(PyBall { region: Region::new_ball(vector(center, "center", None)?, radius).py()? })
    }

    /// Centre, shape ``(k,)`` (a new array).
    #[getter]
    fn center<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        match &self.region {
            Region::Ball { center, .. } => PyArray1::from_slice(py, center),
            _ => unreachable!("a Ball holds a ball"),
        }
    }

    /// Radius, ``>= 0``.
    #[getter]
    fn radius(&self) -> f64 {
        match &self.region {
            Region::Ball { radius, .. } => *radius,
            _ => unreachable!("a Ball holds a ball"),
        }
    }

    /// Whether each point lies in the closed ball.
    ///
    /// Parameters
    /// ----------
    /// points : array_like, shape (m, k)
    ///     Points, one per row; ``k`` is the ball's dimension, which must be 2 or 3.
    ///
    /// Returns
    /// -------
    /// numpy.ndarray of bool, shape (m,)
    ///     ``True`` where ``|point - center| <= radius``.
    ///
    /// Raises
    /// ------
    /// DimensionError
    ///     ``points`` is not of shape ``(m, k)``, or the ball is not 2- or 3-D.
    /// InvalidParameterError
    ///     ``points`` holds a value that is not a finite number, or the radius is 0.
    fn contains<'py>(&self, py: Python<'py>, points: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray1<bool>>> {
        contains(py, &self.region, points)
    }

    fn __repr__(&self) -> String {
        region_repr(&self.region)
    }

    /// ``True`` if ``value`` is a :class:`Ball` with exactly the same centre and radius.
    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other.extract::<PyBall>().is_ok_and(|o| o.region == self.region)
    }

    /// Pickle support: ``(Ball, (center, radius))``.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Reduced<'py>> {
        Ok((py.get_type::<PyBall>().into_any(), (self.center(py), self.radius()).into_pyobject(py)?))
    }
}

/// Convex polygon in the plane: an obstacle or a goal in a 2-D world.
///
/// A non-convex obstacle is given as several convex polygons.
///
/// Parameters
/// ----------
/// vertices : array_like, shape (k, 2)
///     The ``k >= 3`` corners in order around the polygon, clockwise or
///     counter-clockwise, without repeating the first at the end.
///
/// Raises
/// ------
/// DimensionError
///     ``vertices`` is not of shape ``(k, 2)``, or ``k < 3``.
/// InvalidParameterError
///     A value is not a finite number, two consecutive vertices coincide, the polygon
///     has zero area, or the vertex order is not convex.
///
/// Examples
/// --------
/// >>> import safeplan as sp
/// >>> tri = sp.Polygon(vertices=[[0.2, 0.2], [0.4, 0.2], [0.3, 0.4]])
/// >>> tri.contains([[0.3, 0.25], [0.1, 0.1]])
/// array([ True, False])
#[pyclass(module = "safeplan._core", name = "Polygon", frozen, from_py_object)]
#[derive(Clone)]
pub struct PyPolygon {
    pub(crate) region: Region,
}

#[pymethods]
impl PyPolygon {
    #[new]
    #[pyo3(signature = (vertices))]
    fn new(vertices: &Bound<'_, PyAny>) -> PyResult<Self> {
        let (data, _, _) = matrix(vertices, "vertices", Some(2))?;
        let v = data.chunks(2).map(|c| [c[0], c[1]]).collect();
        Ok(PyPolygon { region: Region::new_polygon(v).py()? })
    }

    /// The vertices as given, shape ``(k, 2)`` (a new array).
    #[getter]
    fn vertices<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        match &self.region {
            Region::Polygon { vertices } => to_matrix(py, vertices.iter().flatten().copied().collect(), 2),
            _ => unreachable!("a Polygon holds a polygon"),
        }
    }

    /// Whether each point lies in the closed polygon.
    ///
    /// Parameters
    /// ----------
    /// points : array_like, shape (m, 2)
    ///     Points, one per row.
    ///
    /// Returns
    /// -------
    /// numpy.ndarray of bool, shape (m,)
    ///     ``True`` where the point is inside or on the boundary.
    ///
    /// Raises
    /// ------
    /// DimensionError
    ///     ``points`` is not of shape ``(m, 2)``.
    /// InvalidParameterError
    ///     ``points`` holds a value that is not a finite number.
    fn contains<'py>(&self, py: Python<'py>, points: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray1<bool>>> {
        contains(py, &self.region, points)
    }

    fn __repr__(&self) -> String {
        region_repr(&self.region)
    }

    /// ``True`` if ``value`` is a :class:`Polygon` with exactly the same vertex list.
    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other.extract::<PyPolygon>().is_ok_and(|o| o.region == self.region)
    }

    /// Pickle support: ``(Polygon, (vertices,))``.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Reduced<'py>> {
        Ok((py.get_type::<PyPolygon>().into_any(), (self.vertices(py)?,).into_pyobject(py)?))
    }
}

/// Convex polyhedron in 3-D, the convex hull of the given points: an obstacle or a goal.
///
/// Parameters
/// ----------
/// vertices : array_like, shape (k, 3)
///     ``k >= 4`` points whose convex hull is the polyhedron; points inside the hull
///     are allowed and ignored by the geometry (but kept in :attr:`vertices`).
///
/// Raises
/// ------
/// DimensionError
///     ``vertices`` is not of shape ``(k, 3)``, or ``k < 4``.
/// InvalidParameterError
///     A value is not a finite number, or the hull of the points cannot be built.
///
/// Examples
/// --------
/// >>> import safeplan as sp
/// >>> tet = sp.Polyhedron(vertices=[[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
/// >>> tet.contains([[0.1, 0.1, 0.1], [1.0, 1.0, 1.0]])
/// array([ True, False])
#[pyclass(module = "safeplan._core", name = "Polyhedron", frozen, from_py_object)]
#[derive(Clone)]
pub struct PyPolyhedron {
    pub(crate) region: Region,
}

#[pymethods]
impl PyPolyhedron {
    #[new]
    #[pyo3(signature = (vertices))]
    fn new(vertices: &Bound<'_, PyAny>) -> PyResult<Self> {
        let (data, _, _) = matrix(vertices, "vertices", Some(3))?;
        let v = data.chunks(3).map(|c| [c[0], c[1], c[2]]).collect();
        let region = Region::new_polyhedron(v).py()?;
        GoalRegion::new(region.clone()).py()?;
        Ok(PyPolyhedron { region })
    }

    /// The points as given, shape ``(k, 3)`` (a new array).
    #[getter]
    fn vertices<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        match &self.region {
            Region::Polyhedron { vertices } => to_matrix(py, vertices.iter().flatten().copied().collect(), 3),
            _ => unreachable!("a Polyhedron holds a polyhedron"),
        }
    }

    /// Whether each point lies in the closed polyhedron.
    ///
    /// Parameters
    /// ----------
    /// points : array_like, shape (m, 3)
    ///     Points, one per row.
    ///
    /// Returns
    /// -------
    /// numpy.ndarray of bool, shape (m,)
    ///     ``True`` where the point is inside or on the boundary.
    ///
    /// Raises
    /// ------
    /// DimensionError
    ///     ``points`` is not of shape ``(m, 3)``.
    /// InvalidParameterError
    ///     ``points`` holds a value that is not a finite number.
    fn contains<'py>(&self, py: Python<'py>, points: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray1<bool>>> {
        contains(py, &self.region, points)
    }

    fn __repr__(&self) -> String {
        region_repr(&self.region)
    }

    /// ``True`` if ``value`` is a :class:`Polyhedron` with exactly the same points.
    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other.extract::<PyPolyhedron>().is_ok_and(|o| o.region == self.region)
    }

    /// Pickle support: ``(Polyhedron, (vertices,))``.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Reduced<'py>> {
        Ok((py.get_type::<PyPolyhedron>().into_any(), (self.vertices(py)?,).into_pyobject(py)?))
    }
}

/// Reads a shape object into its region.
pub fn region_of(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Region> {
    if let Ok(b) = obj.extract::<PyBox>() {
        return Ok(b.region);
    }
    if let Ok(b) = obj.extract::<PyBall>() {
        return Ok(b.region);
    }
    if let Ok(p) = obj.extract::<PyPolygon>() {
        return Ok(p.region);
    }
    if let Ok(p) = obj.extract::<PyPolyhedron>() {
        return Ok(p.region);
    }
    let type_name = obj.get_type().name().map(|n| n.to_string()).unwrap_or_else(|_| "?".into());
    Err(InvalidParameterError::new_err(format!("{what} must be a Box, Ball, Polygon or Polyhedron, got {type_name}")))
}

/// The Python object of a region.
pub fn shape_object(py: Python<'_>, region: &Region) -> PyResult<Py<PyAny>> {
    let r = region.clone();
    Ok(match region {
        Region::Box { .. } => Py::new(py, PyBox { region: r })?.into_any(),
        Region::Ball { .. } => Py::new(py, PyBall { region: r })?.into_any(),
        Region::Polygon { .. } => Py::new(py, PyPolygon { region: r })?.into_any(),
        Region::Polyhedron { .. } => Py::new(py, PyPolyhedron { region: r })?.into_any(),
    })
}

/// A 2-D or 3-D workspace: a box, convex obstacles and a round robot.
///
/// The free set is the set of robot centres inside the closed workspace box whose
/// distance to every closed obstacle exceeds ``robot_radius`` (for a point robot,
/// ``robot_radius = 0``: the centres outside every obstacle). Only the centre must stay
/// in the box; the robot's radius is applied to obstacles, not to the walls. Motions
/// are straight segments, checked exactly: the robot's disc or sphere swept along the
/// segment must not touch an obstacle.
///
/// Parameters
/// ----------
/// lower : array_like, shape (dim,)
///     Lower corner of the workspace, ``dim`` 2 or 3.
/// upper : array_like, shape (dim,)
///     Upper corner; ``lower[i] < upper[i]`` for every ``i``.
/// obstacles : iterable of Box, Ball, Polygon or Polyhedron, optional
///     Closed convex obstacles of dimension ``dim`` (polygons in 2-D, polyhedra in
///     3-D; boxes and balls in both). They may overlap each other and the workspace
///     boundary. ``None`` (the default) means no obstacles.
/// robot_radius : float, default 0.0
///     Radius of the robot's disc or sphere, finite and ``>= 0``.
///
/// Raises
/// ------
/// DimensionError
///     ``lower`` has a length other than 2 or 3, ``upper`` has another length, or an
///     obstacle has another dimension than the world.
/// InvalidParameterError
///     A value is not a finite real number, ``lower[i] >= upper[i]``,
///     ``robot_radius < 0``, or an obstacle is not a shape object; a number of the
///     workspace, an obstacle or the robot radius beyond ``±1e150`` (squared distances
///     would overflow), or a side of the workspace below ``1e-9`` times its corners'
///     largest magnitude (positions would lose their precision).
/// InvalidProblemError
///     The obstacles, grown by the robot radius, leave no free space (checked at the
///     cell centres of a grid of 200 cells per axis in 2-D, 40 in 3-D).
/// TypeError
///     ``obstacles`` is not iterable.
///
/// Examples
/// --------
/// >>> import safeplan as sp
/// >>> world = sp.World(lower=[0, 0], upper=[1, 1],
/// ...                  obstacles=[sp.Box(lower=[0.4, -0.1], upper=[0.6, 0.7])],
/// ...                  robot_radius=0.05)
/// >>> world.dim
/// 2
/// >>> world.is_free([[0.1, 0.1], [0.5, 0.5], [0.37, 0.5]])
/// array([ True, False, False])
/// >>> world.motion_free([[0.3, 0.3], [0.3, 0.9]], [[0.7, 0.3], [0.7, 0.9]])
/// array([False,  True])
/// >>> world.clearance([[0.2, 0.5]]).round(6)
/// array([0.15])
/// >>> world.first_entry(sp.Ball(center=[0.8, 0.8], radius=0.1), [[0.8, 0.5]], [[0.8, 0.9]])
/// array([0.5])
/// >>> import pickle
/// >>> repr(pickle.loads(pickle.dumps(world))) == repr(world)
/// True
/// >>> sp.World(lower=[0, 0], upper=[1, 1])
/// World(lower=[0.0, 0.0], upper=[1.0, 1.0], obstacles=[], robot_radius=0.0)
#[pyclass(module = "safeplan._core", name = "World", frozen, from_py_object)]
#[derive(Clone)]
pub struct PyWorld {
    pub(crate) world: safeplan_core::world::World,
}

#[pymethods]
impl PyWorld {
    #[new]
    #[pyo3(signature = (lower, upper, obstacles = None, robot_radius = 0.0))]
    fn new(
        lower: &Bound<'_, PyAny>,
        upper: &Bound<'_, PyAny>,
        obstacles: Option<&Bound<'_, PyAny>>,
        #[pyo3(from_py_with = crate::convert::real)] robot_radius: f64,
    ) -> PyResult<Self> {
        let lo = vector(lower, "lower", None)?;
        let hi = vector(upper, "upper", Some(lo.len()))?;
        let mut regions = Vec::new();
        if let Some(obs) = obstacles {
            for (k, o) in obs.try_iter()?.enumerate() {
                regions.push(region_of(&o?, &format!("obstacles[{k}]"))?);
            }
        }
        Ok(PyWorld { world: safeplan_core::world::World::new(lo, hi, regions, robot_radius).py()? })
    }

    /// Lower corner of the workspace, shape ``(dim,)`` (a new array).
    #[getter]
    fn lower<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.world.lower())
    }

    /// Upper corner of the workspace, shape ``(dim,)`` (a new array).
    #[getter]
    fn upper<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.world.upper())
    }

    /// Workspace dimension, 2 or 3.
    #[getter]
    fn dim(&self) -> usize {
        self.world.dim()
    }

    /// Radius of the robot's disc or sphere (0 for a point robot).
    #[getter]
    fn robot_radius(&self) -> f64 {
        self.world.robot_radius()
    }

    /// The obstacles in the order given, as new shape objects (a new list).
    #[getter]
    fn obstacles<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let items = self.world.obstacles().iter().map(|r| shape_object(py, r)).collect::<PyResult<Vec<_>>>()?;
        PyList::new(py, items)
    }

    /// Whether a robot centred at each point is in the workspace and touches no obstacle.
    ///
    /// Parameters
    /// ----------
    /// points : array_like, shape (m, dim)
    ///     Robot centres, one per row.
    ///
    /// Returns
    /// -------
    /// numpy.ndarray of bool, shape (m,)
    ///     ``True`` where the centre lies in the closed workspace box and its distance
    ///     to every obstacle exceeds the robot radius (for a point robot: lies outside
    ///     every closed obstacle).
    ///
    /// Raises
    /// ------
    /// DimensionError
    ///     ``points`` is not of shape ``(m, dim)``.
    /// InvalidParameterError
    ///     ``points`` holds a value that is not a finite number.
    fn is_free<'py>(&self, py: Python<'py>, points: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray1<bool>>> {
        let dim = self.world.dim();
        let (data, _, _) = matrix(points, "points", Some(dim))?;
        Ok(PyArray1::from_vec(py, data.chunks(dim).map(|p| self.world.is_free(p)).collect()))
    }

    /// Signed distance from each point to the nearest obstacle, minus the robot radius.
    ///
    /// The workspace boundary is not an obstacle and does not count.
    ///
    /// Parameters
    /// ----------
    /// points : array_like, shape (m, dim)
    ///     Robot centres, one per row.
    ///
    /// Returns
    /// -------
    /// numpy.ndarray of float64, shape (m,)
    ///     ``min over obstacles of sdist(point, obstacle) - robot_radius``, where the
    ///     signed distance is negative inside an obstacle (minus the depth): positive
    ///     where the robot fits, and ``inf`` in a world without obstacles.
    ///
    /// Raises
    /// ------
    /// DimensionError
    ///     ``points`` is not of shape ``(m, dim)``.
    /// InvalidParameterError
    ///     ``points`` holds a value that is not a finite number.
    fn clearance<'py>(&self, py: Python<'py>, points: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let dim = self.world.dim();
        let (data, _, _) = matrix(points, "points", Some(dim))?;
        Ok(PyArray1::from_vec(py, data.chunks(dim).map(|p| self.world.clearance(p)).collect()))
    }

    /// Whether each straight motion ``starts[i] -> ends[i]`` stays free (exact swept test).
    ///
    /// Parameters
    /// ----------
    /// starts : array_like, shape (m, dim)
    ///     Start points of the motions.
    /// ends : array_like, shape (m, dim)
    ///     End points, as many as ``starts``.
    ///
    /// Returns
    /// -------
    /// numpy.ndarray of bool, shape (m,)
    ///     ``True`` where both ends lie in the workspace box and the robot's disc or
    ///     sphere swept along the segment touches no obstacle.
    ///
    /// Raises
    /// ------
    /// DimensionError
    ///     ``starts`` or ``ends`` is not of shape ``(m, dim)``, or they differ in ``m``.
    /// InvalidParameterError
    ///     A value is not a finite number.
    fn motion_free<'py>(
        &self,
        py: Python<'py>,
        starts: &Bound<'py, PyAny>,
        ends: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<bool>>> {
        let dim = self.world.dim();
        let (a, m, _) = matrix(starts, "starts", Some(dim))?;
        let (b, k, _) = matrix(ends, "ends", Some(dim))?;
        if m != k {
            return Err(crate::errors::DimensionError::new_err(format!("ends must have shape ({m}, {dim}) like starts, got ({k}, {dim})")));
        }
        Ok(PyArray1::from_vec(py, a.chunks(dim).zip(b.chunks(dim)).map(|(p, q)| self.world.motion_free(p, q)).collect()))
    }

    /// First fraction of each straight motion that lies inside ``region``.
    ///
    /// The motion is ``starts[i] + s * (ends[i] - starts[i])`` for ``s`` in ``[0, 1]``;
    /// obstacles are ignored (use :meth:`motion_free` for them).
    ///
    /// Parameters
    /// ----------
    /// region : Box, Ball, Polygon or Polyhedron
    ///     A closed region of the world's dimension (a goal, say); a ball needs a
    ///     positive radius.
    /// starts : array_like, shape (m, dim)
    ///     Start points of the motions.
    /// ends : array_like, shape (m, dim)
    ///     End points, as many as ``starts``.
    ///
    /// Returns
    /// -------
    /// numpy.ndarray of float64, shape (m,)
    ///     The least ``s`` in ``[0, 1]`` with the point inside ``region`` (0 where the
    ///     start is inside), NaN where the segment never enters it.
    ///
    /// Raises
    /// ------
    /// DimensionError
    ///     ``starts`` or ``ends`` is not of shape ``(m, dim)``, they have different
    ///     numbers of rows, or ``region`` is not of the world's dimension.
    /// InvalidParameterError
    ///     ``region`` is not a shape object or is a ball of radius 0, or a value is not
    ///     a finite number.
    fn first_entry<'py>(
        &self,
        py: Python<'py>,
        region: &Bound<'py, PyAny>,
        starts: &Bound<'py, PyAny>,
        ends: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let goal = GoalRegion::new(region_of(region, "region")?).py()?;
        let dim = self.world.dim();
        if goal.dim() != dim {
            return Err(crate::errors::DimensionError::new_err(format!("region must be {dim}-D like the world, got {}-D", goal.dim())));
        }
        let (a, m, _) = matrix(starts, "starts", Some(dim))?;
        let (b, k, _) = matrix(ends, "ends", Some(dim))?;
        if m != k {
            return Err(crate::errors::DimensionError::new_err(format!("ends must have shape ({m}, {dim}) like starts, got ({k}, {dim})")));
        }
        Ok(PyArray1::from_vec(py, a.chunks(dim).zip(b.chunks(dim)).map(|(p, q)| goal.first_entry(p, q).unwrap_or(f64::NAN)).collect()))
    }

    fn __repr__(&self) -> String {
        format!(
            "World(lower={}, upper={}, obstacles=[{}], robot_radius={})",
            py_floats(self.world.lower()),
            py_floats(self.world.upper()),
            self.world.obstacles().iter().map(region_repr).collect::<Vec<_>>().join(", "),
            py_float(self.world.robot_radius())
        )
    }

    /// Pickle support: ``(World, (lower, upper, obstacles, robot_radius))``.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Reduced<'py>> {
        Ok((
            py.get_type::<PyWorld>().into_any(),
            (self.lower(py), self.upper(py), self.obstacles(py)?, self.robot_radius()).into_pyobject(py)?,
        ))
    }
}
