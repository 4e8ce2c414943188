//! The articulated-body algorithm against Lagrange's equations, built independently from energy alone:
//! at rest (q̇ = 0) in any configuration, `M(q)·q̈ = −∇V(q)`, where the mass matrix `M` is the Hessian
//! of the kinetic energy in q̇ and `V` is the potential of gravity, the contact springs, the shear
//! restraints and the controllers' proportional terms. This checks the recursion, the joint axes and
//! placements, and how contact forces enter as external forces, in a general 3-D configuration.

mod common;
use common::*;
use nalgebra::{DMatrix, DVector};
use ridesweep::math::Vec3;
use ridesweep::solver::{BaseMotion, Dynamics, Workspace};

/// The seated occupant, every DOF moved by up to ±0.14° (±0.05 mm) from equilibrium (so that every contact stays
/// compressed): gravity, contact springs, shear restraints and controller springs together.
#[test]
fn seated_occupant_satisfies_lagranges_equations_at_rest() {
    let model = m50("erect_high");
    let eq = equilibrium(&model);
    lagrange_residual(model, eq, 0.005, true);
}

/// The occupant off the seat (no contacts) with every DOF moved by up to ±8.6° (±3 mm): the recursion in a
/// general, far-from-reference 3-D configuration, under gravity and the controller springs.
#[test]
fn free_occupant_satisfies_lagranges_equations_in_a_large_rotation() {
    let model = m50("erect_high");
    let eq = equilibrium(&model);
    lagrange_residual(model, eq, 0.3, false);
}

/// The model's own link poses (`Topology::poses`, with which it places its contacts) are the position
/// part of the dynamics' kinematics pass, bit for bit, in a general configuration far from nominal.
#[test]
fn model_link_poses_are_the_dynamics_kinematics() {
    let model = m50("erect_high");
    let dynamics = Dynamics::<f64>::new(&model);
    let mut ws = Workspace::new(&dynamics);
    let q: Vec<f64> = (0..model.dof_count()).map(|i| 0.3 * ((i as f64) * 1.7).sin()).collect();
    let qd = vec![0.0; q.len()];
    dynamics.kinematics(&mut ws, &q, &qd, Vec3::zero());
    let poses = model.topology.poses(&q);
    for i in 0..q.len() {
        assert_eq!(poses.pos[i].0, ws.pos[i].0, "link {i} origin");
        assert_eq!(poses.rot[i], ws.rot[i], "link {i} orientation");
    }
}

fn lagrange_residual(
    mut model: ridesweep::model::Model,
    eq: ridesweep::solver::State<f64>,
    amplitude: f64,
    seated: bool,
) {
    model = conservative(model, None);
    if !seated {
        model.contacts.clear();
    }
    let dynamics = Dynamics::<f64>::new(&model);
    let mut ws = Workspace::new(&dynamics);
    let rest = BaseMotion::at_rest(model.gravity_mps2);
    let n = model.dof_count();
    // A general configuration: every joint turned by a few degrees (contacts stay compressed).
    let mut q = eq.q.clone();
    let mut seed: u64 = 7;
    for (i, l) in model.topology.links.iter().enumerate() {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        let u = (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
        q[i] += if l.kind == ridesweep::model::JointKind::Prismatic { 0.02 * amplitude * u } else { amplitude * u };
    }
    let anchors: Vec<Vec3<f64>> = if seated { eq.anchors.clone() } else { vec![] };
    let mut energy = |q: &[f64], qd: &[f64]| {
        dynamics.kinematics(&mut ws, q, qd, Vec3::zero());
        dynamics.energy(&ws, q, &anchors, rest.gravity_mps2)
    };
    let zero = vec![0.0; n];
    let v0 = energy(&q, &zero);
    let kinetic = |e: &mut dyn FnMut(&[f64], &[f64]) -> f64, qd: &[f64]| e(&q, qd) - v0;
    let mut m = DMatrix::zeros(n, n);
    let unit = |i: usize| {
        let mut v = vec![0.0; n];
        v[i] = 1.0;
        v
    };
    for i in 0..n {
        m[(i, i)] = 2.0 * kinetic(&mut energy, &unit(i));
        for j in 0..i {
            let both: Vec<f64> = (0..n).map(|k| if k == i || k == j { 1.0 } else { 0.0 }).collect();
            let mij = kinetic(&mut energy, &both) - kinetic(&mut energy, &unit(i)) - kinetic(&mut energy, &unit(j));
            m[(i, j)] = mij;
            m[(j, i)] = mij;
        }
    }
    let mut grad = DVector::zeros(n);
    for i in 0..n {
        let h = 1e-6;
        let (mut qp, mut qm) = (q.clone(), q.clone());
        qp[i] += h;
        qm[i] -= h;
        grad[i] = (energy(&qp, &zero) - energy(&qm, &zero)) / (2.0 * h);
    }
    let mut anchors_step = anchors.clone();
    let mut zd = vec![0.0; model.controllers.len()];
    let z = vec![0.0; model.controllers.len()];
    dynamics.derivative(&mut ws, &q, &zero, &z, &mut anchors_step, &rest, false, &mut zd);
    // Every contact stays compressed: a lifted shear restraint carries no force (its limit is μ·0)
    // but would keep its spring potential, and the comparison would not hold.
    for (k, c) in model.contacts.iter().enumerate() {
        assert!(ws.contact_normal_force[k] > 0.0, "contact {} lifted off in the test configuration", c.name);
    }
    let qdd = DVector::from_column_slice(&ws.qdd);
    let residual = &m * &qdd + &grad;
    let rel = residual.amax() / grad.amax();
    println!("|M·q̈ + ∇V|max = {:.3e} (∇V max {:.3e}, relative {rel:.2e})", residual.amax(), grad.amax());
    assert!(grad.amax() > 1.0, "the configuration is too close to equilibrium to test anything");
    assert!(rel < 1e-6, "the ABA disagrees with Lagrange's equations: relative residual {rel:.3e}");
}
