//! The one layout of the GPU batch, defined here and nowhere else: the `Header` uniform (a `Pod` struct
//! whose WGSL declaration is generated from the same field list), the constants the kernel is sized by,
//! and the packing of the model tables (structure shared by the batch, values per variant as structure
//! of arrays) and of the state. `kernels/step.wgsl` reads exactly this.

use crate::metrics::reduction::{MOMENT_FLOATS, MOMENT_SLOTS, SegmentGrid};
use crate::metrics::streaming::{ACC_FLOATS, COEFF_FLOATS};
use crate::solver::dynamics::{Dynamics, ShearConst};
use crate::solver::reduce::MomentSignal;
use crate::solver::state::State;

/// The kernel's workspace (binding `work`, one f32 per slot and variant, `[slot * n_variants + v]`): a
/// record per link, then one per contact, then one per controller. `(WGSL constant, floats)` in order;
/// the constant is the field's offset in its record.
pub const LINK_WORK: &[(&str, usize)] = &[
    ("LW_E", 9),    // child-from-parent rotation
    ("LW_R", 3),    // joint origin in the parent (m)
    ("LW_ROT", 9),  // seat-from-link rotation
    ("LW_POS", 3),  // link origin in the seat frame (m)
    ("LW_V", 6),    // spatial velocity
    ("LW_C", 6),    // velocity-product acceleration
    ("LW_IA", 27),  // articulated inertia
    ("LW_PA", 6),   // articulated bias force
    ("LW_UVEC", 6), // U = I_A S
    ("LW_D", 1),    // D = Sᵀ U
    ("LW_U", 1),    // u = τ − Sᵀ p_A
    ("LW_A", 6),    // spatial acceleration
    ("LW_TAU", 1),  // joint torque (N·m or N)
    ("LW_FEXT", 6), // external force in link coordinates
    ("LW_QDD", 1),  // joint acceleration
    ("LW_GQ", 1),   // stage position
    ("LW_GQD", 1),  // stage velocity
    ("LW_KQ", 4),   // RK4 slopes of q
    ("LW_KQD", 4),  // RK4 slopes of qd
    ("LW_PQ", 1),   // q before the step (restored when the step fails)
    ("LW_PQD", 1),  // qd before the step
];
pub const CONTACT_WORK: &[(&str, usize)] = &[
    ("CW_FORCE", 3),       // force on the body in the seat frame (N)
    ("CW_ANCHOR", 3),      // stage shear anchor
    ("CW_PREV_ANCHOR", 3), // anchor before the step
];
pub const CONTROLLER_WORK: &[(&str, usize)] = &[
    ("KW_GZ", 1), // stage integral state
    ("KW_KZ", 4), // RK4 slopes of z
    ("KW_PZ", 1), // z before the step
];

const fn record_floats(record: &[(&str, usize)]) -> usize {
    let mut total = 0;
    let mut k = 0;
    while k < record.len() {
        total += record[k].1;
        k += 1;
    }
    total
}
pub const LINK_WORK_FLOATS: usize = record_floats(LINK_WORK);
pub const CONTACT_WORK_FLOATS: usize = record_floats(CONTACT_WORK);
pub const CONTROLLER_WORK_FLOATS: usize = record_floats(CONTROLLER_WORK);

/// Where a variant's workspace slots lie: the records (links, contacts, controllers), the open Welch
/// segments (`metrics::reduction::SegmentSpectra`: each slot's input and output DFTs so far, and their
/// sums), then what is read back at the end of a chunk, contiguous: the streamed signals'
/// accumulators (`metrics::streaming`, ACC_FLOATS each), the spectra's power sums (Σ|X|² per bin,
/// Σ|Y|² and Σ X̄Y per channel and bin) and the moments (MOMENT_FLOATS each). Every accumulator
/// persists from dispatch to dispatch.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct WorkLayout {
    pub spec_open_x: usize,
    pub spec_open_y: usize,
    pub spec_sum_x: usize,
    pub spec_sum_y: usize,
    pub streamed: usize,
    pub spec_pxx: usize,
    pub spec_pyy: usize,
    pub spec_pxy: usize,
    pub moments: usize,
    pub total: usize,
}

/// The sizes of what a kernel reduces: streamed signals, spectra (open segments, bins, channels) and
/// moments.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ReductionSizes {
    pub streamed: usize,
    pub spec_active: usize,
    pub spec_bins: usize,
    pub spec_channels: usize,
    pub moments: usize,
}

impl WorkLayout {
    pub fn new(links: usize, contacts: usize, controllers: usize, r: ReductionSizes) -> WorkLayout {
        let records = links * LINK_WORK_FLOATS + contacts * CONTACT_WORK_FLOATS + controllers * CONTROLLER_WORK_FLOATS;
        let (a, b, c) = (r.spec_active, r.spec_bins, r.spec_channels);
        let spec_open_x = records;
        let spec_open_y = spec_open_x + 2 * a * b;
        let spec_sum_x = spec_open_y + 2 * a * c * b;
        let spec_sum_y = spec_sum_x + a;
        let streamed = spec_sum_y + a * c;
        let spec_pxx = streamed + r.streamed * ACC_FLOATS;
        let spec_pyy = spec_pxx + b;
        let spec_pxy = spec_pyy + c * b;
        let moments = spec_pxy + 2 * c * b;
        let total = moments + r.moments * MOMENT_FLOATS;
        WorkLayout {
            spec_open_x,
            spec_open_y,
            spec_sum_x,
            spec_sum_y,
            streamed,
            spec_pxx,
            spec_pyy,
            spec_pxy,
            moments,
            total,
        }
    }

    /// The slots read back at the end of a chunk: `streamed..total`.
    pub fn read_back(&self) -> std::ops::Range<usize> {
        self.streamed..self.total
    }
}

/// The spectra a kernel reduces (`metrics::streaming::SpectraStream` resolved for a structure): the
/// recorded channels, the DFT bins, the segments and where they start.
#[derive(Clone, Debug, PartialEq)]
pub struct KernelSpectra {
    pub input_axis: usize,
    pub start_sample: usize,
    pub grid: SegmentGrid,
    pub bins: Vec<usize>,
    pub channels: Vec<usize>,
}

/// Everything a kernel reduces as it runs, for one structure.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct KernelReductions {
    pub signals: Vec<ReducedSignal>,
    pub spectra: Option<KernelSpectra>,
    pub moments: Vec<MomentSignal>,
}

impl KernelReductions {
    pub fn sizes(&self) -> ReductionSizes {
        let s = self.spectra.as_ref();
        ReductionSizes {
            streamed: self.signals.len(),
            spec_active: s.map_or(0, |s| s.grid.active()),
            spec_bins: s.map_or(0, |s| s.bins.len()),
            spec_channels: s.map_or(0, |s| s.channels.len()),
            moments: self.moments.len(),
        }
    }
}

/// A signal the kernel weights and accumulates: acceleration `axis` of sensor `sensor` (its index in
/// the model), through the weighting filter `coefficients` (`metrics::streaming::pack_coefficients`).
#[derive(Clone, Debug, PartialEq)]
pub struct ReducedSignal {
    pub sensor: usize,
    pub axis: usize,
    pub coefficients: [f32; COEFF_FLOATS],
}

/// The parameter vector's records (binding `params`, `[slot * n_variants + v]`): one per link, then
/// one per contact, then one per controller; `(WGSL constant, floats)` in order, the constant being
/// the field's offset in its record. `pack` writes through these tables and the kernel reads by the
/// generated names.
pub const LINK_PARAMS: &[(&str, usize)] = &[
    ("LP_AXIS", 3),      // joint axis in the parent's frame
    ("LP_ORIGIN", 3),    // joint origin in the parent's frame (m)
    ("LP_INERTIA_A", 9), // spatial inertia blocks a, b, c, row-major
    ("LP_INERTIA_B", 9),
    ("LP_INERTIA_C", 9),
];
pub const CONTACT_PARAMS: &[(&str, usize)] = &[
    ("CP_POINT", 3),     // contact point in its link's frame (m)
    ("CP_NORMAL", 3),    // surface normal
    ("CP_TANGENT_1", 3), // surface tangents
    ("CP_TANGENT_2", 3),
    ("CP_SURFACE_POINT", 3), // the surface's point (m)
    ("CP_STIFFNESS", 1),     // normal stiffness (N/m)
    ("CP_DAMPING", 1),       // normal damping (N·s/m)
    // The shear law's values: restraint (stiffness N/m, damping N·s/m, slip coefficient); friction
    // (coefficient, ramp velocity m/s, unused).
    ("CP_SHEAR_A", 1),
    ("CP_SHEAR_B", 1),
    ("CP_SHEAR_C", 1),
    ("CP_STIFFENING", 1),              // foam law: stiffening s (1/m²)
    ("CP_HYSTERESIS", 1),              // foam law: hysteresis h
    ("CP_INV_HYSTERESIS_VELOCITY", 1), // foam law: 1/v_h (s/m)
    ("CP_STATIONARY_FLOOR", 1),        // 1 on a stationary floor (moves by BASE_FLOOR_OFFSET), else 0
];
pub const CONTROLLER_PARAMS: &[(&str, usize)] = &[
    ("CTL_REFERENCE", 1), // reference angle (rad) or position (m)
    ("CTL_KP", 1),
    ("CTL_KI", 1),
    ("CTL_KD", 1),
    ("CTL_LEAK", 1), // the integral's leak rate (1/s)
];
/// The topology's records (binding `topology`, shared by the batch): per link, per contact, per
/// streamed signal.
pub const TOPO_LINK: &[(&str, usize)] = &[
    ("TL_PARENT", 1),    // parent link, NO_PARENT at the seat
    ("TL_PRISMATIC", 1), // 1 for a prismatic joint
];
pub const TOPO_CONTACT: &[(&str, usize)] = &[
    ("TC_LINK", 1),         // the body's link
    ("TC_SURFACE", 1),      // seat surface index in `SURFACES`, or past them for a body–body contact
    ("TC_LAW", 1),          // the contact law (`model::CONTACT_LAWS`)
    ("TC_SURFACE_LINK", 1), // the surface's link, NO_PARENT for a seat surface
];
pub const TOPO_REDUCED: &[(&str, usize)] = &[
    ("TR_SENSOR", 1), // the sensor's index
    ("TR_AXIS", 1),   // its acceleration axis (0–2)
];
pub const TOPO_MOMENT: &[(&str, usize)] = &[
    ("TM_A", 1),  // the first channel
    ("TM_B", 1),  // the second channel (AbsProduct)
    ("TM_OP", 1), // `MomentOp::code`: value, square, |a·b|
];
/// Floats per link, contact and controller in the parameter vector; words per link, contact and
/// streamed signal in the topology.
pub const LINK_FLOATS: usize = record_floats(LINK_PARAMS);
pub const CONTACT_FLOATS: usize = record_floats(CONTACT_PARAMS);
pub const CONTROLLER_FLOATS: usize = record_floats(CONTROLLER_PARAMS);
pub const TOPO_LINK_WORDS: usize = record_floats(TOPO_LINK);
pub const TOPO_CONTACT_WORDS: usize = record_floats(TOPO_CONTACT);
pub const TOPO_REDUCED_WORDS: usize = record_floats(TOPO_REDUCED);
pub const TOPO_MOMENT_WORDS: usize = record_floats(TOPO_MOMENT);
/// One seat-motion sample (binding `base`, `[sample * BASE_FLOATS + field]`): `solver::BaseMotion`.
pub const BASE_RECORD: &[(&str, usize)] = &[
    ("BASE_ACCEL", 3),          // seat acceleration, gravity excluded (m/s², seat axes)
    ("BASE_ANG_VEL", 3),        // seat angular velocity (rad/s)
    ("BASE_ANG_ACC", 3),        // seat angular acceleration (rad/s²)
    ("BASE_GRAVITY", 3),        // gravity in seat axes (m/s²)
    ("BASE_FLOOR_OFFSET", 3),   // a stationary floor's offset relative to the seat (m)
    ("BASE_FLOOR_VELOCITY", 3), // its velocity relative to the seat (m/s)
];
/// Floats per seat-motion sample.
pub const BASE_FLOATS: usize = record_floats(BASE_RECORD);
/// Invocations per workgroup (one variant each) unless a context asks for another size
/// (`GpuContext::with_workgroup_size`; `cargo bench --bench throughput` measures 32 to 256).
pub const WORKGROUP_SIZE: u32 = 64;
/// Floats per variant in the status buffer: flag, time of failure, the step the dispatch reached (bits).
pub const STATUS_FLOATS: usize = 3;
/// `parent` of a link attached to the seat.
pub const NO_PARENT: u32 = u32::MAX;

/// The stepping kernel's bindings (group 0) in binding order: name, address space and access, WGSL
/// type. The kernel's declarations are generated from this table (with a `BIND_<NAME>` constant each)
/// and the host binds its buffers by the same names.
pub const BINDINGS: [(&str, &str, &str); 8] = [
    ("header", "uniform", "Header"),                 // counts, offsets, the chunk's steps
    ("topology", "storage, read", "array<u32>"),     // structure shared by the batch (TL_, TC_, TR_ records)
    ("params", "storage, read", "array<f32>"),       // per-variant values (LP_, CP_, CTL_ records)
    ("base", "storage, read", "array<f32>"),         // seat motion samples, BASE_FLOATS each
    ("state", "storage, read_write", "array<f32>"),  // q, qd, z, anchors (`StateLayout`)
    ("frames", "storage, read_write", "array<f32>"), // recorded channels
    ("status", "storage, read_write", "array<f32>"), // STATUS_FLOATS per variant
    ("work", "storage, read_write", "array<f32>"),   // the workspace records, then the accumulators
];

/// The binding of the stepping kernel's buffer `name` (one of `BINDINGS`).
pub fn binding(name: &str) -> u32 {
    binding_in(&BINDINGS, name)
}

/// Where a variant's state lives in the state buffer (`[slot * n_variants + v]`): q, then qd, then the
/// controllers' integrals z, then each contact's anchor (x, y, z). The kernel reads the offsets from
/// the header (`state_qd`, `state_z`, `state_anchors`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct StateLayout {
    pub links: usize,
    pub controllers: usize,
    pub contacts: usize,
}

impl StateLayout {
    pub const Q: usize = 0;
    pub fn qd(&self) -> usize {
        self.links
    }
    pub fn z(&self) -> usize {
        2 * self.links
    }
    pub fn anchors(&self) -> usize {
        2 * self.links + self.controllers
    }
    pub fn slots(&self) -> usize {
        self.anchors() + 3 * self.contacts
    }

    /// `state` as the layout's slots (f32).
    pub fn pack(&self, state: &State<f64>) -> Vec<f32> {
        let flat =
            state.q.iter().chain(&state.qd).chain(&state.z).copied().chain(state.anchors.iter().flat_map(|a| a.0));
        let out: Vec<f32> = flat.map(|x| x as f32).collect();
        debug_assert_eq!(out.len(), self.slots(), "a state of this structure");
        out
    }

    /// Variant `v`'s state out of a state buffer of `n_variants` variants.
    pub fn unpack(&self, buffer: &[f32], n_variants: usize, v: usize) -> State<f64> {
        let get = |slot: usize| buffer[slot * n_variants + v] as f64;
        State {
            q: (0..self.links).map(|i| get(Self::Q + i)).collect(),
            qd: (0..self.links).map(|i| get(self.qd() + i)).collect(),
            z: (0..self.controllers).map(|k| get(self.z() + k)).collect(),
            anchors: (0..self.contacts)
                .map(|k| {
                    let o = self.anchors() + 3 * k;
                    crate::math::Vec3([get(o), get(o + 1), get(o + 2)])
                })
                .collect(),
        }
    }
}

/// The seat motion `base` in the kernel's base records (f32), one per sample.
pub fn pack_base(base: &[crate::solver::BaseMotion<f64>]) -> Vec<f32> {
    let mut out = Vec::with_capacity(base.len() * BASE_FLOATS);
    let f = |v: crate::math::Vec3<f64>| v.0.map(|x| x as f32);
    for b in base {
        RecordWriter::new(BASE_RECORD, &mut out)
            .put("BASE_ACCEL", f(b.accel_mps2))
            .put("BASE_ANG_VEL", f(b.ang_vel_radps))
            .put("BASE_ANG_ACC", f(b.ang_acc_radps2))
            .put("BASE_GRAVITY", f(b.gravity_mps2))
            .put("BASE_FLOOR_OFFSET", f(b.floor_offset_m))
            .put("BASE_FLOOR_VELOCITY", f(b.floor_velocity_mps))
            .done();
    }
    out
}

/// Appends the fields of one record of `record`, checking that they come in the table's order and
/// sizes: the packing cannot drift from the names the kernel reads.
struct RecordWriter<'a, T> {
    record: &'static [(&'static str, usize)],
    out: &'a mut Vec<T>,
    start: usize,
    field: usize,
}

impl<'a, T: Copy> RecordWriter<'a, T> {
    fn new(record: &'static [(&'static str, usize)], out: &'a mut Vec<T>) -> Self {
        let start = out.len();
        RecordWriter { record, out, start, field: 0 }
    }

    /// The next field, `name`, with its values.
    fn put(&mut self, name: &str, values: impl IntoIterator<Item = T>) -> &mut Self {
        let (expected, floats) = self.record[self.field];
        assert_eq!(name, expected, "record field {} out of order", self.field);
        let before = self.out.len();
        self.out.extend(values);
        assert_eq!(self.out.len() - before, floats, "{name}: {floats} values");
        self.field += 1;
        self
    }

    /// Checks that every field was written.
    fn done(&mut self) {
        assert_eq!(self.field, self.record.len(), "every field of the record");
        assert_eq!(self.out.len() - self.start, record_floats(self.record));
    }
}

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
pub const RECORDS: [&[(&str, usize)]; 12] = [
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
    s.push_str(include_str!("../../../kernels/step.wgsl"));
    s
}

/// The preamble the host generates for `step.wgsl` from this file's definitions: the `Header`
/// struct, the bindings, the contact-law codes, the sizing constants and the record offsets.
pub fn generated_preamble(workgroup_size: u32) -> String {
    let mut s = String::from("// Generated from src/solver/gpu/layout.rs — do not edit here.\n");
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

/// Why a batch does not fit the kernel.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum LayoutError {
    #[error("variant {variant} has another structure than variant 0 ({what}); a GPU batch shares one structure")]
    Structure { variant: usize, what: &'static str },
}

/// A packed batch: the structure (shared), the per-variant values and the initial state, in the
/// kernel's layout.
#[derive(Clone, Debug)]
pub struct PackedBatch {
    pub header: Header,
    pub topology: Vec<u32>,
    /// `params[slot * n_variants + v]`.
    pub params: Vec<f32>,
    /// `state[slot * n_variants + v]`: q, qd, z, anchors (x, y, z per contact).
    pub state: Vec<f32>,
}

/// Packs variants (one `Dynamics<f32>` each, so that the GPU reads exactly the f32 constants the CPU
/// stepper uses) with their initial states, nominal postures and the signals the kernel accumulates.
pub fn pack(
    dynamics: &[Dynamics<f32>],
    initials: &[&State<f64>],
    nominals: &[&[f64]],
    reductions: &KernelReductions,
) -> Result<PackedBatch, LayoutError> {
    let reduced = &reductions.signals;
    let d0 = &dynamics[0];
    let n = d0.links.len();
    let (nk, nc, nh, ns) = (d0.contacts.len(), d0.controllers.len(), d0.head_in_space.len(), d0.sensors.len());
    let mut topology = structure_words(d0, reduced);
    for (variant, d) in dynamics.iter().enumerate().skip(1) {
        if structure_words(d, reduced) != topology {
            return Err(LayoutError::Structure { variant, what: "tree, elements or sensors" });
        }
    }
    let nv = dynamics.len();
    let per_variant: Vec<Vec<f32>> =
        dynamics.iter().zip(nominals).map(|(d, nom)| parameter_values(d, nom, reduced)).collect();
    let params = interleave(&per_variant);
    let state_layout = StateLayout { links: n, controllers: nc, contacts: nk };
    let state = interleave(&initials.iter().map(|s| state_layout.pack(s)).collect::<Vec<_>>());
    let topo_contacts = TOPO_LINK_WORDS * n;
    let topo_controllers = topo_contacts + TOPO_CONTACT_WORDS * nk;
    let topo_his = topo_controllers + nc;
    let topo_sensors = topo_his + nh;
    let param_contacts = n * LINK_FLOATS;
    let param_controllers = param_contacts + nk * CONTACT_FLOATS;
    let param_his = param_controllers + nc * CONTROLLER_FLOATS;
    let param_sensors = param_his + nh;
    let param_nominal = param_sensors + 3 * ns;
    let topo_reduced = topo_sensors + ns + 1;
    let param_reduced = param_nominal + n;
    let work = WorkLayout::new(n, nk, nc, reductions.sizes());
    let spectra = reduction_words(reductions, &mut topology);
    let header = Header {
        n_variants: nv as u32,
        n_links: n as u32,
        n_contacts: nk as u32,
        n_controllers: nc as u32,
        n_his: nh as u32,
        n_sensors: ns as u32,
        head_link: d0.head_link as u32,
        n_channels: crate::solver::OutputLayout::channel_count(ns, d0.channel_controllers) as u32,
        n_channel_controllers: d0.channel_controllers as u32,
        topo_links: 0,
        topo_contacts: topo_contacts as u32,
        topo_controllers: topo_controllers as u32,
        topo_his: topo_his as u32,
        topo_sensors: topo_sensors as u32,
        param_links: 0,
        param_contacts: param_contacts as u32,
        param_controllers: param_controllers as u32,
        param_his: param_his as u32,
        param_sensors: param_sensors as u32,
        param_nominal: param_nominal as u32,
        n_reduced: reduced.len() as u32,
        topo_reduced: topo_reduced as u32,
        param_reduced: param_reduced as u32,
        state_qd: state_layout.qd() as u32,
        state_z: state_layout.z() as u32,
        state_anchors: state_layout.anchors() as u32,
        work_spec_open_x: work.spec_open_x as u32,
        work_spec_open_y: work.spec_open_y as u32,
        work_spec_sum_x: work.spec_sum_x as u32,
        work_spec_sum_y: work.spec_sum_y as u32,
        work_spec_pxx: work.spec_pxx as u32,
        work_spec_pyy: work.spec_pyy as u32,
        work_spec_pxy: work.spec_pxy as u32,
        work_moments: work.moments as u32,
        work_streamed: work.streamed as u32,
        n_moments: reductions.moments.len() as u32,
        ..spectra
    };
    Ok(PackedBatch { header, topology, params, state })
}

/// Appends the spectra's bins and channels and the moments' records to `topology`; the header's
/// spectra and moment fields that say where (the rest default).
fn reduction_words(r: &KernelReductions, topology: &mut Vec<u32>) -> Header {
    let mut h = Header::default();
    if let Some(s) = &r.spectra {
        h.spec_bins = s.bins.len() as u32;
        h.spec_channels = s.channels.len() as u32;
        h.spec_segment_len = s.grid.segment_len as u32;
        h.spec_hop = s.grid.hop as u32;
        h.spec_segments = s.grid.segments as u32;
        h.spec_active = s.grid.active() as u32;
        h.spec_start_sample = s.start_sample as u32;
        h.spec_input_axis = s.input_axis as u32;
        h.topo_spec_bins = topology.len() as u32;
        topology.extend(s.bins.iter().map(|&k| k as u32));
        h.topo_spec_channels = topology.len() as u32;
        topology.extend(s.channels.iter().map(|&c| c as u32));
    }
    h.topo_moments = topology.len() as u32;
    for m in &r.moments {
        RecordWriter::new(TOPO_MOMENT, topology)
            .put("TM_A", [m.a as u32])
            .put("TM_B", [m.b as u32])
            .put("TM_OP", [m.op.code()])
            .done();
    }
    h
}

/// Per-variant values as structure of arrays: `[slot * n_variants + v]`.
fn interleave(per_variant: &[Vec<f32>]) -> Vec<f32> {
    let nv = per_variant.len();
    let slots = per_variant.first().map_or(0, Vec::len);
    let mut out = vec![0.0f32; slots * nv];
    for (v, vals) in per_variant.iter().enumerate() {
        for (k, x) in vals.iter().enumerate() {
            out[k * nv + v] = *x;
        }
    }
    out
}

/// The topology words of a structure: the link, contact and streamed-signal records, the
/// controllers', head-in-space loops' and sensors' links, and the head's link.
fn structure_words(d: &Dynamics<f32>, reduced: &[ReducedSignal]) -> Vec<u32> {
    let mut t = Vec::new();
    for l in &d.links {
        RecordWriter::new(TOPO_LINK, &mut t)
            .put("TL_PARENT", [l.parent.map_or(NO_PARENT, |p| p as u32)])
            .put("TL_PRISMATIC", [u32::from(l.prismatic)])
            .done();
    }
    for c in &d.contacts {
        // A body–body contact has no seat surface: its index is past the seat surfaces'.
        let surfaces = &crate::solver::state::SURFACES;
        let surface = surfaces.iter().position(|(s, _)| *s == c.surface).unwrap_or(surfaces.len());
        RecordWriter::new(TOPO_CONTACT, &mut t)
            .put("TC_LINK", [c.link as u32])
            .put("TC_SURFACE", [surface as u32])
            .put("TC_LAW", [c.law_code])
            .put("TC_SURFACE_LINK", [c.surface_link.map_or(NO_PARENT, |l| l as u32)])
            .done();
    }
    t.extend(d.controllers.iter().map(|c| c.dof as u32));
    t.extend(d.head_in_space.iter().map(|(dof, _)| *dof as u32));
    t.extend(d.sensors.iter().map(|(link, _)| *link as u32));
    t.push(d.head_link as u32);
    for r in reduced {
        RecordWriter::new(TOPO_REDUCED, &mut t)
            .put("TR_SENSOR", [r.sensor as u32])
            .put("TR_AXIS", [r.axis as u32])
            .done();
    }
    t
}

/// One variant's parameter vector: the link, contact and controller records, the head-in-space gains,
/// the sensor points, the nominal posture and the streamed signals' filter coefficients.
fn parameter_values(d: &Dynamics<f32>, nominal: &[f64], reduced: &[ReducedSignal]) -> Vec<f32> {
    let mut p = Vec::new();
    let flat = |m: &crate::math::Mat3<f32>| m.0.into_iter().flatten();
    for l in &d.links {
        RecordWriter::new(LINK_PARAMS, &mut p)
            .put("LP_AXIS", l.axis.0)
            .put("LP_ORIGIN", l.origin.0)
            .put("LP_INERTIA_A", flat(&l.inertia.a))
            .put("LP_INERTIA_B", flat(&l.inertia.b))
            .put("LP_INERTIA_C", flat(&l.inertia.c))
            .done();
    }
    for c in &d.contacts {
        let shear = match c.shear {
            ShearConst::None => [0.0; 3],
            ShearConst::Restraint { stiffness, damping, slip_coefficient } => [stiffness, damping, slip_coefficient],
            ShearConst::Friction { coefficient, ramp_velocity } => [coefficient, ramp_velocity, 0.0],
        };
        RecordWriter::new(CONTACT_PARAMS, &mut p)
            .put("CP_POINT", c.point.0)
            .put("CP_NORMAL", c.normal.0)
            .put("CP_TANGENT_1", c.tangents[0].0)
            .put("CP_TANGENT_2", c.tangents[1].0)
            .put("CP_SURFACE_POINT", c.surface_point.0)
            .put("CP_STIFFNESS", [c.stiffness])
            .put("CP_DAMPING", [c.damping])
            .put("CP_SHEAR_A", [shear[0]])
            .put("CP_SHEAR_B", [shear[1]])
            .put("CP_SHEAR_C", [shear[2]])
            .put("CP_STIFFENING", [c.stiffening])
            .put("CP_HYSTERESIS", [c.hysteresis])
            .put("CP_INV_HYSTERESIS_VELOCITY", [c.inv_hysteresis_velocity])
            .put("CP_STATIONARY_FLOOR", [c.stationary_floor])
            .done();
    }
    for c in &d.controllers {
        RecordWriter::new(CONTROLLER_PARAMS, &mut p)
            .put("CTL_REFERENCE", [c.reference])
            .put("CTL_KP", [c.kp])
            .put("CTL_KI", [c.ki])
            .put("CTL_KD", [c.kd])
            .put("CTL_LEAK", [c.leak])
            .done();
    }
    p.extend(d.head_in_space.iter().map(|(_, g)| *g));
    for (_, point) in &d.sensors {
        p.extend(point.0);
    }
    p.extend(nominal.iter().map(|v| *v as f32));
    p.extend(reduced.iter().flat_map(|r| r.coefficients));
    p
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;

    /// naga's reflection of WGSL struct `name` against the Rust struct `T` with `fields`: every member
    /// at the same offset and the same total size, so a uniform reads back what the host wrote.
    pub fn assert_struct_layout<T>(module: &naga::Module, name: &str, fields: &[(&str, &str)]) {
        let (_, ty) =
            module.types.iter().find(|(_, t)| t.name.as_deref() == Some(name)).unwrap_or_else(|| panic!("{name}"));
        let naga::TypeInner::Struct { members, span } = &ty.inner else { panic!("{name} is not a struct") };
        assert_eq!(*span as usize, std::mem::size_of::<T>(), "size of {name}");
        assert_eq!(members.len(), fields.len());
        for (k, (m, (field, _))) in members.iter().zip(fields).enumerate() {
            assert_eq!(m.name.as_deref(), Some(*field));
            assert_eq!(m.offset as usize, 4 * k, "offset of {name}.{field}");
        }
        assert_eq!(std::mem::size_of::<T>() % 16, 0, "a uniform's size is a multiple of 16 bytes");
    }

    /// Every (group, binding) of the module is the table's: name, binding and address space.
    pub fn assert_bindings(module: &naga::Module, bindings: &[(&str, &str, &str)]) {
        let mut seen = 0;
        for (_, var) in module.global_variables.iter() {
            let Some(b) = &var.binding else { continue };
            let name = var.name.as_deref().unwrap_or("");
            assert_eq!(b.group, 0, "{name}");
            let (expected, space, _) = bindings[b.binding as usize];
            assert_eq!(name, expected, "binding {}", b.binding);
            let uniform = matches!(var.space, naga::AddressSpace::Uniform);
            assert_eq!(uniform, space == "uniform", "{name}: address space");
            if let naga::AddressSpace::Storage { access } = var.space {
                assert_eq!(access.contains(naga::StorageAccess::STORE), space.contains("read_write"), "{name}: access");
            }
            seen += 1;
        }
        assert_eq!(seen, bindings.len(), "every binding declared once");
    }

    fn module() -> naga::Module {
        naga::front::wgsl::parse_str(&kernel_source())
            .unwrap_or_else(|e| panic!("{}", e.emit_to_string(&kernel_source())))
    }

    #[test]
    fn the_kernel_parses_and_validates() {
        let source = kernel_source();
        let module = naga::front::wgsl::parse_str(&source).unwrap_or_else(|e| panic!("{}", e.emit_to_string(&source)));
        naga::valid::Validator::new(naga::valid::ValidationFlags::all(), naga::valid::Capabilities::empty())
            .validate(&module)
            .unwrap_or_else(|e| panic!("{}", e.emit_to_string(&source)));
    }

    #[test]
    fn the_wgsl_header_and_bindings_match_the_rust_tables() {
        let module = module();
        assert_struct_layout::<Header>(&module, "Header", Header::FIELDS);
        assert_bindings(&module, &BINDINGS);
    }

    /// The preamble a reader of `step.wgsl` sees (`kernels/generated/step_preamble.wgsl`) is the one the
    /// host generates; `RIDESWEEP_WRITE_GENERATED=1 cargo test --release --lib preamble` rewrites it.
    #[test]
    fn the_checked_in_preamble_is_current() {
        let root = std::env::var("CARGO_MANIFEST_DIR").unwrap_or_else(|_| env!("CARGO_MANIFEST_DIR").into());
        let path = std::path::Path::new(&root).join("kernels/generated/step_preamble.wgsl");
        let generated = generated_preamble(WORKGROUP_SIZE);
        if std::env::var_os("RIDESWEEP_WRITE_GENERATED").is_some() {
            std::fs::write(&path, &generated).unwrap();
        }
        let checked_in = std::fs::read_to_string(&path).unwrap_or_default();
        assert!(
            checked_in == generated,
            "kernels/generated/step_preamble.wgsl is stale; rewrite it with RIDESWEEP_WRITE_GENERATED=1 cargo test --release --lib preamble"
        );
    }

    /// Every record the kernel reads by field name is generated at its offset, and the kernel reads
    /// no buffer at a bare numeric offset: `param(… + 15u)`, `topology[… + 2u]` would be a field that
    /// only `pack`'s push order names. (Consecutive components of one vector field, `slot + 1u` inside
    /// the `param3`/`w3` helpers, are the helpers' own.)
    #[test]
    fn the_kernel_reads_buffers_by_generated_names_only() {
        let source = kernel_source();
        for record in RECORDS {
            let mut offset = 0;
            for (name, floats) in record {
                assert!(source.contains(&format!("const {name}: u32 = {offset}u;")), "{name} at {offset}");
                offset += floats;
            }
        }
        let kernel = include_str!("../../../kernels/step.wgsl");
        let helpers = [
            "fn param3(",
            "fn param_mat(",
            "fn w3(",
            "fn set3(",
            "fn wmat(",
            "fn set_mat(",
            "fn wmotion(",
            "fn set_motion(",
            "fn wforce(",
            "fn set_force(",
            "fn winertia(",
            "fn set_inertia(",
            "fn state3(",
            "fn base3(",
            "state[st(slot",
        ];
        for (line_no, line) in kernel.lines().enumerate() {
            if helpers.iter().any(|h| line.contains(h)) || line.trim_start().starts_with("//") {
                continue;
            }
            for reader in ["param(", "param3(", "topology[", "base["] {
                let mut rest = line;
                while let Some(k) = rest.find(reader) {
                    let inner = &rest[k + reader.len()..];
                    let end = inner.find([')', ']']).unwrap_or(inner.len());
                    let index = &inner[..end];
                    let bare = index.split('+').skip(1).any(|term| {
                        let term = term.trim();
                        term.ends_with('u')
                            && term[..term.len() - 1].chars().all(|c| c.is_ascii_digit())
                            && term.len() > 1
                    });
                    assert!(
                        !bare,
                        "step.wgsl line {}: {reader}{index}…: a bare offset; name it in layout.rs",
                        line_no + 1
                    );
                    rest = &inner[end..];
                }
            }
        }
    }
}
