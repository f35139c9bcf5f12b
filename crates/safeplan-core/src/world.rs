//! The workspace: bounds, obstacles and the robot's radius, with exact collision queries by
//! parry (2-D and 3-D). Positions are the first `dim` coordinates of a state.

use serde::{Deserialize, Serialize};

use crate::error::{ensure_finite, ensure_len, Error, Result};
use crate::sets::{dist, Region};

mod primitive;

/// Generates the parry-backed collider set of one dimension.
macro_rules! colliders {
    ($module:ident, $parry:ident, $dim:literal, $polytope:path) => {
        mod $module {
            use $parry::math::{Pose, Vector};
            use $parry::query::{cast_shapes, Ray, ShapeCastOptions};
            use $parry::shape::{Ball, Cuboid, Shape, SupportMap};

            use super::primitive::Primitive;
            use crate::error::Result;
            use crate::sets::Region;

            pub fn vector(p: &[f64]) -> Vector {
                let mut a = [0.0; $dim];
                a.copy_from_slice(&p[..$dim]);
                Vector::from_array(a)
            }

            /// The convex hull of a set of positions (row-major), as its support function: the
            /// farthest point in a direction is one of the points. Why not the hull itself:
            /// building it allocates and sorts on every swept check, and GJK needs only this.
            pub struct Cloud<'a>(pub &'a [f64]);

            impl SupportMap for Cloud<'_> {
                fn local_support_point(&self, dir: Vector) -> Vector {
                    let mut best = vector(&self.0[..$dim]);
                    let mut top = best.dot(dir);
                    for p in self.0.chunks_exact($dim).skip(1) {
                        let v = vector(p);
                        let d = v.dot(dir);
                        if d > top {
                            (best, top) = (v, d);
                        }
                    }
                    best
                }
            }

            /// A convex shape at its pose, with its closed form if it is a box or a ball.
            pub struct Collider {
                pose: Pose,
                shape: Box<dyn Shape>,
                primitive: Option<Primitive>,
            }

            impl Collider {
                pub fn new(region: &Region) -> Result<Self> {
                    let primitive = Primitive::of(region);
                    let (pose, shape): (Pose, Box<dyn Shape>) = match region {
                        Region::Box { lower, upper } => {
                            let c: Vec<f64> = lower.iter().zip(upper).map(|(l, u)| 0.5 * (l + u)).collect();
                            let h: Vec<f64> = lower.iter().zip(upper).map(|(l, u)| 0.5 * (u - l)).collect();
                            (Pose::from_translation(vector(&c)), Box::new(Cuboid::new(vector(&h))))
                        }
                        Region::Ball { center, radius } => (Pose::from_translation(vector(center)), Box::new(Ball::new(*radius))),
                        other => (Pose::IDENTITY, $polytope(other)?),
                    };
                    Ok(Collider { pose, shape, primitive })
                }

                /// The pose and parry's shape (tests compare the closed forms with parry).
                #[cfg(test)]
                #[allow(dead_code)]
                pub fn parts(&self) -> (&Pose, &dyn Shape) {
                    (&self.pose, self.shape.as_ref())
                }

                /// Distance from `p` to the solid shape (0 inside).
                pub fn distance(&self, p: &[f64]) -> f64 {
                    if let Some(prim) = &self.primitive {
                        return prim.distance(p);
                    }
                    self.shape.distance_to_point(&self.pose, vector(p), true)
                }

                /// Signed distance from `p` to the shape's boundary: negative inside.
                pub fn signed_distance(&self, p: &[f64]) -> f64 {
                    if let Some(prim) = &self.primitive {
                        return prim.signed_distance(p);
                    }
                    let q = vector(p);
                    let proj = self.shape.project_point(&self.pose, q, false);
                    let d = (proj.point - q).length();
                    if d.is_nan() {
                        // The projection is undefined at a symmetry centre (a ball's centre):
                        // measure from a point a hair away, which is off the centre.
                        let mut a = q.to_array();
                        a[0] += 1e-9;
                        let proj = self.shape.project_point(&self.pose, Vector::from_array(a), false);
                        let d = (proj.point - Vector::from_array(a)).length() + 1e-9;
                        return if d.is_nan() {
                            self.distance(p)
                        } else if proj.is_inside {
                            -d
                        } else {
                            d
                        };
                    }
                    if proj.is_inside {
                        -d
                    } else {
                        d
                    }
                }

                /// The point of the solid shape nearest to `p` (`p` itself inside).
                pub fn closest_point(&self, p: &[f64]) -> Vec<f64> {
                    let mut out = [0.0; 3];
                    self.closest_point_into(p, &mut out);
                    out[..$dim].to_vec()
                }

                /// [`Collider::closest_point`] into `out`'s first coordinates, without allocating.
                pub fn closest_point_into(&self, p: &[f64], out: &mut [f64; 3]) {
                    match &self.primitive {
                        Some(prim) => prim.closest_point(p, out),
                        None => out[..$dim].copy_from_slice(&self.shape.project_point(&self.pose, vector(p), true).point.to_array()),
                    }
                }

                /// Whether the closed shape contains `p`.
                pub fn contains(&self, p: &[f64]) -> bool {
                    if let Some(prim) = &self.primitive {
                        return prim.contains(p);
                    }
                    self.shape.contains_point(&self.pose, vector(p))
                }

                /// Whether a ball of `radius` swept from `p` to `q` touches the shape.
                pub fn swept_hit(&self, p: &[f64], q: &[f64], radius: f64) -> bool {
                    let (a, b) = (vector(p), vector(q));
                    if radius == 0.0 {
                        return self.entry(p, q).is_some();
                    }
                    let ball = Ball::new(radius);
                    let options = ShapeCastOptions {
                        max_time_of_impact: 1.0,
                        target_distance: 0.0,
                        stop_at_penetration: true,
                        compute_impact_geometry_on_penetration: false,
                    };
                    match cast_shapes(&Pose::from_translation(a), b - a, &ball, &self.pose, Vector::ZERO, self.shape.as_ref(), options) {
                        Ok(hit) => hit.is_some(),
                        // Unsupported pairs do not occur for the shapes built here; be safe.
                        Err(_) => true,
                    }
                }

                /// Whether the convex hull of `hull`'s points comes within `radius` of the shape
                /// (GJK; where it does not converge it answers 0, a hit).
                pub fn hull_hit(&self, hull: &Cloud, radius: f64) -> bool {
                    match self.shape.as_support_map() {
                        Some(shape) => $parry::query::details::distance_support_map_support_map(&self.pose, hull, shape) <= radius,
                        // Every shape built here is convex, with a support function; be safe.
                        None => true,
                    }
                }

                /// First fraction `s ∈ [0, 1]` of the segment `p → q` inside the closed shape.
                pub fn entry(&self, p: &[f64], q: &[f64]) -> Option<f64> {
                    if let Some(prim) = &self.primitive {
                        return prim.entry_at_depth(p, q, 0.0);
                    }
                    let (a, b) = (vector(p), vector(q));
                    if self.contains(p) {
                        return Some(0.0);
                    }
                    let ray = Ray::new(a, b - a);
                    self.shape.cast_ray(&self.pose, &ray, 1.0, true)
                }

                /// First fraction of the segment `p → q` at least `depth > 0` inside, in closed
                /// form for a box or a ball (`None` otherwise: the caller searches).
                pub fn entry_at_depth(&self, p: &[f64], q: &[f64], depth: f64) -> Option<Option<f64>> {
                    self.primitive.map(|prim| prim.entry_at_depth(p, q, depth))
                }
            }
        }
    };
}

colliders!(geometry2, parry2d_f64, 2, super::polytope2);
colliders!(geometry3, parry3d_f64, 3, super::polytope3);

fn polytope2(region: &Region) -> Result<Box<dyn parry2d_f64::shape::Shape>> {
    use parry2d_f64::math::Vector;
    match region {
        Region::Polygon { vertices } => {
            let pts: Vec<Vector> = vertices.iter().map(|v| Vector::new(v[0], v[1])).collect();
            match parry2d_f64::shape::ConvexPolygon::from_convex_hull(&pts) {
                Some(s) => Ok(Box::new(s)),
                None => Err(Error::invalid("polygon vertices", "the points do not span an area")),
            }
        }
        other => Err(Error::invalid("obstacle", format!("a {} is not a 2-D shape", other.kind()))),
    }
}

fn polytope3(region: &Region) -> Result<Box<dyn parry3d_f64::shape::Shape>> {
    use parry3d_f64::math::Vector;
    match region {
        Region::Polyhedron { vertices } => {
            let pts: Vec<Vector> = vertices.iter().map(|v| Vector::new(v[0], v[1], v[2])).collect();
            match parry3d_f64::shape::ConvexPolyhedron::from_convex_hull(&pts) {
                Some(s) => Ok(Box::new(s)),
                None => Err(Error::invalid("polyhedron vertices", "the points do not span a solid (coplanar?)")),
            }
        }
        other => Err(Error::invalid("obstacle", format!("a {} is not a 3-D shape", other.kind()))),
    }
}

/// Colliders of either dimension.
enum Colliders {
    Two(Vec<geometry2::Collider>),
    Three(Vec<geometry3::Collider>),
}

impl Colliders {
    fn build(dim: usize, regions: &[Region]) -> Result<Self> {
        Ok(match dim {
            2 => Colliders::Two(regions.iter().map(geometry2::Collider::new).collect::<Result<_>>()?),
            _ => Colliders::Three(regions.iter().map(geometry3::Collider::new).collect::<Result<_>>()?),
        })
    }
}

/// What a [`World`] is made of: the serialisable part.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WorldSpec {
    /// Lower corner of the workspace.
    pub lower: Vec<f64>,
    /// Upper corner of the workspace.
    pub upper: Vec<f64>,
    /// Obstacles: closed convex sets.
    pub obstacles: Vec<Region>,
    /// Radius of the robot's disc or sphere (0: a point robot).
    pub robot_radius: f64,
}

/// A 2-D or 3-D workspace with convex obstacles and a round robot.
///
/// The free set is the set of robot centres inside the workspace box whose distance to every
/// (closed) obstacle exceeds the robot's radius. Motions are straight segments checked exactly:
/// the robot's disc or sphere swept along the segment must not touch an obstacle.
///
/// # Example
/// ```
/// use safeplan_core::{sets::Region, world::World};
/// let wall = Region::new_box(vec![0.4, -0.1], vec![0.6, 0.7]).unwrap();
/// let world = World::new(vec![0.0, 0.0], vec![1.0, 1.0], vec![wall], 0.0).unwrap();
/// assert!(world.is_free(&[0.1, 0.1]));
/// assert!(!world.motion_free(&[0.3, 0.3], &[0.7, 0.3]));
/// ```
#[derive(Serialize, Deserialize)]
#[serde(try_from = "WorldSpec", into = "WorldSpec")]
pub struct World {
    spec: WorldSpec,
    colliders: Colliders,
}

impl Clone for World {
    fn clone(&self) -> Self {
        World::from_spec(self.spec.clone()).expect("a valid world rebuilds")
    }
}

impl std::fmt::Debug for World {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.spec.fmt(f)
    }
}

impl From<World> for WorldSpec {
    fn from(w: World) -> Self {
        w.spec
    }
}

impl TryFrom<WorldSpec> for World {
    type Error = Error;
    fn try_from(spec: WorldSpec) -> Result<Self> {
        World::from_spec(spec)
    }
}

/// Largest magnitude of a number describing a world (a coordinate of the workspace or of an
/// obstacle, the robot radius) or a goal: beyond it squared distances overflow and the
/// geometry's answers stop meaning anything (at `1e300` a point a `Ball` reports outside was
/// in the goal for the planner).
pub const MAX_COORDINATE: f64 = 1e150;

/// Smallest side of the workspace relative to the largest magnitude of its corners: below it the
/// positions inside are resolved to less than about `2e-7` of the side (`f64` round-off,
/// `2.2e-16`, over this ratio).
pub const MIN_RELATIVE_EXTENT: f64 = 1e-9;

/// Checks that the numbers of `region` (named `what`) lie within [`MAX_COORDINATE`].
///
/// # Errors
/// [`Error::InvalidParameter`] naming `what` and the magnitude.
pub(crate) fn check_magnitude(what: &str, region: &Region) -> Result<()> {
    let m = region.magnitude();
    if m > MAX_COORDINATE {
        return Err(Error::invalid(what, format!("coordinates and radii must lie within ±{MAX_COORDINATE:e}, got {m:e}")));
    }
    Ok(())
}

impl World {
    /// A validated world.
    ///
    /// # Errors
    /// A dimension other than 2 or 3, an inverted or non-finite box, a negative robot radius,
    /// obstacles of another dimension, numbers beyond [`MAX_COORDINATE`], sides below
    /// [`MIN_RELATIVE_EXTENT`] of the corners' magnitude, or an empty free set (checked on a
    /// coarse grid).
    pub fn new(lower: Vec<f64>, upper: Vec<f64>, obstacles: Vec<Region>, robot_radius: f64) -> Result<Self> {
        World::from_spec(WorldSpec { lower, upper, obstacles, robot_radius })
    }

    fn from_spec(spec: WorldSpec) -> Result<Self> {
        let dim = spec.lower.len();
        if dim != 2 && dim != 3 {
            return Err(Error::dims("world lower", "length 2 or 3", format!("length {dim}")));
        }
        Region::new_box(spec.lower.clone(), spec.upper.clone())?;
        if let Some(i) = (0..dim).find(|&i| spec.lower[i] >= spec.upper[i]) {
            return Err(Error::invalid("world", format!("the workspace has zero extent along axis {i}")));
        }
        if !(spec.robot_radius.is_finite() && spec.robot_radius >= 0.0) {
            return Err(Error::invalid("robot_radius", format!("must be finite and ≥ 0, got {}", spec.robot_radius)));
        }
        let scale = spec.lower.iter().chain(&spec.upper).fold(0.0f64, |m, v| m.max(v.abs()));
        if scale > MAX_COORDINATE {
            return Err(Error::invalid("world", format!("the workspace's corners must lie within ±{MAX_COORDINATE:e}, got {scale:e}")));
        }
        if let Some(i) = (0..dim).find(|&i| spec.upper[i] - spec.lower[i] < MIN_RELATIVE_EXTENT * scale) {
            return Err(Error::invalid(
                "world",
                format!(
                    "the workspace's side {:e} along axis {i} is below {MIN_RELATIVE_EXTENT:e} of its corners' magnitude {scale:e}: \
                     positions there lose their precision (move the origin nearer)",
                    spec.upper[i] - spec.lower[i]
                ),
            ));
        }
        if spec.robot_radius > MAX_COORDINATE {
            return Err(Error::invalid("robot_radius", format!("must be at most {MAX_COORDINATE:e}, got {:e}", spec.robot_radius)));
        }
        for (k, o) in spec.obstacles.iter().enumerate() {
            if o.dim() != dim {
                return Err(Error::dims(format!("obstacle {k}"), format!("{dim}-D coordinates"), format!("a {}-D {}", o.dim(), o.kind())));
            }
            check_magnitude(&format!("obstacle {k}"), o)?;
        }
        let colliders = Colliders::build(dim, &spec.obstacles)?;
        let world = World { spec, colliders };
        if !world.has_free_space() {
            return Err(Error::InvalidProblem("the free space is empty: obstacles and the robot radius cover the whole workspace".into()));
        }
        Ok(world)
    }

    fn has_free_space(&self) -> bool {
        let dim = self.dim();
        let per_axis: usize = if dim == 2 { 200 } else { 40 };
        let total = per_axis.pow(dim as u32);
        let mut p = vec![0.0; dim];
        (0..total).any(|k| {
            let mut r = k;
            for a in 0..dim {
                let t = ((r % per_axis) as f64 + 0.5) / per_axis as f64;
                r /= per_axis;
                p[a] = self.spec.lower[a] + t * (self.spec.upper[a] - self.spec.lower[a]);
            }
            self.is_free(&p)
        })
    }

    /// The serialisable description.
    pub fn spec(&self) -> &WorldSpec {
        &self.spec
    }

    /// Workspace dimension (2 or 3).
    pub fn dim(&self) -> usize {
        self.spec.lower.len()
    }

    /// Lower corner.
    pub fn lower(&self) -> &[f64] {
        &self.spec.lower
    }

    /// Upper corner.
    pub fn upper(&self) -> &[f64] {
        &self.spec.upper
    }

    /// Robot radius.
    pub fn robot_radius(&self) -> f64 {
        self.spec.robot_radius
    }

    /// Obstacles.
    pub fn obstacles(&self) -> &[Region] {
        &self.spec.obstacles
    }

    /// Whether `p` lies in the closed workspace box.
    pub fn in_bounds(&self, p: &[f64]) -> bool {
        (0..self.dim()).all(|a| p[a] >= self.spec.lower[a] && p[a] <= self.spec.upper[a])
    }

    /// Whether `p` is inside the workspace by at least `pad` (`pad = 0`: [`World::in_bounds`]).
    pub fn in_bounds_by(&self, p: &[f64], pad: f64) -> bool {
        (0..self.dim()).all(|a| p[a] >= self.spec.lower[a] + pad && p[a] <= self.spec.upper[a] - pad)
    }

    /// Signed distance from `p` to the nearest obstacle: negative inside one (minus the depth),
    /// +∞ without obstacles.
    pub fn obstacle_distance(&self, p: &[f64]) -> f64 {
        match &self.colliders {
            Colliders::Two(c) => c.iter().map(|o| o.signed_distance(p)).fold(f64::INFINITY, f64::min),
            Colliders::Three(c) => c.iter().map(|o| o.signed_distance(p)).fold(f64::INFINITY, f64::min),
        }
    }

    /// The point nearest to `p` on the obstacles (closed solids: `p` itself inside one) or on
    /// the boundary of the workspace box, whichever is nearer, and its distance from `p`.
    /// Ties go to the obstacles, in their order, then to the lower axis and bound.
    pub fn nearest_obstacle_or_boundary(&self, p: &[f64]) -> (Vec<f64>, f64) {
        let k = self.dim();
        let mut best: (Vec<f64>, f64) = (p[..k].to_vec(), f64::INFINITY);
        let mut consider = |q: Vec<f64>| {
            let d = dist(&q, &p[..k]);
            if d < best.1 {
                best = (q, d);
            }
        };
        match &self.colliders {
            Colliders::Two(c) => c.iter().for_each(|o| consider(o.closest_point(p))),
            Colliders::Three(c) => c.iter().for_each(|o| consider(o.closest_point(p))),
        }
        let clamped: Vec<f64> = (0..k).map(|a| p[a].clamp(self.spec.lower[a], self.spec.upper[a])).collect();
        for a in 0..k {
            for bound in [self.spec.lower[a], self.spec.upper[a]] {
                let mut q = clamped.clone();
                q[a] = bound;
                consider(q);
            }
        }
        best
    }

    /// Whether `hit` holds for one of the surfaces the robot at the free position `p` must not
    /// cross: each obstacle nearer than `within` (the unit direction from `p` to its nearest
    /// point, and the clearance there: distance minus the robot radius) and each face of the
    /// workspace box nearer than `within` (its outward normal and the distance to it). With
    /// `obstacles` false only the faces are looked at (the caller knows every obstacle is
    /// farther than `within`).
    pub fn any_barrier(&self, p: &[f64], within: f64, obstacles: bool, mut hit: impl FnMut(&[f64], f64) -> bool) -> bool {
        let k = self.dim();
        let r = self.spec.robot_radius;
        let mut toward = [0.0; 3];
        let mut obstacle = |q: &[f64]| {
            let d = dist(q, &p[..k]);
            if d - r >= within || d == 0.0 {
                return false;
            }
            for a in 0..k {
                toward[a] = (q[a] - p[a]) / d;
            }
            hit(&toward[..k], d - r)
        };
        let near_obstacle = obstacles
            && match &self.colliders {
                Colliders::Two(c) => c.iter().any(|o| {
                    let mut q = [0.0; 3];
                    o.closest_point_into(p, &mut q);
                    obstacle(&q[..k])
                }),
                Colliders::Three(c) => c.iter().any(|o| {
                    let mut q = [0.0; 3];
                    o.closest_point_into(p, &mut q);
                    obstacle(&q[..k])
                }),
            };
        if near_obstacle {
            return true;
        }
        for a in 0..k {
            for (side, gap) in [(-1.0, p[a] - self.spec.lower[a]), (1.0, self.spec.upper[a] - p[a])] {
                if gap < within {
                    let mut normal = [0.0; 3];
                    normal[a] = side;
                    if hit(&normal[..k], gap) {
                        return true;
                    }
                }
            }
        }
        false
    }

    /// Signed obstacle distance minus the robot radius: positive where the robot fits.
    pub fn clearance(&self, p: &[f64]) -> f64 {
        self.obstacle_distance(p) - self.spec.robot_radius
    }

    /// Whether a robot centred at `p` is inside the workspace and touches no obstacle.
    pub fn is_free(&self, p: &[f64]) -> bool {
        self.in_bounds(p) && self.point_clear(p)
    }

    fn point_clear(&self, p: &[f64]) -> bool {
        let r = self.spec.robot_radius;
        match &self.colliders {
            Colliders::Two(c) => c.iter().all(|o| if r == 0.0 { !o.contains(p) } else { o.distance(p) > r }),
            Colliders::Three(c) => c.iter().all(|o| if r == 0.0 { !o.contains(p) } else { o.distance(p) > r }),
        }
    }

    /// Whether the straight motion `p → q` stays free: both ends in the workspace (a box, so
    /// the whole segment is) and the swept robot touches no obstacle. Exact (parry), not sampled.
    pub fn motion_free(&self, p: &[f64], q: &[f64]) -> bool {
        self.motion_free_with(p, q, None, None)
    }

    /// [`World::motion_free`] with the end points' clearances when the caller has them: if the
    /// two free balls around the ends cover the segment no exact query is needed.
    pub fn motion_free_with(&self, p: &[f64], q: &[f64], clearance_p: Option<f64>, clearance_q: Option<f64>) -> bool {
        self.motion_free_padded(p, q, clearance_p, clearance_q, 0.0)
    }

    /// [`World::motion_free_with`] for a curved motion that stays within `pad` of the segment
    /// `p → q` (its chord): the band of that width around the segment must be free and inside
    /// the workspace.
    pub fn motion_free_padded(&self, p: &[f64], q: &[f64], clearance_p: Option<f64>, clearance_q: Option<f64>, pad: f64) -> bool {
        if !(self.in_bounds_by(p, pad) && self.in_bounds_by(q, pad)) {
            return false;
        }
        let cp = clearance_p.unwrap_or_else(|| self.clearance(p));
        if cp <= pad {
            return false;
        }
        let len = dist(&p[..self.dim()], &q[..self.dim()]);
        if cp > len + pad {
            return true;
        }
        let cq = clearance_q.unwrap_or_else(|| self.clearance(q));
        if cq <= pad {
            return false;
        }
        if cp + cq > len + 2.0 * pad {
            return true;
        }
        let r = self.spec.robot_radius + pad;
        match &self.colliders {
            Colliders::Two(c) => !c.iter().any(|o| o.swept_hit(p, q, r)),
            Colliders::Three(c) => !c.iter().any(|o| o.swept_hit(p, q, r)),
        }
    }

    /// Whether the convex hull of the positions `points` (row-major `k × dim`) stays free:
    /// inside the workspace and clear of every obstacle by the robot radius. The swept set of a
    /// motion under every disturbance of a polytope is such a hull (the motion is affine in the
    /// disturbance). The hull is never built: GJK works on the points' support function, so
    /// degenerate hulls (collinear or coplanar points) need no special case.
    pub fn hull_free(&self, points: &[f64]) -> bool {
        self.hull_free_padded(points, 0.0)
    }

    /// [`World::hull_free`] for curved motions that stay within `pad` of the hull: the hull
    /// grown by `pad` must be free and inside the workspace.
    pub fn hull_free_padded(&self, points: &[f64], pad: f64) -> bool {
        let dim = self.dim();
        if !points.chunks_exact(dim).all(|p| self.in_bounds_by(p, pad)) {
            return false;
        }
        let r = self.spec.robot_radius + pad;
        match &self.colliders {
            Colliders::Two(c) => !c.iter().any(|o| o.hull_hit(&geometry2::Cloud(points), r)),
            Colliders::Three(c) => !c.iter().any(|o| o.hull_hit(&geometry3::Cloud(points), r)),
        }
    }

    /// First fraction `s ∈ [0, 1]` at which the segment `p → q` enters the closed `region`
    /// (a goal), or `None`. A region of lower dimension than the world is not allowed.
    pub fn first_entry(&self, region: &GoalRegion, p: &[f64], q: &[f64]) -> Option<f64> {
        region.first_entry(p, q)
    }
}

/// A goal region on the position coordinates, with exact first-entry queries.
#[derive(Serialize, Deserialize)]
#[serde(try_from = "Region", into = "Region")]
pub struct GoalRegion {
    region: Region,
    collider: GoalCollider,
}

enum GoalCollider {
    Two(geometry2::Collider),
    Three(geometry3::Collider),
}

impl Clone for GoalRegion {
    fn clone(&self) -> Self {
        GoalRegion::new(self.region.clone()).expect("a valid goal rebuilds")
    }
}

impl std::fmt::Debug for GoalRegion {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.region.fmt(f)
    }
}

impl From<GoalRegion> for Region {
    fn from(g: GoalRegion) -> Self {
        g.region
    }
}

impl TryFrom<Region> for GoalRegion {
    type Error = Error;
    fn try_from(r: Region) -> Result<Self> {
        GoalRegion::new(r)
    }
}

impl GoalRegion {
    /// A goal from a validated region of dimension 2 or 3.
    ///
    /// # Errors
    /// A region of another dimension, or an empty ball.
    pub fn new(region: Region) -> Result<Self> {
        if let Region::Ball { radius, .. } = &region {
            if *radius <= 0.0 {
                return Err(Error::invalid("goal radius", format!("must be positive, got {radius}")));
            }
        }
        let collider = match region.dim() {
            2 => GoalCollider::Two(geometry2::Collider::new(&region)?),
            3 => GoalCollider::Three(geometry3::Collider::new(&region)?),
            d => return Err(Error::dims("goal", "2 or 3 coordinates", format!("{d}"))),
        };
        Ok(GoalRegion { region, collider })
    }

    /// The region.
    pub fn region(&self) -> &Region {
        &self.region
    }

    /// Dimension.
    pub fn dim(&self) -> usize {
        self.region.dim()
    }

    /// Whether the closed goal contains position `p`.
    pub fn contains(&self, p: &[f64]) -> bool {
        match &self.collider {
            GoalCollider::Two(c) => c.contains(p),
            GoalCollider::Three(c) => c.contains(p),
        }
    }

    /// Distance from position `p` to the goal (0 inside).
    pub fn distance(&self, p: &[f64]) -> f64 {
        match &self.collider {
            GoalCollider::Two(c) => c.distance(p),
            GoalCollider::Three(c) => c.distance(p),
        }
    }

    /// The goal point nearest to position `p`.
    pub fn closest_point(&self, p: &[f64]) -> Vec<f64> {
        match &self.collider {
            GoalCollider::Two(c) => c.closest_point(p),
            GoalCollider::Three(c) => c.closest_point(p),
        }
    }

    /// First fraction `s ∈ [0, 1]` of `p → q` in the goal.
    pub fn first_entry(&self, p: &[f64], q: &[f64]) -> Option<f64> {
        match &self.collider {
            GoalCollider::Two(c) => c.entry(p, q),
            GoalCollider::Three(c) => c.entry(p, q),
        }
    }

    /// Signed distance from position `p` to the goal's boundary: negative inside.
    pub fn signed_distance(&self, p: &[f64]) -> f64 {
        match &self.collider {
            GoalCollider::Two(c) => c.signed_distance(p),
            GoalCollider::Three(c) => c.signed_distance(p),
        }
    }

    /// First fraction `s ∈ [0, 1]` of `p → q` at least `depth` inside the goal, or `None`.
    /// Why: a curved motion that strays up to `depth` from its chord is surely in the goal
    /// only where the chord is that deep in it; a chord that only grazes the goal can belong to
    /// an arc that misses it.
    pub fn first_entry_by(&self, p: &[f64], q: &[f64], depth: f64) -> Option<f64> {
        let entry = self.first_entry(p, q)?;
        if depth <= 0.0 {
            return Some(entry);
        }
        let closed_form = match &self.collider {
            GoalCollider::Two(c) => c.entry_at_depth(p, q, depth),
            GoalCollider::Three(c) => c.entry_at_depth(p, q, depth),
        };
        if let Some(found) = closed_form {
            return found;
        }
        let dim = self.dim();
        let at = |s: f64| -> f64 {
            let mut x = [0.0; 3];
            for i in 0..dim {
                x[i] = p[i] + s * (q[i] - p[i]);
            }
            self.signed_distance(&x[..dim]) + depth
        };
        // The goal is convex, so the signed distance is convex along the segment: find its
        // minimum by golden-section search, then the first crossing of −depth before it.
        let (mut lo, mut hi) = (entry, 1.0);
        let g = 0.5 * (5f64.sqrt() - 1.0);
        for _ in 0..60 {
            let (a, b) = (hi - g * (hi - lo), lo + g * (hi - lo));
            if at(a) <= at(b) {
                hi = b;
            } else {
                lo = a;
            }
        }
        let best = 0.5 * (lo + hi);
        if at(best) > 0.0 {
            return None;
        }
        let (mut lo, mut hi) = (entry, best);
        if at(lo) <= 0.0 {
            return Some(lo);
        }
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if at(mid) <= 0.0 {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        Some(hi)
    }
}

/// Checks a batch of points: `(m, dim)` row-major.
pub fn check_points(name: &str, flat: &[f64], dim: usize) -> Result<usize> {
    if dim == 0 || flat.len() % dim != 0 {
        return Err(Error::dims(name, format!("shape (m, {dim})"), format!("{} values", flat.len())));
    }
    ensure_finite(name, flat)?;
    Ok(flat.len() / dim)
}

/// Checks a single point's length and values.
pub fn check_point(name: &str, p: &[f64], dim: usize) -> Result<()> {
    ensure_len(name, p, dim)?;
    ensure_finite(name, p)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn b2() -> World {
        World::new(vec![0.0, 0.0], vec![1.0, 1.0], vec![Region::new_box(vec![0.4, -0.1], vec![0.6, 0.7]).unwrap()], 0.0).unwrap()
    }

    #[test]
    fn thin_wall_blocks_motion() {
        let wall = Region::new_box(vec![0.49, 0.0], vec![0.51, 1.0]).unwrap();
        let w = World::new(vec![0.0, 0.0], vec![1.0, 1.0], vec![wall], 0.0).unwrap();
        assert!(!w.motion_free(&[0.45, 0.5], &[0.55, 0.5]));
        assert!(w.motion_free(&[0.45, 0.5], &[0.48, 0.9]));
    }

    #[test]
    fn swept_disc_respects_radius() {
        let wall = Region::new_box(vec![0.49, 0.0], vec![0.51, 0.5]).unwrap();
        let w = World::new(vec![0.0, 0.0], vec![1.0, 1.0], vec![wall], 0.05).unwrap();
        // Passing 0.03 above the wall's end: the centre's path is free, the disc is not.
        assert!(!w.motion_free(&[0.3, 0.53], &[0.7, 0.53]));
        assert!(w.motion_free(&[0.3, 0.56], &[0.7, 0.56]));
    }

    #[test]
    fn segment_queries_agree_with_dense_sampling() {
        let w = b2();
        let mut seed = 12345u64;
        let mut next = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..2000 {
            let p = [next(), next()];
            let q = [next(), next()];
            if !w.is_free(&p) || !w.is_free(&q) {
                continue;
            }
            let dense = (0..=4000).all(|k| {
                let t = k as f64 / 4000.0;
                w.is_free(&[p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])])
            });
            let exact = w.motion_free(&p, &q);
            // Dense sampling can miss a corner clip; the exact query never says free when a sample collides.
            assert!(!exact || dense, "exact says free, dense sampling found a collision: {p:?} -> {q:?}");
        }
    }

    #[test]
    fn hull_check_catches_a_corner_between_vertices() {
        let w = b2();
        // The fan from (0.3, 0.68) to a point above the box and one left of it: each segment
        // passes the corner (0.4, 0.7), their hull holds it.
        let fan = [0.3, 0.68, 0.5, 0.75, 0.39, 0.6];
        assert!(w.motion_free(&fan[0..2], &fan[2..4]) && w.motion_free(&fan[0..2], &fan[4..6]));
        assert!(!w.hull_free(&fan));
        assert!(w.hull_free(&[0.1, 0.1, 0.2, 0.1, 0.15, 0.2]));
    }

    use crate::test_support::uniform_numbers as lcg;

    /// A box's closed-form distances against parry's projection onto the same box given as a
    /// polygon (which has no closed form here).
    #[test]
    fn closed_form_box_agrees_with_parry() {
        let boxed =
            World::new(vec![0.0, 0.0], vec![1.0, 1.0], vec![Region::new_box(vec![0.4, -0.1], vec![0.6, 0.7]).unwrap()], 0.01).unwrap();
        let corners = vec![[0.4, -0.1], [0.6, -0.1], [0.6, 0.7], [0.4, 0.7]];
        let polygon = World::new(vec![0.0, 0.0], vec![1.0, 1.0], vec![Region::Polygon { vertices: corners }], 0.01).unwrap();
        for p in lcg(4000, 3).chunks_exact(2) {
            assert!((boxed.clearance(p) - polygon.clearance(p)).abs() < 1e-12, "at {p:?}");
            let (a, b) = (boxed.nearest_obstacle_or_boundary(p), polygon.nearest_obstacle_or_boundary(p));
            assert!(dist(&a.0, &b.0) < 1e-12 && (a.1 - b.1).abs() < 1e-12, "at {p:?}");
            assert_eq!(boxed.is_free(p), polygon.is_free(p));
        }
    }

    /// A ball's and a box's closed forms against parry's projection onto the same shapes.
    #[test]
    fn closed_forms_agree_with_parry_projections() {
        let regions = [Region::new_ball(vec![0.3, 0.6], 0.15).unwrap(), Region::new_box(vec![0.4, -0.1], vec![0.6, 0.7]).unwrap()];
        for region in &regions {
            let c = geometry2::Collider::new(region).unwrap();
            let (pose, shape) = c.parts();
            for p in lcg(2000, 9).chunks_exact(2) {
                let proj = shape.project_point(pose, geometry2::vector(p), true);
                let mut q = [0.0; 3];
                c.closest_point_into(p, &mut q);
                assert!((q[0] - proj.point.x).abs() < 1e-12 && (q[1] - proj.point.y).abs() < 1e-12, "at {p:?}");
                let depth = shape.project_point(pose, geometry2::vector(p), false);
                let d = (depth.point - geometry2::vector(p)).length();
                assert!((c.signed_distance(p) - if depth.is_inside { -d } else { d }).abs() < 1e-12, "at {p:?}");
                assert_eq!(c.contains(p), shape.contains_point(pose, geometry2::vector(p)));
            }
            // First entries of segments against parry's solid ray cast.
            let r = lcg(4000, 13);
            let mut entered = 0;
            for s in r.chunks_exact(4) {
                let (p, q) = ([s[0], s[1]], [s[2], s[3]]);
                let (a, b) = (geometry2::vector(&p), geometry2::vector(&q));
                let want = if shape.contains_point(pose, a) {
                    Some(0.0)
                } else {
                    shape.cast_ray(pose, &parry2d_f64::query::Ray::new(a, b - a), 1.0, true)
                };
                let got = c.entry(&p, &q);
                assert_eq!(got.is_some(), want.is_some(), "{p:?} -> {q:?}");
                if let (Some(g), Some(w)) = (got, want) {
                    assert!((g - w).abs() < 1e-9, "{g} vs {w}");
                    entered += 1;
                }
            }
            assert!(entered > 50, "{entered}");
        }
    }

    /// The hull check on the points' support function against parry's own convex hull of them.
    #[test]
    fn hull_check_agrees_with_parry_hulls() {
        let obstacles = vec![
            Region::new_box(vec![0.4, -0.1], vec![0.6, 0.7]).unwrap(),
            Region::new_ball(vec![0.25, 0.8], 0.08).unwrap(),
            Region::Polygon { vertices: vec![[0.7, 0.2], [0.9, 0.25], [0.8, 0.4]] },
        ];
        let w = World::new(vec![0.0, 0.0], vec![1.0, 1.0], obstacles.clone(), 0.02).unwrap();
        let colliders: Vec<geometry2::Collider> = obstacles.iter().map(|o| geometry2::Collider::new(o).unwrap()).collect();
        let r = lcg(6000, 5);
        let (mut hits, mut misses) = (0, 0);
        for (t, c) in r.chunks_exact(12).enumerate() {
            // Five points within 0.15 of a random centre.
            let centre = [0.1 + 0.8 * c[0], 0.1 + 0.8 * c[1]];
            let pts: Vec<f64> =
                (0..5).flat_map(|k| [centre[0] + 0.3 * (c[2 + 2 * k] - 0.5), centre[1] + 0.3 * (c[3 + 2 * k] - 0.5)]).collect();
            let vs: Vec<parry2d_f64::math::Vector> = pts.chunks_exact(2).map(geometry2::vector).collect();
            let hull = parry2d_f64::shape::ConvexPolygon::from_convex_hull(&vs).unwrap();
            let pad = 0.01 * (t % 3) as f64;
            let parry_hit = colliders.iter().any(|o| {
                let (pose, shape) = o.parts();
                parry2d_f64::query::distance(&parry2d_f64::math::Pose::IDENTITY, &hull, pose, shape).unwrap().distance <= 0.02 + pad
            });
            let inside = pts.chunks_exact(2).all(|p| w.in_bounds_by(p, pad));
            assert_eq!(w.hull_free_padded(&pts, pad), inside && !parry_hit, "hull {t}");
            if parry_hit {
                hits += 1;
            } else {
                misses += 1;
            }
        }
        assert!(hits > 50 && misses > 50, "{hits} hits, {misses} misses");
    }

    #[test]
    fn clearance_at_a_ball_centre_is_not_free() {
        let ball = Region::new_ball(vec![0.5, 0.5], 0.1).unwrap();
        let w = World::new(vec![0.0, 0.0], vec![1.0, 1.0], vec![ball], 0.0).unwrap();
        assert!((w.clearance(&[0.5, 0.5]) + 0.1).abs() < 1e-8);
        assert!(!w.motion_free(&[0.5, 0.5], &[0.5, 0.52]));
    }

    #[test]
    fn clearance_is_signed() {
        let w = b2();
        assert!((w.clearance(&[0.5, 0.3]) + 0.1).abs() < 1e-12);
        assert!((w.clearance(&[0.3, 0.3]) - 0.1).abs() < 1e-12);
        assert!((w.clearance(&[0.3, 0.8]) - 0.1f64.hypot(0.1)).abs() < 1e-12);
    }

    #[test]
    fn goal_entry_fraction() {
        let g = GoalRegion::new(Region::new_ball(vec![0.8, 0.8], 0.1).unwrap()).unwrap();
        let s = g.first_entry(&[0.5, 0.8], &[0.9, 0.8]).unwrap();
        assert!((s - 0.5).abs() < 1e-12);
        assert_eq!(g.first_entry(&[0.8, 0.8], &[0.9, 0.8]), Some(0.0));
        assert_eq!(g.first_entry(&[0.1, 0.1], &[0.2, 0.1]), None);
    }

    #[test]
    fn goal_entry_at_a_depth() {
        let g = GoalRegion::new(Region::new_ball(vec![0.8, 0.8], 0.1).unwrap()).unwrap();
        // 0.02 inside the disc of radius 0.1: the disc of radius 0.08, entered at x = 0.72.
        let s = g.first_entry_by(&[0.5, 0.8], &[0.9, 0.8], 0.02).unwrap();
        assert!((s - 0.55).abs() < 1e-9, "{s}");
        // A chord that dips 0.005 into the goal is not 0.01 deep in it.
        assert!(g.first_entry(&[0.5, 0.705], &[1.1, 0.705]).is_some());
        assert_eq!(g.first_entry_by(&[0.5, 0.705], &[1.1, 0.705], 0.01), None);
        // Already deep inside at the start.
        assert_eq!(g.first_entry_by(&[0.8, 0.8], &[0.9, 0.8], 0.05), Some(0.0));
        let square = GoalRegion::new(Region::new_box(vec![0.6, 0.6], vec![1.0, 1.0]).unwrap()).unwrap();
        let s = square.first_entry_by(&[0.5, 0.8], &[0.9, 0.8], 0.05).unwrap();
        assert!((s - 0.375).abs() < 1e-9, "{s}");
    }

    #[test]
    fn empty_free_space_is_an_error() {
        let all = Region::new_box(vec![-1.0, -1.0], vec![2.0, 2.0]).unwrap();
        assert!(matches!(World::new(vec![0.0, 0.0], vec![1.0, 1.0], vec![all], 0.0), Err(Error::InvalidProblem(_))));
    }

    #[test]
    fn three_d_polyhedron() {
        let tet = Region::new_polyhedron(vec![[0.4, 0.4, 0.4], [0.6, 0.4, 0.4], [0.4, 0.6, 0.4], [0.4, 0.4, 0.6]]).unwrap();
        let w = World::new(vec![0.0; 3], vec![1.0; 3], vec![tet], 0.0).unwrap();
        assert!(!w.is_free(&[0.45, 0.45, 0.45]));
        assert!(w.is_free(&[0.1, 0.1, 0.1]));
        assert!(!w.motion_free(&[0.45, 0.45, 0.1], &[0.45, 0.45, 0.9]));
    }
}
