//! The one layout of the GPU batch, defined here and nowhere else: the `Header` uniform (a `Pod` struct
//! whose WGSL declaration is generated from the same field list), the constants the kernel is sized by,
//! and the packing of the model tables (structure shared by the batch, values per variant as structure
//! of arrays) and of the state. `kernels/step.wgsl` reads exactly this.

use crate::solver::dynamics::{Dynamics, ShearConst};
use crate::solver::state::State;
use bytemuck::{Pod, Zeroable};

/// Largest number of links (1-DOF primitives) the kernel's private arrays hold. The kernel is compiled
/// for the smallest sizes that hold a batch ([`KernelSizes::for_counts`]), from these up to the caps.
pub const MAX_LINKS: usize = 32;
/// Largest number of contact elements (the smallest kernel's).
pub const MAX_CONTACTS: usize = 16;
/// Largest number of joint controllers (the smallest kernel's).
pub const MAX_CONTROLLERS: usize = 32;
/// The largest kernel compiled: beyond this a model runs on the CPU only.
pub const CAP_LINKS: usize = 96;
pub const CAP_CONTACTS: usize = 32;
pub const CAP_CONTROLLERS: usize = 96;

/// The sizes of the kernel's private arrays: the reference occupant's kernel is 32/16/32; a model with
/// features that add links (hung masses, freed joints) gets a kernel sized up in steps of 16.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct KernelSizes {
    pub links: usize,
    pub contacts: usize,
    pub controllers: usize,
}

impl Default for KernelSizes {
    fn default() -> Self {
        KernelSizes { links: MAX_LINKS, contacts: MAX_CONTACTS, controllers: MAX_CONTROLLERS }
    }
}

impl KernelSizes {
    /// The smallest sizes (multiples of 16, at least the defaults) that hold these counts, or why none do.
    pub fn for_counts(links: usize, contacts: usize, controllers: usize) -> Result<KernelSizes, LayoutError> {
        let size = |what: &'static str, count: usize, min: usize, cap: usize| {
            if count > cap {
                Err(LayoutError::TooLarge { what, count, limit: cap })
            } else {
                Ok(count.div_ceil(16).max(1) * 16).map(|v: usize| v.max(min))
            }
        };
        Ok(KernelSizes {
            links: size("links", links, MAX_LINKS, CAP_LINKS)?,
            contacts: size("contacts", contacts, MAX_CONTACTS, CAP_CONTACTS)?,
            controllers: size("controllers", controllers, MAX_CONTROLLERS, CAP_CONTROLLERS)?,
        })
    }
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
/// Invocations per workgroup (one variant each).
pub const WORKGROUP_SIZE: u32 = 64;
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
    pad1: u32,
}

/// The WGSL source of the reference-sized kernel.
pub fn kernel_source() -> String {
    kernel_source_sized(KernelSizes::default())
}

/// The WGSL source of the kernel with its generated preamble (the `Header` struct and the constants),
/// its private arrays of `sizes`.
pub fn kernel_source_sized(sizes: KernelSizes) -> String {
    let mut s = String::from("// Generated from src/solver/gpu/layout.rs — do not edit here.\nstruct Header {\n");
    for (name, t) in Header::FIELDS {
        s.push_str(&format!("    {name}: {t},\n"));
    }
    s.push_str("}\n");
    for (name, value) in [
        ("MAX_LINKS", sizes.links as u32),
        ("MAX_CONTACTS", sizes.contacts as u32),
        ("MAX_CONTROLLERS", sizes.controllers as u32),
        ("LINK_FLOATS", LINK_FLOATS as u32),
        ("CONTACT_FLOATS", CONTACT_FLOATS as u32),
        ("TOPO_CONTACT_WORDS", TOPO_CONTACT_WORDS as u32),
        ("CONTROLLER_FLOATS", CONTROLLER_FLOATS as u32),
        ("BASE_FLOATS", BASE_FLOATS as u32),
        ("WORKGROUP_SIZE", WORKGROUP_SIZE),
        ("NO_PARENT", NO_PARENT),
    ] {
        s.push_str(&format!("const {name}: u32 = {value}u;\n"));
    }
    s.push_str(include_str!("../../../kernels/step.wgsl"));
    s
}

/// Why a batch does not fit the kernel.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum LayoutError {
    #[error("the model has {count} {what}, more than the largest kernel's {limit} (raise CAP_{upper} in src/solver/gpu/layout.rs, or run with --backend cpu)", upper = what.to_uppercase())]
    TooLarge { what: &'static str, count: usize, limit: usize },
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
/// stepper uses) with their initial states and nominal postures.
pub fn pack(
    dynamics: &[Dynamics<f32>],
    initials: &[&State<f64>],
    nominals: &[&[f64]],
) -> Result<PackedBatch, LayoutError> {
    let d0 = &dynamics[0];
    let n = d0.links.len();
    let (nk, nc, nh, ns) = (d0.contacts.len(), d0.controllers.len(), d0.head_in_space.len(), d0.sensors.len());
    KernelSizes::for_counts(n, nk, nc)?;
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
    fn the_kernel_parses_and_validates_at_every_size() {
        let largest = KernelSizes { links: CAP_LINKS, contacts: CAP_CONTACTS, controllers: CAP_CONTROLLERS };
        for sizes in [KernelSizes::default(), KernelSizes::for_counts(35, 10, 29).unwrap(), largest] {
            let source = kernel_source_sized(sizes);
            let module =
                naga::front::wgsl::parse_str(&source).unwrap_or_else(|e| panic!("{}", e.emit_to_string(&source)));
            naga::valid::Validator::new(naga::valid::ValidationFlags::all(), naga::valid::Capabilities::empty())
                .validate(&module)
                .unwrap_or_else(|e| panic!("{sizes:?}: {}", e.emit_to_string(&source)));
        }
    }

    #[test]
    fn kernel_sizes_grow_in_steps_of_16_up_to_the_caps() {
        assert_eq!(KernelSizes::for_counts(26, 10, 20).unwrap(), KernelSizes::default());
        assert_eq!(
            KernelSizes::for_counts(35, 10, 29).unwrap(),
            KernelSizes { links: 48, contacts: 16, controllers: 32 }
        );
        let e = KernelSizes::for_counts(CAP_LINKS + 1, 10, 20).unwrap_err().to_string();
        assert!(e.contains("more than the largest kernel's 96") && e.contains("--backend cpu"), "{e}");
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
