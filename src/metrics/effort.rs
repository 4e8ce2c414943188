//! Muscle effort from the actuator torques: the comfort index seed 000 proposes as future work (§5).
//! Per actuated DOF, ∫τ²dt (N²·m²·s, effort of holding) and ∫|τ·q̇|dt (J, mechanical work of the
//! muscles, positive and negative alike); totals are sums over the DOFs.

/// The effort measures of one DOF.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct Effort {
    /// ∫τ²dt (N²·m²·s; N²·s for a prismatic DOF).
    pub torque_sq_integral: f64,
    /// ∫|τ·q̇|dt (J).
    pub absolute_work_j: f64,
    /// r.m.s. of τ (N·m, or N).
    pub torque_rms: f64,
}

/// Integrates the measures from sampled torques and rates (same length, step `dt_s`), by the
/// trapezoidal rule.
pub fn effort(torque: &[f64], rate: &[f64], dt_s: f64) -> Effort {
    assert_eq!(torque.len(), rate.len(), "torque and rate must have the same length");
    let n = torque.len();
    if n < 2 {
        return Effort::default();
    }
    let trapezoid =
        |f: &dyn Fn(usize) -> f64| -> f64 { (0..n - 1).map(|i| 0.5 * (f(i) + f(i + 1))).sum::<f64>() * dt_s };
    let sq = trapezoid(&|i| torque[i] * torque[i]);
    Effort {
        torque_sq_integral: sq,
        absolute_work_j: trapezoid(&|i| (torque[i] * rate[i]).abs()),
        torque_rms: (sq / ((n - 1) as f64 * dt_s)).sqrt(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// τ = T sin ωt against q̇ = W cos ωt over whole periods: ∫τ² = T²·t/2, ∫|τq̇| = T·W·t/π.
    #[test]
    fn closed_forms_of_a_sinusoidal_actuator() {
        let (t_amp, w_amp, f, dt) = (3.0, 0.5, 2.0, 1e-4);
        let n = (5.0 / dt) as usize + 1;
        let w = std::f64::consts::TAU * f;
        let tau: Vec<f64> = (0..n).map(|i| t_amp * (w * i as f64 * dt).sin()).collect();
        let rate: Vec<f64> = (0..n).map(|i| w_amp * (w * i as f64 * dt).cos()).collect();
        let e = effort(&tau, &rate, dt);
        assert!((e.torque_sq_integral - t_amp * t_amp * 5.0 / 2.0).abs() < 1e-6);
        assert!((e.absolute_work_j - t_amp * w_amp * 5.0 / std::f64::consts::PI).abs() < 1e-4);
        assert!((e.torque_rms - t_amp / 2f64.sqrt()).abs() < 1e-6);
    }
}
