use ridesweep::excitation::RandomWideband;
use ridesweep::model::*;
use ridesweep::solver::*;
fn main() {
    let model = assemble_ehm(Subject::ehm_m50(), Posture::erect_high(), &EhmParameters::default()).unwrap();
    let eq = solve_equilibrium(&model).unwrap().state;
    let ex = RandomWideband {
        axis: 2,
        band_hz: [0.5, 20.0],
        rms: 1.0,
        settling_s: 0.0,
        phase_in_s: 2.0,
        duration_s: 60.0,
        seed: 5,
    };
    for h in [1e-3f64, 5e-4] {
        let dec = (1.0 / (h * 200.0)).round() as usize;
        let m = ex.sample(h);
        let base = m.base_motion(9.81);
        let rec = run_variant(Dynamics::<f64>::new(&model), &eq, &model.nominal_q, &base, h, dec);
        let lay = OutputLayout::new(&model);
        let k = lay.index("head.accel_z_mps2").unwrap();
        let rms = (rec.frames.iter().map(|f| f[k] * f[k]).sum::<f64>() / rec.frames.len() as f64).sqrt();
        let start = m.analysis_start / dec;
        let input: Vec<f64> = rec.input[start..].iter().map(|u| u[2]).collect();
        let y: Vec<f64> = rec.frames[start..].iter().map(|f| f[k]).collect();
        let est = ridesweep::metrics::spectral::transfer_estimate(&input, &y, 1.0 / rec.sample_interval_s, 2048);
        println!(
            "fs {} H(6.05 Hz) {:.4} start {start} len {}",
            1.0 / rec.sample_interval_s,
            est.h1[62].norm(),
            input.len()
        );
        println!(
            "h {h} status {:?} frames {} head rms {rms:.4} input rms {:.4}",
            rec.status,
            rec.frames.len(),
            (rec.input.iter().map(|u| u[2] * u[2]).sum::<f64>() / rec.input.len() as f64).sqrt()
        );
    }
}
