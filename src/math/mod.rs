//! Small numeric building blocks: the [`Real`] scalar trait (f32, f64 and a flop-counting f64),
//! cubic Lagrange interpolation, 3-vectors and 3×3 matrices, joint rotations, the spatial (6-D) algebra of rigid-body dynamics, and the samplers of
//! the unit hypercube (Latin hypercube, Sobol sequences, the Morris and Saltelli designs with their
//! sensitivity estimators).

pub mod lagrange;
pub mod real;
pub mod rotation;
pub mod sampling;
pub mod sensitivity;
pub mod sobol;
pub mod spatial;
pub mod vec3;

pub use real::{FlopCounter, Real};
pub use rotation::{JointRotation, Rotation};
pub use spatial::{ArticulatedInertia, Force6, Motion6};
pub use vec3::{Mat3, Vec3};
