//! The layout against naga's reflection of the kernel, and the kernel read by generated names only.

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
    naga::front::wgsl::parse_str(&kernel_source()).unwrap_or_else(|e| panic!("{}", e.emit_to_string(&kernel_source())))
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
    let kernel = include_str!("../../../../kernels/step.wgsl");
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
        for reader in ["param(", "param3(", "topology[", "base[", "status[", "state[", "frames["] {
            let mut rest = line;
            while let Some(k) = rest.find(reader) {
                let inner = &rest[k + reader.len()..];
                let end = inner.find([')', ']']).unwrap_or(inner.len());
                let index = &inner[..end];
                let bare = index.split('+').skip(1).any(|term| {
                    let term = term.trim();
                    term.ends_with('u') && term[..term.len() - 1].chars().all(|c| c.is_ascii_digit()) && term.len() > 1
                });
                assert!(
                    !bare,
                    "step.wgsl line {}: {reader}{index}…: a bare offset; name it in layout/schema.rs",
                    line_no + 1
                );
                rest = &inner[end..];
            }
        }
    }
}
