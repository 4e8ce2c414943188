//! The `Header` uniform (a `Pod` struct whose WGSL declaration is generated from the same field list)
//! and the WGSL preamble of `kernels/step.wgsl`, generated from `schema`.

use super::*;
use crate::metrics::reduction::{MOMENT_FLOATS, MOMENT_SLOTS};

/// A uniform struct whose WGSL declaration is generated from the same field list: every member a
/// 4-byte scalar, so the WGSL layout is the C layout (a test checks it with naga's reflection).
macro_rules! uniform_struct {
    ($(#[$meta:meta])* $name:ident { $($field:ident : $t:ident),* $(,)? }) => {
        $(#[$meta])*
        #[repr(C)]
        #[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
        pub struct $name {
            $(pub $field: $t,)*
        }

        impl $name {
            /// `(name, WGSL type)` of every member, in order.
            pub const FIELDS: &'static [(&'static str, &'static str)] = &[$((stringify!($field), stringify!($t)),)*];

            /// The struct's WGSL declaration.
            pub fn wgsl() -> String {
                let mut s = format!("struct {} {{\n", stringify!($name));
                for (name, t) in Self::FIELDS {
                    s.push_str(&format!("    {name}: {t},\n"));
                }
                s + "}\n"
            }
        }
    };
}
pub(crate) use uniform_struct;

/// The WGSL declarations of `bindings` (group 0, in order), each with a `BIND_<NAME>` constant.
pub fn bindings_wgsl(bindings: &[(&str, &str, &str)]) -> String {
    let mut s = String::new();
    for (k, (name, space, ty)) in bindings.iter().enumerate() {
        s.push_str(&format!("const BIND_{}: u32 = {k}u;\n", name.to_uppercase()));
        s.push_str(&format!("@group(0) @binding({k}) var<{space}> {name}: {ty};\n"));
    }
    s
}

/// The binding of buffer `name` in `bindings`.
pub fn binding_in(bindings: &[(&str, &str, &str)], name: &str) -> u32 {
    bindings.iter().position(|(n, _, _)| *n == name).unwrap_or_else(|| panic!("no binding \"{name}\"")) as u32
}

uniform_struct! {
    /// The kernel's uniform: counts, offsets into the topology, parameter and state vectors, the
    /// chunk's steps and the plausibility limits.
    Header {
    n_variants: u32,
    n_links: u32,
    n_contacts: u32,
    n_controllers: u32,
    n_his: u32,
    n_sensors: u32,
    head_link: u32,
    n_channels: u32,
    topo_links: u32,
    topo_contacts: u32,
    topo_controllers: u32,
    topo_his: u32,
    topo_sensors: u32,
    param_links: u32,
    param_contacts: u32,
    param_controllers: u32,
    param_his: u32,
    param_sensors: u32,
    param_nominal: u32,
    steps: u32,
    first_step: u32,
    first_sample: u32,
    decimation: u32,
    time_step_s: f32,
    max_translation_m: f32,
    max_rotation_rad: f32,
    n_channel_controllers: u32,
    n_reduced: u32,
    topo_reduced: u32,
    param_reduced: u32,
    reduce_first_sample: u32,
    reduce_end_sample: u32,
    reduce_decay: f32,
    write_frames: u32,
    state_qd: u32,
    state_z: u32,
    state_anchors: u32,
    // The spectra (`metrics::reduction`): bins and channels (topology lists), Welch segments from the
    // recorded sample spec_start_sample, the seat input axis, and the workspace slots of the open
    // segments and the power sums (`WorkLayout`).
    spec_bins: u32,
    spec_channels: u32,
    spec_segment_len: u32,
    spec_hop: u32,
    spec_segments: u32,
    spec_active: u32,
    spec_start_sample: u32,
    spec_input_axis: u32,
    topo_spec_bins: u32,
    topo_spec_channels: u32,
    work_spec_open_x: u32,
    work_spec_open_y: u32,
    work_spec_sum_x: u32,
    work_spec_sum_y: u32,
    work_spec_pxx: u32,
    work_spec_pyy: u32,
    work_spec_pxy: u32,
    // The moments (TOPO_MOMENT records) and where the streamed signals' and moments' accumulators lie.
    n_moments: u32,
    topo_moments: u32,
    work_moments: u32,
    work_streamed: u32,
    pad1: u32,
    pad2: u32,
}
}

/// Every record the kernel reads by field name: the workspace's, the parameter vector's and the
/// topology's.
pub const RECORDS: [&[(&str, usize)]; 13] = [
    LINK_WORK,
    CONTACT_WORK,
    CONTROLLER_WORK,
    LINK_PARAMS,
    CONTACT_PARAMS,
    CONTROLLER_PARAMS,
    TOPO_LINK,
    TOPO_CONTACT,
    TOPO_REDUCED,
    TOPO_MOMENT,
    MOMENT_SLOTS,
    BASE_RECORD,
    STATUS_RECORD,
];

/// The WGSL source of the kernel with its generated preamble: the `Header` struct, the sizing constants
/// and the workspace record offsets.
pub fn kernel_source() -> String {
    kernel_source_for(WORKGROUP_SIZE)
}

/// The kernel with `workgroup_size` invocations per workgroup: the weighting code, the generated
/// preamble ([`generated_preamble`], checked in as `kernels/generated/step_preamble.wgsl`) and
/// `kernels/step.wgsl`.
pub fn kernel_source_for(workgroup_size: u32) -> String {
    let mut s = crate::metrics::streaming::weighting_source();
    s.push_str(&generated_preamble(workgroup_size));
    s.push_str(include_str!("../../../../kernels/step.wgsl"));
    s
}

/// The preamble the host generates for `step.wgsl` from this file's definitions: the `Header`
/// struct, the bindings, the contact-law codes, the sizing constants and the record offsets.
pub fn generated_preamble(workgroup_size: u32) -> String {
    let mut s = String::from("// Generated from src/solver/gpu/layout/ — do not edit here.\n");
    s.push_str(&Header::wgsl());
    s.push_str(&bindings_wgsl(&BINDINGS));
    for (name, code) in crate::model::CONTACT_LAWS {
        s.push_str(&format!("const {name}: u32 = {code}u;\n"));
    }
    for (name, value) in [
        ("LINK_FLOATS", LINK_FLOATS),
        ("CONTACT_FLOATS", CONTACT_FLOATS),
        ("TOPO_LINK_WORDS", TOPO_LINK_WORDS),
        ("TOPO_CONTACT_WORDS", TOPO_CONTACT_WORDS),
        ("TOPO_REDUCED_WORDS", TOPO_REDUCED_WORDS),
        ("TOPO_MOMENT_WORDS", TOPO_MOMENT_WORDS),
        ("MOMENT_FLOATS", MOMENT_FLOATS),
        ("CONTROLLER_FLOATS", CONTROLLER_FLOATS),
        ("BASE_FLOATS", BASE_FLOATS),
        ("STATUS_FLOATS", STATUS_FLOATS),
        ("WORKGROUP_SIZE", workgroup_size as usize),
        ("NO_PARENT", NO_PARENT as usize),
        ("LINK_WORK_FLOATS", LINK_WORK_FLOATS),
        ("CONTACT_WORK_FLOATS", CONTACT_WORK_FLOATS),
        ("CONTROLLER_WORK_FLOATS", CONTROLLER_WORK_FLOATS),
    ] {
        s.push_str(&format!("const {name}: u32 = {value}u;\n"));
    }
    for record in RECORDS {
        let mut offset = 0;
        for (name, floats) in record {
            s.push_str(&format!("const {name}: u32 = {offset}u;\n"));
            offset += floats;
        }
    }
    s
}
