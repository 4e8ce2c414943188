//! Small helpers of the model's assembly on plain `[f64; 3]` points (table and link coordinates), and
//! the placement of a table point on the link that carries its body.

use super::ModelError;
use super::topology::Topology;
use crate::math::{Mat3, Vec3};

pub(super) const X: [f64; 3] = [1.0, 0.0, 0.0];
pub(super) const Y: [f64; 3] = [0.0, 1.0, 0.0];
pub(super) const Z: [f64; 3] = [0.0, 0.0, 1.0];

pub(super) fn unit(v: [f64; 3]) -> [f64; 3] {
    let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    [v[0] / n, v[1] / n, v[2] / n]
}

pub(super) fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

pub(super) fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    Vec3(a).cross(Vec3(b)).0
}

pub(super) fn mat_vec(r: &[[f64; 3]; 3], v: [f64; 3]) -> [f64; 3] {
    Mat3(*r).mul_vec(Vec3(v)).0
}

/// The link carrying `body` and the table point `p` in that link's frame.
pub(super) fn place(topology: &Topology, key: &str, body: &str, p: [f64; 3]) -> Result<(usize, [f64; 3]), ModelError> {
    let b = topology.body(body).ok_or_else(|| ModelError::UnknownBody {
        key: key.into(),
        name: body.into(),
        valid: topology.bodies.iter().map(|b| b.name.clone()).collect::<Vec<_>>().join(", "),
    })?;
    Ok((b.link, b.link_point(p)))
}
