//! The GPU backend: WGSL compute kernels (`kernels/`) through wgpu, stepping every variant of a batch
//! at once. `layout` is the one buffer layout; `context` finds adapters and runs batches.

mod chunk;
pub mod context;
pub mod device;
pub mod iso2631;
pub mod layout;
pub mod select;

pub use context::{AdapterChoice, GpuContext, list_adapters, open_device};
pub use device::{GpuError, read_buffer};
