use ridesweep::model::*;
use ridesweep::solver::*;
fn main() {
    let mut model = assemble_ehm(Subject::ehm_m50(), Posture::erect_high(), &EhmParameters::default()).unwrap();
    let eq = solve_equilibrium(&model).unwrap().state;
    let conservative = std::env::var("CONS").is_ok();
    if conservative {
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
    }
    let lin = linearise(&model, &eq);
    let n = model.dof_count();
    let ev = lin.a.clone().complex_eigenvalues();
    for e in ev.iter() {
        if e.re > 1e-6 {
            println!("unstable eigenvalue {e}");
        }
    }
    // stiffness matrix: d qdd / d q
    let k = lin.a.view((n, 0), (n, n)).clone_owned();
    let sym = nalgebra::DMatrix::from_fn(n, n, |i, j| k[(i, j)]);
    let eig = sym.clone().complex_eigenvalues();
    let mut v: Vec<_> = eig.iter().collect();
    v.sort_by(|a, b| b.re.partial_cmp(&a.re).unwrap());
    println!("largest eigenvalues of dqdd/dq: {:?} smallest {:?}", &v[..4], &v[v.len() - 3..]);
    let (lim, maxe) = lin.stability_limit_s();
    println!("stability limit {lim:.3e} max {maxe:.1}");
    let names = model.dof_names();
    println!("diag dqdd/dq:");
    for i in 0..n {
        if k[(i, i)] > 0.0 {
            println!("  {} {:.3}", names[i], k[(i, i)]);
        }
    }
}
