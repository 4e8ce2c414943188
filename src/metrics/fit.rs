//! Model-fit criteria as functions of simulated and measured data.

/// Fitting bands of seed 001 §4.3 for its Eq. 2–3 (Hz): fore-aft, lateral, vertical.
pub const SEED001_FIT_BANDS_HZ: [[f64; 2]; 3] = [[0.18, 8.0], [0.36, 8.0], [1.0, 10.0]];

/// Seed 001 Eq. 2–3: Ref(f) = Gain_exp(f) + 0.05·mean(Gain_exp);
/// Crit = RMS over f of (Gain_exp − Gain_model)/(Ref·f²), over the measured frequencies within
/// `band_hz`. All three slices are on the same frequency grid.
pub fn seed001_criterion(
    freqs_hz: &[f64],
    gain_exp: &[f64],
    gain_model: &[f64],
    band_hz: [f64; 2],
) -> Result<f64, String> {
    if freqs_hz.len() != gain_exp.len() || freqs_hz.len() != gain_model.len() {
        return Err(format!(
            "the frequency grid ({}), measured gains ({}) and model gains ({}) differ in length",
            freqs_hz.len(),
            gain_exp.len(),
            gain_model.len()
        ));
    }
    let inside: Vec<usize> =
        (0..freqs_hz.len()).filter(|&i| freqs_hz[i] >= band_hz[0] && freqs_hz[i] <= band_hz[1]).collect();
    if inside.is_empty() {
        return Err(format!("no frequency lies in the band {:?} Hz", band_hz));
    }
    let mean_exp = inside.iter().map(|&i| gain_exp[i]).sum::<f64>() / inside.len() as f64;
    let sum_sq: f64 = inside
        .iter()
        .map(|&i| {
            let reference = gain_exp[i] + 0.05 * mean_exp;
            let e = (gain_exp[i] - gain_model[i]) / (reference * freqs_hz[i] * freqs_hz[i]);
            e * e
        })
        .sum();
    Ok((sum_sq / inside.len() as f64).sqrt())
}

/// Seed 000's objective (§4, Eq. 1): Σ over axes of ((a_sim − a_test)/a_test)² plus
/// 0.1·(max head–neck (C0–C1) yaw angle / 1.5)². The paper does not state the angle's unit; this takes
/// degrees. In its Tables 5–6 the objective less the peak terms is 0.003–0.063, a yaw of 0.25–1.2 in that
/// unit.
pub fn seed000_objective(sim: &[f64; 3], test: &[f64; 3], max_head_neck_yaw_deg: f64) -> f64 {
    let peaks: f64 = sim.iter().zip(test).map(|(s, t)| ((s - t) / t).powi(2)).sum();
    peaks + 0.1 * (max_head_neck_yaw_deg / 1.5).powi(2)
}
