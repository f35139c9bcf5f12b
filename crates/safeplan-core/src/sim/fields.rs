//! True disturbance fields for simulation (unknown to the controller): `uniform`, `vortex` and
//! `grid` in the workspace's 2-D coordinates, as docs/design.md ("Simulation and Monte Carlo") defines them.

use serde::{Deserialize, Serialize};

use crate::error::{ensure_finite, ensure_len, Error, Result};
use crate::sets::grid_cell;

/// A disturbance field `d(x)` over the position coordinates.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Field {
    /// `d(x) = value`.
    Uniform {
        /// The constant disturbance.
        value: Vec<f64>,
    },
    /// `d(x) = strength · R₉₀(x − c) / max(|x − c|, core_radius)`: a counter-clockwise vortex
    /// with `|d| ≤ strength`.
    Vortex {
        /// Centre c.
        center: [f64; 2],
        /// Peak speed.
        strength: f64,
        /// Radius inside which the speed falls off linearly to zero.
        core_radius: f64,
    },
    /// Values on a regular grid over `[lower, upper]`, bilinear inside and clamped outside.
    Grid {
        /// Lower corner.
        lower: [f64; 2],
        /// Upper corner.
        upper: [f64; 2],
        /// Grid points along x and y.
        shape: [usize; 2],
        /// Values, C order `(nx, ny, p)`.
        values: Vec<f64>,
        /// Disturbance dimension p.
        dim: usize,
    },
}

impl Field {
    /// The same field validated again, as its constructor would (for fields read from bytes).
    ///
    /// # Errors
    /// As [`Field::vortex`] and [`Field::grid`]; a uniform value that is empty or not finite.
    pub fn rebuilt(&self) -> Result<Self> {
        match self {
            Field::Uniform { value } => {
                if value.is_empty() {
                    return Err(Error::dims("uniform value", "at least one component", "none"));
                }
                ensure_finite("uniform value", value)?;
                Ok(self.clone())
            }
            Field::Vortex { center, strength, core_radius } => Field::vortex(*center, *strength, *core_radius),
            Field::Grid { lower, upper, shape, values, dim } => Field::grid(*lower, *upper, *shape, values.clone(), *dim),
        }
    }

    /// A validated vortex.
    ///
    /// # Errors
    /// Non-finite values, a negative strength or a non-positive core radius.
    pub fn vortex(center: [f64; 2], strength: f64, core_radius: f64) -> Result<Self> {
        ensure_finite("vortex center", &center)?;
        if !(strength.is_finite() && strength >= 0.0) {
            return Err(Error::invalid("vortex strength", format!("must be finite and ≥ 0, got {strength}")));
        }
        if !(core_radius.is_finite() && core_radius > 0.0) {
            return Err(Error::invalid("vortex core_radius", format!("must be finite and > 0, got {core_radius}")));
        }
        Ok(Field::Vortex { center, strength, core_radius })
    }

    /// A validated grid field.
    ///
    /// # Errors
    /// Fewer than two points per axis, values of the wrong length, non-finite values, or an
    /// inverted box.
    pub fn grid(lower: [f64; 2], upper: [f64; 2], shape: [usize; 2], values: Vec<f64>, dim: usize) -> Result<Self> {
        ensure_finite("grid lower", &lower)?;
        ensure_finite("grid upper", &upper)?;
        if lower[0] >= upper[0] || lower[1] >= upper[1] {
            return Err(Error::invalid("grid", "lower must be below upper on both axes"));
        }
        if shape[0] < 2 || shape[1] < 2 || dim == 0 {
            return Err(Error::dims(
                "grid values",
                "shape (nx, ny, p) with nx, ny ≥ 2 and p ≥ 1",
                format!("({}, {}, {dim})", shape[0], shape[1]),
            ));
        }
        ensure_len("grid values", &values, shape[0].saturating_mul(shape[1]).saturating_mul(dim))?;
        ensure_finite("grid values", &values)?;
        Ok(Field::Grid { lower, upper, shape, values, dim })
    }

    /// Dimension of the disturbance.
    pub fn dim(&self) -> usize {
        match self {
            Field::Uniform { value } => value.len(),
            Field::Vortex { .. } => 2,
            Field::Grid { dim, .. } => *dim,
        }
    }

    /// `d` at position `p`, written into `out`.
    pub fn eval(&self, p: &[f64], out: &mut [f64]) {
        match self {
            Field::Uniform { value } => out[..value.len()].copy_from_slice(value),
            Field::Vortex { center, strength, core_radius } => {
                let (dx, dy) = (p[0] - center[0], p[1] - center[1]);
                let scale = strength / dx.hypot(dy).max(*core_radius);
                out[0] = -dy * scale;
                out[1] = dx * scale;
            }
            Field::Grid { lower, upper, shape, values, dim } => {
                let mut idx = [0usize; 2];
                let mut frac = [0.0; 2];
                for a in 0..2 {
                    (idx[a], frac[a]) = grid_cell(p[a], lower[a], upper[a], shape[a]);
                }
                let at = |i: usize, j: usize, k: usize| values[(i * shape[1] + j) * dim + k];
                for k in 0..*dim {
                    let (i, j) = (idx[0], idx[1]);
                    let (fx, fy) = (frac[0], frac[1]);
                    out[k] = (1.0 - fx) * (1.0 - fy) * at(i, j, k)
                        + fx * (1.0 - fy) * at(i + 1, j, k)
                        + (1.0 - fx) * fy * at(i, j + 1, k)
                        + fx * fy * at(i + 1, j + 1, k);
                }
            }
        }
    }

    /// `sup |d|` over the plane (exact for uniform and vortex; over the grid nodes for a grid,
    /// which bounds the bilinear interpolant).
    pub fn sup_norm(&self) -> f64 {
        match self {
            Field::Uniform { value } => value.iter().map(|v| v * v).sum::<f64>().sqrt(),
            Field::Vortex { strength, .. } => *strength,
            Field::Grid { values, dim, .. } => values.chunks(*dim).map(|c| c.iter().map(|v| v * v).sum::<f64>().sqrt()).fold(0.0, f64::max),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vortex_is_bounded_and_counter_clockwise() {
        let v = Field::vortex([0.5, 0.5], 0.2, 0.1).unwrap();
        let mut d = [0.0; 2];
        v.eval(&[0.9, 0.5], &mut d);
        assert!((d[0]).abs() < 1e-15 && (d[1] - 0.2).abs() < 1e-12);
        v.eval(&[0.55, 0.5], &mut d);
        assert!((d[1] - 0.1).abs() < 1e-12);
        assert_eq!(v.sup_norm(), 0.2);
    }

    #[test]
    fn grid_is_bilinear_and_clamped() {
        // values (nx=2, ny=2, p=1): 0 at x=0, 1 at x=1.
        let g = Field::grid([0.0, 0.0], [1.0, 1.0], [2, 2], vec![0.0, 0.0, 1.0, 1.0], 1).unwrap();
        let mut d = [0.0];
        g.eval(&[0.25, 0.7], &mut d);
        assert!((d[0] - 0.25).abs() < 1e-12);
        g.eval(&[3.0, -1.0], &mut d);
        assert!((d[0] - 1.0).abs() < 1e-12);
        assert!(Field::grid([0.0, 0.0], [1.0, 1.0], [1, 2], vec![0.0, 0.0], 1).is_err());
    }
}
