//! World and shapes: `World`, `Box`, `Ball`, `Polygon`, `Polyhedron`.

use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::PyList;
use safeplan_core::sets::Region;
use safeplan_core::world::{check_points, GoalRegion};

use crate::convert::{matrix, to_matrix, vector, Reduced};
use crate::errors::{IntoPy, InvalidParameterError};

fn fmt_vec(v: &[f64]) -> String {
    format!("[{}]", v.iter().map(|x| format!("{x}")).collect::<Vec<_>>().join(", "))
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

/// Axis-aligned box `lower ≤ x ≤ upper`: an obstacle, a goal or a control set.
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

    /// Lower corner.
    #[getter]
    fn lower<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        match &self.region {
            Region::Box { lower, .. } => PyArray1::from_slice(py, lower),
            _ => unreachable!("a Box holds a box"),
        }
    }

    /// Upper corner.
    #[getter]
    fn upper<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        match &self.region {
            Region::Box { upper, .. } => PyArray1::from_slice(py, upper),
            _ => unreachable!("a Box holds a box"),
        }
    }

    /// Whether each of the `(m, dim)` points lies in the closed box.
    fn contains<'py>(&self, py: Python<'py>, points: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray1<bool>>> {
        contains(py, &self.region, points)
    }

    fn __repr__(&self) -> String {
        match &self.region {
            Region::Box { lower, upper } => {
                format!("Box(lower={}, upper={})", fmt_vec(lower), fmt_vec(upper))
            }
            _ => unreachable!("a Box holds a box"),
        }
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other.extract::<PyBox>().is_ok_and(|o| o.region == self.region)
    }

    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Reduced<'py>> {
        Ok((py.get_type::<PyBox>().into_any(), (self.lower(py), self.upper(py)).into_pyobject(py)?))
    }
}

/// Euclidean ball `|x − center| ≤ radius`.
#[pyclass(module = "safeplan._core", name = "Ball", frozen, from_py_object)]
#[derive(Clone)]
pub struct PyBall {
    pub(crate) region: Region,
}

#[pymethods]
impl PyBall {
    #[new]
    #[pyo3(signature = (center, radius))]
    fn new(center: &Bound<'_, PyAny>, radius: f64) -> PyResult<Self> {
        Ok(PyBall { region: Region::new_ball(vector(center, "center", None)?, radius).py()? })
    }

    /// Centre.
    #[getter]
    fn center<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        match &self.region {
            Region::Ball { center, .. } => PyArray1::from_slice(py, center),
            _ => unreachable!("a Ball holds a ball"),
        }
    }

    /// Radius.
    #[getter]
    fn radius(&self) -> f64 {
        match &self.region {
            Region::Ball { radius, .. } => *radius,
            _ => unreachable!("a Ball holds a ball"),
        }
    }

    /// Whether each of the `(m, dim)` points lies in the closed ball.
    fn contains<'py>(&self, py: Python<'py>, points: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray1<bool>>> {
        contains(py, &self.region, points)
    }

    fn __repr__(&self) -> String {
        match &self.region {
            Region::Ball { center, radius } => {
                format!("Ball(center={}, radius={radius})", fmt_vec(center))
            }
            _ => unreachable!("a Ball holds a ball"),
        }
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other.extract::<PyBall>().is_ok_and(|o| o.region == self.region)
    }

    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Reduced<'py>> {
        Ok((py.get_type::<PyBall>().into_any(), (self.center(py), self.radius()).into_pyobject(py)?))
    }
}

/// Convex polygon in the plane (a non-convex obstacle is given as several convex polygons).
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

    /// Vertices, `(k, 2)`.
    #[getter]
    fn vertices<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        match &self.region {
            Region::Polygon { vertices } => to_matrix(py, vertices.iter().flatten().copied().collect(), 2),
            _ => unreachable!("a Polygon holds a polygon"),
        }
    }

    /// Whether each of the `(m, 2)` points lies in the closed polygon.
    fn contains<'py>(&self, py: Python<'py>, points: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray1<bool>>> {
        contains(py, &self.region, points)
    }

    fn __repr__(&self) -> String {
        match &self.region {
            Region::Polygon { vertices } => format!("Polygon(vertices={vertices:?})"),
            _ => unreachable!("a Polygon holds a polygon"),
        }
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other.extract::<PyPolygon>().is_ok_and(|o| o.region == self.region)
    }

    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Reduced<'py>> {
        Ok((py.get_type::<PyPolygon>().into_any(), (self.vertices(py)?,).into_pyobject(py)?))
    }
}

/// Convex polyhedron in 3-D: the convex hull of the given points.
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

    /// Points whose hull is the polyhedron, `(k, 3)`.
    #[getter]
    fn vertices<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        match &self.region {
            Region::Polyhedron { vertices } => to_matrix(py, vertices.iter().flatten().copied().collect(), 3),
            _ => unreachable!("a Polyhedron holds a polyhedron"),
        }
    }

    /// Whether each of the `(m, 3)` points lies in the closed polyhedron.
    fn contains<'py>(&self, py: Python<'py>, points: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray1<bool>>> {
        contains(py, &self.region, points)
    }

    fn __repr__(&self) -> String {
        match &self.region {
            Region::Polyhedron { vertices } => format!("Polyhedron(vertices={vertices:?})"),
            _ => unreachable!("a Polyhedron holds a polyhedron"),
        }
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other.extract::<PyPolyhedron>().is_ok_and(|o| o.region == self.region)
    }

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

/// A 2-D or 3-D workspace: bounds, convex obstacles (closed sets) and the robot's radius.
#[pyclass(module = "safeplan._core", name = "World", frozen, from_py_object)]
#[derive(Clone)]
pub struct PyWorld {
    pub(crate) world: safeplan_core::world::World,
}

#[pymethods]
impl PyWorld {
    #[new]
    #[pyo3(signature = (lower, upper, obstacles = None, robot_radius = 0.0))]
    fn new(lower: &Bound<'_, PyAny>, upper: &Bound<'_, PyAny>, obstacles: Option<&Bound<'_, PyAny>>, robot_radius: f64) -> PyResult<Self> {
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

    /// Lower corner of the workspace.
    #[getter]
    fn lower<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.world.lower())
    }

    /// Upper corner of the workspace.
    #[getter]
    fn upper<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.world.upper())
    }

    /// Workspace dimension (2 or 3).
    #[getter]
    fn dim(&self) -> usize {
        self.world.dim()
    }

    /// Radius of the robot.
    #[getter]
    fn robot_radius(&self) -> f64 {
        self.world.robot_radius()
    }

    /// The obstacles, as shape objects.
    #[getter]
    fn obstacles<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let items = self.world.obstacles().iter().map(|r| shape_object(py, r)).collect::<PyResult<Vec<_>>>()?;
        PyList::new(py, items)
    }

    /// Whether a robot centred at each of the `(m, dim)` points is inside the workspace and
    /// touches no obstacle.
    fn is_free<'py>(&self, py: Python<'py>, points: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray1<bool>>> {
        let dim = self.world.dim();
        let (data, _, _) = matrix(points, "points", Some(dim))?;
        Ok(PyArray1::from_vec(py, data.chunks(dim).map(|p| self.world.is_free(p)).collect()))
    }

    /// Signed distance from each point to the nearest obstacle minus the robot radius:
    /// negative inside an obstacle (minus the depth), ∞ without obstacles.
    fn clearance<'py>(&self, py: Python<'py>, points: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let dim = self.world.dim();
        let (data, _, _) = matrix(points, "points", Some(dim))?;
        Ok(PyArray1::from_vec(py, data.chunks(dim).map(|p| self.world.clearance(p)).collect()))
    }

    /// Whether each straight motion `starts[i] → ends[i]` stays free (exact swept test).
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

    /// First fraction `s ∈ [0, 1]` of each motion inside `region` (NaN where it never enters).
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
            "World(lower={}, upper={}, obstacles={}, robot_radius={})",
            fmt_vec(self.world.lower()),
            fmt_vec(self.world.upper()),
            self.world.obstacles().len(),
            self.world.robot_radius()
        )
    }

    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Reduced<'py>> {
        Ok((
            py.get_type::<PyWorld>().into_any(),
            (self.lower(py), self.upper(py), self.obstacles(py)?, self.robot_radius()).into_pyobject(py)?,
        ))
    }
}
