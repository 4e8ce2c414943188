//! The one layout of the GPU batch, defined here and nowhere else: the `Header` uniform (a `Pod` struct
//! whose WGSL declaration is generated from the same field list), the constants the kernel is sized by,
//! and the packing of the model tables (structure shared by the batch, values per variant as structure
//! of arrays) and of the state. `kernels/step.wgsl` reads exactly this.
//!
//! One file per job: `schema` (the records, bindings and sizes), `codegen` (the `Header` and the WGSL
//! preamble generated from them) and `pack` (the batch, its state and seat motion as the buffers hold
//! them).

mod codegen;
mod pack;
mod schema;

pub(crate) use codegen::uniform_struct;
pub use codegen::*;
pub use pack::*;
pub use schema::*;

#[cfg(test)]
pub(super) mod tests;
