use ridesweep::model::*;
use ridesweep::solver::*;
fn main() {
    let posture = std::env::args().nth(1).unwrap_or("erect_high".into());
    let mut params = EhmParameters::default();
    if let Ok(v) = std::env::var("AX") {
        let v: Vec<f64> = v.split(',').map(|x| x.parse().unwrap()).collect();
        params.gain_overrides.push(("t12.axial".into(), JointGains { kp: v[0], kd: v[1] }));
    }
    if let Ok(v) = std::env::var("LP") {
        let v: Vec<f64> = v.split(',').map(|x| x.parse().unwrap()).collect();
        for n in ["t12.pitch", "l4_l5.pitch"] {
            params.gain_overrides.push((n.into(), JointGains { kp: v[0], kd: v[1] }));
        }
    }
    if let Ok(v) = std::env::var("NP") {
        let v: Vec<f64> = v.split(',').map(|x| x.parse().unwrap()).collect();
        for n in ["lower_neck.pitch", "upper_neck.pitch"] {
            params.gain_overrides.push((n.into(), JointGains { kp: v[0], kd: v[1] }));
        }
    }
    let mut model = assemble_ehm(Subject::ehm_m50(), Posture::by_name(&posture).unwrap(), &params).unwrap();
    model.sensors.push(Sensor { name: "ut_cg".into(), link: 20, point_m: [0.08, 0.0, 0.12] });
    model.sensors.push(Sensor { name: "t8_spine".into(), link: 20, point_m: [0.02, 0.0, 0.15] });
    model.sensors.push(Sensor { name: "pelvis_cg".into(), link: 5, point_m: [0.0, 0.0, 0.0] });
    println!("dofs {} mass {:.3}", model.dof_count(), model.total_mass_kg());
    if false {
        for (i, l) in model.topology.links.iter().enumerate() {
            println!(
                "{i} {} parent {:?} axis {:?} origin {:?} m {:.3}",
                l.name, l.parent, l.axis, l.origin_in_parent_m, l.mass.mass_kg
            );
        }
    }
    let t = std::time::Instant::now();
    let eq = solve_equilibrium(&model).unwrap();
    println!("eq residual {:.2e} its {} in {:?}", eq.residual, eq.iterations, t.elapsed());
    println!("pelvis q {:?}", &eq.state.q[..6]);
    let dynamics = Dynamics::<f64>::new(&model);
    let mut ws = Workspace::new(&dynamics);
    let mut st = eq.state.clone();
    let mut zd = vec![0.0; st.z.len()];
    dynamics.derivative(&mut ws, &st.q, &st.qd, &st.z, &mut st.anchors, &BaseMotion::at_rest(9.81), false, &mut zd);
    let mut tot = [0.0; 3];
    for (k, _c) in model.contacts.iter().enumerate() {
        let f = ws.contact_force[k].0;
        for a in 0..3 {
            tot[a] += f[a];
        }
    }
    println!("total {:?} weight {}", tot, model.total_mass_kg() * 9.81);
    let lin = linearise(&model, &eq.state);
    let (lim, maxe) = lin.stability_limit_s();
    println!("stability limit {lim:.2e} max eig {maxe:.1}");
    let lay = &lin.layout;
    let outs: Vec<usize> = [
        "head.accel_z_mps2",
        "chest.accel_z_mps2",
        "pelvis.accel_z_mps2",
        "seat_pan.force_z_n",
        "ut_cg.accel_z_mps2",
        "t8_spine.accel_z_mps2",
        "pelvis_cg.accel_z_mps2",
        "head.accel_x_mps2",
    ]
    .iter()
    .map(|n| lay.index(n).unwrap())
    .collect();
    let freqs: Vec<f64> = (2..=24).map(|i| i as f64 * 0.5).collect();
    let h = lin.frequency_response(&freqs, 2, &outs);
    for (f, row) in freqs.iter().zip(&h) {
        println!(
            "{f:5.1} head {:.3} chest {:.3} pelvis {:.3} AM/m {:.3} utcg {:.3} t8sp {:.3} pcg {:.3} headx {:.3}",
            row[0].norm(),
            row[1].norm(),
            row[2].norm(),
            row[3].norm() / model.total_mass_kg(),
            row[4].norm(),
            row[5].norm(),
            row[6].norm(),
            row[7].norm()
        );
    }
}
