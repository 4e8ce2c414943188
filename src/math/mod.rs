//! Small numeric building blocks shared by the solvers: the [`Real`] scalar trait (f32, f64 and a
//! flop-counting f64), 3-vectors and 3×3 matrices, and the spatial (6-D) algebra of rigid-body dynamics.

pub mod real;
pub mod sampling;
pub mod spatial;
pub mod vec3;

pub use real::{FlopCounter, Real};
pub use spatial::{ArticulatedInertia, Force6, Motion6};
pub use vec3::{Mat3, Vec3};
