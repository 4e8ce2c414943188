//! The one layout of the GPU batch, defined here and nowhere else: the `Header` uniform (a `Pod` struct
//! whose WGSL declaration is generated from the same field list), the constants the kernel is sized by,
//! and the packing of the model tables (structure shared by the batch, values per variant as structure
//! of arrays) and of the state. `kernels/step.wgsl` reads exactly this.

use crate::metrics::streaming::{ACC_FLOATS, COEFF_FLOATS};
use crate::solver::dynamics::{Dynamics, ShearConst};
use crate::solver::state::State;
use bytemuck::{Pod, Zeroable};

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

/// Workspace slots of one variant: the records, then the accumulators of the streamed signals
/// (`metrics::streaming`, ACC_FLOATS each), which persist from dispatch to dispatch.
pub fn work_slots(links: usize, contacts: usize, controllers: usize, streamed: usize) -> usize {
    reduction_slot(links, contacts, controllers) + streamed * ACC_FLOATS
}

/// The first workspace slot of the streamed signals' accumulators.
pub fn reduction_slot(links: usize, contacts: usize, controllers: usize) -> usize {
    links * LINK_WORK_FLOATS + contacts * CONTACT_WORK_FLOATS + controllers * CONTROLLER_WORK_FLOATS
}

/// A signal the kernel weights and accumulates: acceleration `axis` of sensor `sensor` (its index in
/// the model), through the weighting filter `coefficients` (`metrics::streaming::pack_coefficients`).
#[derive(Clone, Debug, PartialEq)]
pub struct ReducedSignal {
    pub sensor: usize,
    pub axis: usize,
    pub coefficients: [f32; COEFF_FLOATS],
}

/// Floats per link in the parameter vector: axis (3), origin (3), spatial inertia blocks a, b, c (27,
/// row-major).
pub const LINK_FLOATS: usize = 33;
/// Floats per contact: point, normal, tangent 1, tangent 2, surface point (15), stiffness, damping,
/// three shear-law values (restraint: stiffness, damping, slip coefficient; friction: μ, ramp velocity),
/// the foam law's stiffening, hysteresis and inverse hysteresis velocity.
pub const CONTACT_FLOATS: usize = 23;
/// Words per contact in the topology: link, seat surface (its index in `SURFACES`, or past them for a
/// body–body contact), law (0 none, 1 restraint, 2 friction shear; 3 bonded), surface link (`NO_PARENT` for a seat
/// surface).
pub const TOPO_CONTACT_WORDS: usize = 4;
/// Floats per controller: reference, kp, ki, kd, leak.
pub const CONTROLLER_FLOATS: usize = 5;
/// Floats per seat-motion sample: acceleration, angular velocity, angular acceleration, gravity.
pub const BASE_FLOATS: usize = 12;
/// Invocations per workgroup (one variant each) unless a context asks for another size
/// (`GpuContext::with_workgroup_size`; `cargo bench --bench throughput` measures 32 to 256).
pub const WORKGROUP_SIZE: u32 = 64;
/// Floats per variant in the status buffer: flag, time of failure, the step the dispatch reached (bits).
pub const STATUS_FLOATS: usize = 3;
/// `parent` of a link attached to the seat.
pub const NO_PARENT: u32 = u32::MAX;

macro_rules! header {
    ($($field:ident : $t:ident),* $(,)?) => {
        /// The kernel's uniform: counts, offsets into the topology and parameter vectors, the chunk's
        /// steps and the plausibility limits. Every member is a 4-byte scalar, so the WGSL layout is the
        /// C layout; a test checks it with naga's reflection.
        #[repr(C)]
        #[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
        pub struct Header {
            $(pub $field: $t,)*
        }

        impl Header {
            /// `(name, WGSL type)` of every member, in order.
            pub const FIELDS: &'static [(&'static str, &'static str)] = &[$((stringify!($field), stringify!($t)),)*];
        }
    };
}

header! {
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
    pad2: u32,
    pad3: u32,
}

/// The WGSL source of the kernel with its generated preamble: the `Header` struct, the sizing constants
/// and the workspace record offsets.
pub fn kernel_source() -> String {
    kernel_source_for(WORKGROUP_SIZE)
}

/// The kernel with `workgroup_size` invocations per workgroup.
pub fn kernel_source_for(workgroup_size: u32) -> String {
    let mut s = crate::metrics::streaming::weighting_source();
    s.push_str("// Generated from src/solver/gpu/layout.rs — do not edit here.\nstruct Header {\n");
    for (name, t) in Header::FIELDS {
        s.push_str(&format!("    {name}: {t},\n"));
    }
    s.push_str("}\n");
    for (name, value) in [
        ("LINK_FLOATS", LINK_FLOATS),
        ("CONTACT_FLOATS", CONTACT_FLOATS),
        ("TOPO_CONTACT_WORDS", TOPO_CONTACT_WORDS),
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
    for record in [LINK_WORK, CONTACT_WORK, CONTROLLER_WORK] {
        let mut offset = 0;
        for (name, floats) in record {
            s.push_str(&format!("const {name}: u32 = {offset}u;\n"));
            offset += floats;
        }
    }
    s.push_str(include_str!("../../../kernels/step.wgsl"));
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
    pub state_slots: usize,
}

/// Packs variants (one `Dynamics<f32>` each, so that the GPU reads exactly the f32 constants the CPU
/// stepper uses) with their initial states, nominal postures and the signals the kernel accumulates.
pub fn pack(
    dynamics: &[Dynamics<f32>],
    initials: &[&State<f64>],
    nominals: &[&[f64]],
    reduced: &[ReducedSignal],
) -> Result<PackedBatch, LayoutError> {
    let d0 = &dynamics[0];
    let n = d0.links.len();
    let (nk, nc, nh, ns) = (d0.contacts.len(), d0.controllers.len(), d0.head_in_space.len(), d0.sensors.len());
    let structure = |d: &Dynamics<f32>| -> Vec<u32> {
        let mut t = Vec::new();
        for l in &d.links {
            t.push(l.parent.map_or(NO_PARENT, |p| p as u32));
            t.push(u32::from(l.prismatic));
        }
        for c in &d.contacts {
            // A body–body contact has no seat surface: its index is past the seat surfaces'.
            let surfaces = &crate::solver::state::SURFACES;
            let surface = surfaces.iter().position(|(s, _)| *s == c.surface).unwrap_or(surfaces.len());
            let surface_link = c.surface_link.map_or(NO_PARENT, |l| l as u32);
            t.extend([c.link as u32, surface as u32, c.law_code, surface_link]);
        }
        t.extend(d.controllers.iter().map(|c| c.dof as u32));
        t.extend(d.head_in_space.iter().map(|(dof, _)| *dof as u32));
        t.extend(d.sensors.iter().map(|(link, _)| *link as u32));
        t.push(d.head_link as u32);
        t.extend(reduced.iter().flat_map(|r| [r.sensor as u32, r.axis as u32]));
        t
    };
    let topology = structure(d0);
    for (variant, d) in dynamics.iter().enumerate().skip(1) {
        if structure(d) != topology {
            return Err(LayoutError::Structure { variant, what: "tree, elements or sensors" });
        }
    }
    let values = |d: &Dynamics<f32>, nominal: &[f64]| -> Vec<f32> {
        let mut p = Vec::new();
        let m3 = |m: &crate::math::Mat3<f32>, p: &mut Vec<f32>| p.extend(m.0.iter().flatten());
        for l in &d.links {
            p.extend(l.axis.0);
            p.extend(l.origin.0);
            m3(&l.inertia.a, &mut p);
            m3(&l.inertia.b, &mut p);
            m3(&l.inertia.c, &mut p);
        }
        for c in &d.contacts {
            p.extend(c.point.0);
            p.extend(c.normal.0);
            p.extend(c.tangents[0].0);
            p.extend(c.tangents[1].0);
            p.extend(c.surface_point.0);
            p.extend([c.stiffness, c.damping]);
            p.extend(match c.shear {
                ShearConst::None => [0.0; 3],
                ShearConst::Restraint { stiffness, damping, slip_coefficient } => {
                    [stiffness, damping, slip_coefficient]
                }
                ShearConst::Friction { coefficient, ramp_velocity } => [coefficient, ramp_velocity, 0.0],
            });
            p.extend([c.stiffening, c.hysteresis, c.inv_hysteresis_velocity]);
        }
        for c in &d.controllers {
            p.extend([c.reference, c.kp, c.ki, c.kd, c.leak]);
        }
        p.extend(d.head_in_space.iter().map(|(_, g)| *g));
        for (_, point) in &d.sensors {
            p.extend(point.0);
        }
        p.extend(nominal.iter().map(|v| *v as f32));
        p.extend(reduced.iter().flat_map(|r| r.coefficients));
        p
    };
    let nv = dynamics.len();
    let per_variant: Vec<Vec<f32>> = dynamics.iter().zip(nominals).map(|(d, nom)| values(d, nom)).collect();
    let slots = per_variant[0].len();
    let mut params = vec![0.0f32; slots * nv];
    for (v, vals) in per_variant.iter().enumerate() {
        for (k, x) in vals.iter().enumerate() {
            params[k * nv + v] = *x;
        }
    }
    let state_slots = 2 * n + nc + 3 * nk;
    let mut state = vec![0.0f32; state_slots * nv];
    for (v, s) in initials.iter().enumerate() {
        let flat: Vec<f64> =
            s.q.iter().chain(&s.qd).chain(&s.z).copied().chain(s.anchors.iter().flat_map(|a| a.0)).collect();
        for (k, x) in flat.iter().enumerate() {
            state[k * nv + v] = *x as f32;
        }
    }
    let topo_contacts = 2 * n;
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
        ..Header::default()
    };
    Ok(PackedBatch { header, topology, params, state, state_slots })
}

#[cfg(test)]
mod tests {
    use super::*;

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

    /// Every workspace field is a constant of the kernel at its offset in the record, and the records
    /// do not overlap: the slots a field spans are its own.
    #[test]
    fn the_workspace_records_are_generated_in_order() {
        let source = kernel_source();
        for record in [LINK_WORK, CONTACT_WORK, CONTROLLER_WORK] {
            let mut offset = 0;
            for (name, floats) in record {
                assert!(source.contains(&format!("const {name}: u32 = {offset}u;")), "{name} at {offset}");
                offset += floats;
            }
        }
    }

    /// naga's reflection of the WGSL `Header` against the Rust struct: every member at the same offset
    /// and the same total size, so the uniform reads back what the host wrote.
    #[test]
    fn the_wgsl_header_layout_matches_the_rust_struct() {
        let module = module();
        let (_, ty) =
            module.types.iter().find(|(_, t)| t.name.as_deref() == Some("Header")).expect("Header in the kernel");
        let naga::TypeInner::Struct { members, span } = &ty.inner else { panic!("Header is not a struct") };
        assert_eq!(*span as usize, std::mem::size_of::<Header>(), "size");
        assert_eq!(members.len(), Header::FIELDS.len());
        for (k, (m, (name, _))) in members.iter().zip(Header::FIELDS).enumerate() {
            assert_eq!(m.name.as_deref(), Some(*name));
            assert_eq!(m.offset as usize, 4 * k, "offset of {name}");
        }
        assert_eq!(std::mem::size_of::<Header>() % 16, 0, "a uniform's size is a multiple of 16 bytes");
    }
}
