//! Every shader parses and validates with naga, and its `struct Params` size and bindings match
//! the Rust launcher's `#[repr(C)]` struct and binding table; the shaders leave both to the
//! launcher's generated interface (`kernels::params!`, `spec!`).

use ten::kernels::{all, Binding};

#[test]
fn shaders_parse_validate_and_match_their_launchers() {
    for spec in all() {
        // What the pipeline is built from: the file's text and any generated prelude.
        let text = spec.text(spec.source);
        let module = naga::front::wgsl::parse_str(&text).unwrap_or_else(|e| panic!("{}: {}", spec.name, e.emit_to_string(&text)));
        naga::valid::Validator::new(naga::valid::ValidationFlags::all(), naga::valid::Capabilities::all())
            .validate(&module)
            .unwrap_or_else(|e| panic!("{}: validation: {e:?}", spec.name));
        let params = module
            .types
            .iter()
            .find(|(_, t)| t.name.as_deref() == Some("Params"))
            .unwrap_or_else(|| panic!("{}: no struct Params", spec.name));
        let size = match &params.1.inner {
            naga::TypeInner::Struct { span, .. } => *span as usize,
            other => panic!("{}: Params is {other:?}", spec.name),
        };
        assert_eq!(size, spec.params_size, "{}: WGSL Params is {size} bytes, Rust params {}", spec.name, spec.params_size);
        assert_eq!(size % 16, 0, "{}: Params must be padded to 16 bytes", spec.name);
        let mut seen = vec![None; spec.bindings.len()];
        for (_, g) in module.global_variables.iter() {
            let Some(rb) = &g.binding else { continue };
            assert_eq!(rb.group, 0, "{}: {:?} not in group 0", spec.name, g.name);
            let i = rb.binding as usize;
            assert!(i < spec.bindings.len(), "{}: binding {i} ({:?}) not in the launcher's table", spec.name, g.name);
            let kind = match g.space {
                naga::AddressSpace::Uniform => Binding::Uniform,
                naga::AddressSpace::Storage { access } if access.contains(naga::StorageAccess::STORE) => Binding::ReadWrite,
                naga::AddressSpace::Storage { .. } => Binding::Read,
                other => panic!("{}: {:?} in {other:?}", spec.name, g.name),
            };
            assert_eq!(kind, spec.bindings[i], "{}: binding {i} ({:?})", spec.name, g.name);
            seen[i] = Some(kind);
        }
        assert!(seen.iter().all(Option::is_some), "{}: launcher declares bindings the shader lacks: {seen:?}", spec.name);
        assert!(spec.source.starts_with("// "), "{}: shader must open with its header comment", spec.name);
        // One source for the interface: the launcher's `params!` struct and `spec!` buffers.
        let interface = spec.interface.unwrap_or_else(|| panic!("{}: no generated interface (use kernels::spec!)", spec.name));
        assert_eq!(interface.buffers.len() + 1, spec.bindings.len(), "{}: buffer names against the binding table", spec.name);
        for own in ["struct Params", "@binding("] {
            assert!(!spec.source.contains(own), "{}: the shader declares `{own}` itself; the launcher's interface does", spec.name);
        }
        // The file name is what the TEN_SHADER_DIR hook reads: it must name the embedded text.
        let on_disk = std::fs::read_to_string(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders").join(spec.file))
            .unwrap_or_else(|e| panic!("{}: shaders/{}: {e}", spec.name, spec.file));
        assert!(on_disk == spec.source, "{}: `file` says shaders/{}, which is not the embedded source", spec.name, spec.file);
        let entry = module.entry_points.iter().find(|e| e.name == "main");
        assert!(entry.is_some(), "{}: no entry point main", spec.name);
    }
}

/// The shaders of the `TEN_SHADER_DIR` development hook (`scripts/mutants.sh` sets it), or the
/// repository's `shaders/` when it is unset: each parses and validates, so a mutant that is not
/// valid WGSL is reported as a broken catalogue entry, not counted as killed.
#[test]
fn shader_directory_parses_and_validates() {
    let dir = ten::engine::EngineOptions::from_env()
        .shader_dir
        .unwrap_or_else(|| std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders"));
    for spec in all() {
        let p = dir.join(spec.file);
        let file = std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        let src = spec.text(&file);
        let module = naga::front::wgsl::parse_str(&src).unwrap_or_else(|e| panic!("{}: {}", p.display(), e.emit_to_string(&src)));
        naga::valid::Validator::new(naga::valid::ValidationFlags::all(), naga::valid::Capabilities::all())
            .validate(&module)
            .unwrap_or_else(|e| panic!("{}: validation: {e:?}", p.display()));
    }
}
