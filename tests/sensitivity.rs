//! Sensitivity analysis against analytic test functions.

use ridesweep::math::sensitivity::{MorrisDesign, SaltelliDesign};
use std::f64::consts::PI;

/// The Ishigami function (a = 7, b = 0.1) on [−π, π]³, whose Sobol indices are known in closed form:
/// S = (0.3139, 0.4424, 0), S_T = (0.5576, 0.4424, 0.2437) (Ishigami & Homma 1990; Saltelli et al. 2008).
fn ishigami(u: &[f64]) -> f64 {
    let x: Vec<f64> = u.iter().map(|v| -PI + 2.0 * PI * v).collect();
    x[0].sin() + 7.0 * x[1].sin().powi(2) + 0.1 * x[2].powi(4) * x[0].sin()
}

#[test]
fn sobol_indices_of_the_ishigami_function_match_the_closed_form() {
    let (a, b) = (7.0f64, 0.1f64);
    let v1 = 0.5 * (1.0 + b * PI.powi(4) / 5.0).powi(2);
    let v2 = a * a / 8.0;
    let v13 = b * b * PI.powi(8) * (1.0 / 18.0 - 1.0 / 50.0);
    let v = v1 + v2 + v13 + 0.0;
    let first = [v1 / v, v2 / v, 0.0];
    let total = [(v1 + v13) / v, v2 / v, v13 / v];
    let design = SaltelliDesign::new(3, 8192, 11).unwrap();
    let y: Vec<f64> = design.points.iter().map(|p| ishigami(p)).collect();
    let idx = design.indices(&y, 300, 5).unwrap();
    for s in &idx {
        let i = s.input;
        println!(
            "x{}: S {:.4} [{:.4}, {:.4}] (exact {:.4}); ST {:.4} [{:.4}, {:.4}] (exact {:.4})",
            i + 1,
            s.first,
            s.first_ci[0],
            s.first_ci[1],
            first[i],
            s.total,
            s.total_ci[0],
            s.total_ci[1],
            total[i]
        );
        assert!(
            s.first_ci[0] <= first[i] + 0.005 && first[i] - 0.005 <= s.first_ci[1],
            "S{}: {s:?} vs {}",
            i + 1,
            first[i]
        );
        assert!(
            s.total_ci[0] <= total[i] + 0.005 && total[i] - 0.005 <= s.total_ci[1],
            "ST{}: {s:?} vs {}",
            i + 1,
            total[i]
        );
        assert!((s.first - first[i]).abs() < 0.02 && (s.total - total[i]).abs() < 0.02, "{s:?}");
    }
}

/// f = x1 + 2·x2² + 0·x3: Morris ranks the inert x3 last (μ* = 0) and x2 first.
#[test]
fn morris_ranks_an_inert_input_last() {
    let design = MorrisDesign::new(3, 20, 4, 3).unwrap();
    let y: Vec<f64> = design.points().iter().map(|x| x[0] + 2.0 * x[1] * x[1] + 0.0 * x[2]).collect();
    let effects = design.effects(&y).unwrap();
    let mut order: Vec<usize> = (0..3).collect();
    order.sort_by(|&a, &b| effects[b].mu_star.total_cmp(&effects[a].mu_star));
    println!("{effects:?}");
    assert_eq!(order[2], 2, "x3 should rank last: {effects:?}");
    assert_eq!(effects[2].mu_star, 0.0);
    assert!((effects[0].mu_star - 1.0).abs() < 1e-12 && effects[0].sigma < 1e-12, "a linear input has EE = its slope");
    assert!(effects[1].sigma > 0.0, "a nonlinear input's effects vary");
}
