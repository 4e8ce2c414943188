use ridesweep::model::*;
use ridesweep::solver::*;
fn main() {
    let mut model = assemble_ehm(Subject::ehm_m50(), Posture::erect_high(), &EhmParameters::default()).unwrap();
    let eq = solve_equilibrium(&model).unwrap().state;
    let what = std::env::args().nth(1).unwrap_or_default();
    if what.contains('p') {
        for (k, c) in model.controllers.iter_mut().enumerate() {
            let hold = -c.ki * eq.z[k];
            c.reference = eq.q[c.dof] + hold / c.kp;
            c.ki = 0.0;
        }
    }
    if what.contains('d') {
        for c in model.controllers.iter_mut() {
            c.kd = 0.0;
        }
    }
    if what.contains('h') {
        model.head_in_space.clear();
    }
    if what.contains('c') {
        for c in &mut model.contacts {
            c.damping_n_s_per_m = 0.0;
        }
    }
    if what.contains('s') {
        for c in &mut model.contacts {
            if let ShearLaw::Restraint { stiffness_n_per_m, slip_coefficient, .. } = c.shear {
                c.shear = ShearLaw::Restraint {
                    stiffness_n_per_m,
                    damping_n_s_per_m: 0.0,
                    slip_coefficient: if what.contains('m') { 1e9 } else { slip_coefficient },
                };
            }
        }
    }
    eprintln!("{}", format!("{:?}{:?}{:?}", model.controllers, model.contacts, model.head_in_space).len());
    let h = 1e-3;
    let base = vec![BaseMotion::at_rest(9.81); 2001];
    let rec = run_variant(Dynamics::<f64>::new(&model), &eq, &model.nominal_q, &base, h, 100);
    let dev = rec.final_state.q.iter().zip(&eq.q).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    let names = model.dof_names();
    let imax = rec
        .final_state
        .q
        .iter()
        .zip(&eq.q)
        .enumerate()
        .map(|(i, (a, b))| (i, (a - b).abs()))
        .fold((0, 0.0), |a, b| if b.1 > a.1 { b } else { a })
        .0;
    println!("{what}: max deviation after 2 s {dev:.3e} at {} status {:?}", names[imax], rec.status);
}
