use ridesweep::model::*;
use ridesweep::solver::*;
fn main() {
    let mut model = assemble_ehm(Subject::ehm_m50(), Posture::erect_high(), &EhmParameters::default()).unwrap();
    let eq = solve_equilibrium(&model).unwrap().state;
    for (k, c) in model.controllers.iter_mut().enumerate() {
        let hold = -c.ki * eq.z[k];
        c.reference = eq.q[c.dof] + hold / c.kp;
        c.ki = 0.0;
        c.kd = 0.0;
    }
    model.head_in_space.clear();
    for c in &mut model.contacts {
        c.damping_n_s_per_m = 0.0;
        if let ShearLaw::Restraint { stiffness_n_per_m, .. } = c.shear {
            c.shear = ShearLaw::Restraint { stiffness_n_per_m, damping_n_s_per_m: 0.0, slip_coefficient: 1e9 };
        }
    }
    eprintln!("{}", format!("{:?}{:?}{:?}", model.controllers, model.contacts, model.head_in_space).len());
    let dynamics = Dynamics::<f64>::new(&model);
    let mut stepper = Stepper::new(dynamics.clone());
    let mut state = eq.clone();
    let rest = BaseMotion::at_rest(9.81);
    for n in 0..2000 {
        stepper.step(&mut state, &rest, &rest, &rest, 1e-3);
        if n % 200 == 0 {
            let dev = state.q.iter().zip(&eq.q).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
            println!("{n} {dev:.3e}");
        }
    }
    let rec = run_variant(Dynamics::<f64>::new(&model), &eq, &model.nominal_q, &vec![rest; 2001], 1e-3, 100);
    let dev = rec.final_state.q.iter().zip(&eq.q).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    println!("run_variant {dev:.3e}");
}
