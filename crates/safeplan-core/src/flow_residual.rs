//! The flow residual of one sensor interval: the constant disturbance under which the known
//! dynamics, integrated from the interval's first state with its held control, arrive at its
//! last state. Exact for a constant disturbance whatever the control does within the interval
//! (the built-in flows are affine in a constant `d`), it is what the learning loop learns from
//! and checks its games with, once per sensor sample, so it runs here rather than as hundreds
//! of small array operations in Python.

use crate::dynamics::Dynamics;

/// RK4 steps per interval (a unicycle turning at 4 rad/s over a 0.15 s control period:
/// position error below 1e-7).
pub const FLOW_SUBSTEPS: usize = 8;

/// RK4 of `x' = g(x, u) + E d` from `x` with `u` and `d` held for `dt`, in `FLOW_SUBSTEPS`
/// steps, written to `out`.
fn flow(dynamics: &Dynamics, x: &[f64], u: &[f64], d: &[f64], dt: f64, out: &mut [f64]) {
    held_rk4(dynamics, x, u, d, dt, FLOW_SUBSTEPS, out);
}

/// RK4 of `x' = g(x, u) + E d` from `x` with `u` and `d` held for `dt`, in `steps` steps,
/// written to `out` (also the reference the exact steppers are tested against).
pub(crate) fn held_rk4(dynamics: &Dynamics, x: &[f64], u: &[f64], d: &[f64], dt: f64, steps: usize, out: &mut [f64]) {
    let n = x.len();
    let h = dt / steps as f64;
    out.copy_from_slice(x);
    let (mut k1, mut k2, mut k3, mut k4, mut y) = (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    for _ in 0..steps {
        dynamics.rate(out, u, d, &mut k1);
        (0..n).for_each(|i| y[i] = out[i] + 0.5 * h * k1[i]);
        dynamics.rate(&y, u, d, &mut k2);
        (0..n).for_each(|i| y[i] = out[i] + 0.5 * h * k2[i]);
        dynamics.rate(&y, u, d, &mut k3);
        (0..n).for_each(|i| y[i] = out[i] + h * k3[i]);
        dynamics.rate(&y, u, d, &mut k4);
        (0..n).for_each(|i| out[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]));
    }
}

/// The flow residual of the interval from `x0` to `x1` (periodic coordinates unwrapped) under
/// the held control `u` over `dt > 0`: the disturbance `d` (least squares through the flow's
/// sensitivity to `d`, the minimum-norm solution where it is rank deficient) and the state
/// halfway along the motion under it, where the sample is placed. Returns `(middle, d)`.
pub fn flow_residual(dynamics: &Dynamics, x0: &[f64], u: &[f64], x1: &[f64], dt: f64) -> (Vec<f64>, Vec<f64>) {
    let (n, p) = (dynamics.state_dim(), dynamics.disturbance_dim());
    let mut free = vec![0.0; n];
    let mut d = vec![0.0; p];
    flow(dynamics, x0, u, &d, dt, &mut free);
    let mut moved = vec![0.0; n];
    let mut sensitivity = faer::Mat::<f64>::zeros(n, p);
    for j in 0..p {
        d.iter_mut().enumerate().for_each(|(k, v)| *v = if k == j { 1.0 } else { 0.0 });
        flow(dynamics, x0, u, &d, dt, &mut moved);
        (0..n).for_each(|i| sensitivity[(i, j)] = moved[i] - free[i]);
    }
    let pinv = match sensitivity.svd() {
        Ok(svd) => svd.pseudoinverse(),
        Err(_) => faer::Mat::<f64>::zeros(p, n),
    };
    for (j, v) in d.iter_mut().enumerate() {
        *v = (0..n).map(|i| pinv[(j, i)] * (x1[i] - free[i])).sum();
    }
    let mut middle = vec![0.0; n];
    flow(dynamics, x0, u, &d, 0.5 * dt, &mut middle);
    (middle, d)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_constant_disturbance_is_recovered_exactly() {
        let cases = [
            (Dynamics::single_integrator(2, 1.0).unwrap(), vec![0.2, 0.3], vec![0.5, -0.5], vec![0.07, -0.02]),
            (Dynamics::unicycle(0.5, 4.0).unwrap(), vec![0.2, 0.3, 1.0], vec![3.0], vec![0.04, 0.05]),
            (Dynamics::double_integrator(2, 1.0, 1.0).unwrap(), vec![0.2, 0.3, 0.1, -0.4], vec![0.3, 0.6], vec![-0.1, 0.08]),
        ];
        for (dynamics, x0, u, truth) in cases {
            let dt = 0.15;
            let mut x1 = vec![0.0; x0.len()];
            flow(&dynamics, &x0, &u, &truth, dt, &mut x1);
            let (middle, d) = flow_residual(&dynamics, &x0, &u, &x1, dt);
            for (a, b) in d.iter().zip(&truth) {
                assert!((a - b).abs() < 1e-9, "{dynamics:?}: {d:?} against {truth:?}");
            }
            let mut half = vec![0.0; x0.len()];
            flow(&dynamics, &x0, &u, &truth, 0.5 * dt, &mut half);
            for (a, b) in middle.iter().zip(&half) {
                assert!((a - b).abs() < 1e-9);
            }
        }
    }
}
