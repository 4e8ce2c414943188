//! The generic stepper's dynamics function: forward kinematics, force elements and Featherstone's
//! articulated-body algorithm over the model's link table, in the seat frame, for any `math::Real`.
//!
//! The seat moves; the occupant's coordinates are relative to it. The seat's motion enters as a base
//! acceleration (Featherstone 2008 §5.3, the gravity trick): the base link has spatial velocity
//! `(ω_seat, 0)` and acceleration `(α_seat, a_seat − g)`, all in seat axes, which is exact for any seat
//! translation and rotation (the result depends on the frame's angular velocity, angular acceleration
//! and origin acceleration only). Link velocities are therefore absolute (inertial) velocities expressed
//! in link axes; contact damping uses the velocity relative to the seat.
//!
//! `kernels/step.wgsl` mirrors these files function by function, on the layouts of `solver::gpu::layout`;
//! the parity tests (`tests/gpu_parity.rs`) hold the two together.
//!
//! One file per job: `base` (the seat's motion), `tables` (the model's tables in the stepper's scalar
//! type, lanes of several variants, the workspace), `kinematics`, `forces` (actuators and contacts) and
//! `aba` (the articulated-body algorithm, the derivative, the energy).

mod aba;
mod forces;
mod kinematics;
mod tables;

use crate::excitation::BaseMotion;
pub use forces::SurfaceState;
pub use tables::{
    ContactConst, ControllerConst, Dynamics, LinkConst, ShearConst, StructureMismatch, Workspace, group_by_structure,
    structure_of,
};
