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
    if let Ok(v) = std::env::var("HIS") {
        let g: f64 = v.parse().unwrap();
        params.his_pitch_nms_per_rad = g;
        params.his_roll_nms_per_rad = g;
        params.his_yaw_nms_per_rad = g;
    }
    if let Ok(v) = std::env::var("BK") {
        if let Ok(v) = std::env::var("BS") {
            let v: Vec<f64> = v.split(',').map(|x| x.parse().unwrap()).collect();
            params.backrest.shear_stiffness_n_per_m = v[0];
            params.backrest.shear_damping_n_s_per_m = v[1];
        }
        let v: Vec<f64> = v.split(',').map(|x| x.parse().unwrap()).collect();
        params.backrest.stiffness_n_per_m = v[0];
        params.backrest.damping_n_s_per_m = v[1];
    }
    let mut model = assemble_ehm(Subject::ehm_m50(), Posture::by_name(&posture).unwrap(), &params).unwrap();
    if let Ok(v) = std::env::var("BX") {
        let dx: f64 = v.parse().unwrap();
        for c in model.contacts.iter_mut().filter(|c| c.name.starts_with("buttock")) {
            c.point_m[0] += dx;
            c.surface_point_m[0] += dx;
            c.anchor_m[0] += dx;
        }
    }
    if let Ok(v) = std::env::var("TX") {
        let dx: f64 = v.parse().unwrap();
        for c in model.contacts.iter_mut().filter(|c| c.name.starts_with("thigh")) {
            c.point_m[0] += dx;
            c.surface_point_m[0] += dx;
            c.anchor_m[0] += dx;
        }
    }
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
    if std::env::var("MODE").is_ok() {
        use nalgebra::Complex;
        let f: f64 = std::env::var("MODE").unwrap().parse().unwrap();
        let w = 2.0 * std::f64::consts::PI * f;
        let nx = lin.a.nrows();
        let mut m = lin.a.map(|v| Complex::new(-v, 0.0));
        for i in 0..nx {
            m[(i, i)] += Complex::new(0.0, w);
        }
        let b = lin.b.column(2).map(|v| Complex::new(v, 0.0));
        let x = m.lu().solve(&b).unwrap();
        // displacement per unit input accel; convert to accel: -w^2 x
        for (i, n) in model.dof_names().iter().enumerate() {
            let a = x[i] * (-w * w);
            println!("{n:20} |acc| {:.4} phase {:.0}", a.norm(), a.arg().to_degrees());
        }
    }
    let freqs: Vec<f64> = (1..=60).map(|i| i as f64 * 0.25).collect();
    let h = lin.frequency_response(&freqs, 2, &outs);
    let (ip, _) =
        h.iter().enumerate().map(|(i, r)| (i, r[0].norm())).fold((0, 0.0), |a, b| if b.1 > a.1 { b } else { a });
    println!(
        "SUMMARY peak {:.1} head {:.3} chest {:.3} pelvis {:.3} am05 {:.3}",
        freqs[ip],
        h[ip][0].norm(),
        h[ip][1].norm(),
        h[ip][2].norm(),
        h[0][3].norm() / model.total_mass_kg()
    );
    if std::env::var("QUIET").is_ok() {
        return;
    }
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
#[allow(dead_code)]
fn modes() {}
