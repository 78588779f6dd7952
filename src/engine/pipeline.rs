//! What the engine builds: a kernel's [`KernelSpec`] (shader source, binding table, params size,
//! pipeline constants, the generated [`Interface`]) and the compute pipeline made from it.
//! Binding 0 is always the params uniform, bound with a dynamic offset into the submission's
//! params arena so that one bind group serves every dispatch with the same buffers.

/// One binding of a kernel's group 0, in binding order (0 is always the params uniform).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Binding {
    Uniform,
    Read,
    ReadWrite,
}

/// A kernel's WGSL interface, written once on the Rust side: the shader's `struct Params` (made
/// from the launcher's `#[repr(C)]` struct by `kernels::params!`, so the two layouts cannot
/// drift apart) and each storage buffer's name and element type. [`KernelSpec::text`] appends
/// the declarations (`P` at binding 0, then the buffers in binding order, their access from
/// [`KernelSpec::bindings`]); a shader with an interface declares neither.
#[derive(Clone, Copy, Debug)]
pub struct Interface {
    /// `struct Params { ... }` in WGSL.
    pub params: &'static str,
    /// Bindings 1.. : (name, array element type), e.g. `("x", "f32")`, `("wt", "vec4<f32>")`.
    pub buffers: &'static [(&'static str, &'static str)],
}

impl Interface {
    /// The declarations, with each buffer's access taken from `bindings` (index 0 is the
    /// params uniform).
    pub fn wgsl(&self, bindings: &[Binding]) -> String {
        let mut s = format!("{}\n@group(0) @binding(0) var<uniform> P: Params;\n", self.params);
        for (i, (name, ty)) in self.buffers.iter().enumerate() {
            let access = match bindings.get(i + 1) {
                Some(Binding::ReadWrite) => "read_write",
                _ => "read",
            };
            s.push_str(&format!("@group(0) @binding({}) var<storage, {access}> {name}: array<{ty}>;\n", i + 1));
        }
        s
    }
}

/// Everything the engine needs to build a kernel's pipeline, and the contract tests check
/// against the shader with naga.
#[derive(Debug)]
pub struct KernelSpec {
    pub name: &'static str,
    /// The shader's file name in `shaders/` (tests/shaders.rs checks that `source` is its text):
    /// where the `TEN_SHADER_DIR` development hook reads it from ([`crate::engine::SHADER_DIR_ENV`]).
    pub file: &'static str,
    pub source: &'static str,
    pub bindings: &'static [Binding],
    pub params_size: usize,
    /// Pipeline-overridable constants: variants of one shader (e.g. `conv2d_c8`).
    pub constants: &'static [(&'static str, f64)],
    /// Uses subgroup operations: built only where the engine has subgroups of at least 8
    /// invocations (`Engine::subgroups`); launchers fall back to another variant elsewhere.
    pub subgroups: bool,
    /// Generated WGSL appended to the shader's text before it is built (the Winograd
    /// transforms, from `kernels::cook_toom`: constants with one source that cannot be pipeline
    /// overrides, which are scalars); `None` for most kernels.
    pub prelude: Option<fn() -> String>,
    /// The params struct and buffer declarations, generated ([`Interface`]); `None` for a shader
    /// that declares its own (a library user's kernel).
    pub interface: Option<Interface>,
}

impl KernelSpec {
    /// A spec with no shader, for `..KernelSpec::BLANK` in the launchers' statics.
    pub const BLANK: KernelSpec = KernelSpec {
        name: "",
        file: "",
        source: "",
        bindings: &[],
        params_size: 0,
        constants: &[],
        subgroups: false,
        prelude: None,
        interface: None,
    };

    /// The WGSL the pipeline is built from: `source` (the embedded text or the development
    /// hook's copy) with the generated [`KernelSpec::interface`] and [`KernelSpec::prelude`], if
    /// any, appended (WGSL declarations may follow their use, and the file's line numbers stay
    /// those of naga's messages).
    pub fn text<'a>(&self, source: &'a str) -> std::borrow::Cow<'a, str> {
        if self.interface.is_none() && self.prelude.is_none() {
            return std::borrow::Cow::Borrowed(source);
        }
        let mut s = source.to_string();
        if let Some(i) = &self.interface {
            s.push('\n');
            s.push_str(&i.wgsl(self.bindings));
        }
        if let Some(p) = self.prelude {
            s.push('\n');
            s.push_str(&p());
        }
        std::borrow::Cow::Owned(s)
    }
}

pub(super) struct Pipeline {
    pub spec: &'static KernelSpec,
    pub layout: wgpu::BindGroupLayout,
    pub pipeline: wgpu::ComputePipeline,
    /// Built from the text compiled into the binary, through wgpu's trusted path (no loop
    /// bounding; bounds checks kept).
    pub trusted: bool,
}

/// Builds `spec`'s pipeline from `source` (its embedded text, or the development hook's copy).
/// Only the text compiled into the binary (`source` is `spec.source`) gets the trusted path; any
/// other text (`TEN_SHADER_DIR`) is compiled with every runtime check wgpu has.
pub(super) fn build(device: &wgpu::Device, spec: &'static KernelSpec, source: &str) -> Pipeline {
    let entries: Vec<wgpu::BindGroupLayoutEntry> = spec
        .bindings
        .iter()
        .enumerate()
        .map(|(i, b)| wgpu::BindGroupLayoutEntry {
            binding: i as u32,
            visibility: wgpu::ShaderStages::COMPUTE,
            ty: wgpu::BindingType::Buffer {
                ty: match b {
                    Binding::Uniform => wgpu::BufferBindingType::Uniform,
                    Binding::Read => wgpu::BufferBindingType::Storage { read_only: true },
                    Binding::ReadWrite => wgpu::BufferBindingType::Storage { read_only: false },
                },
                has_dynamic_offset: i == 0,
                min_binding_size: None,
            },
            count: None,
        })
        .collect();
    let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor { label: Some(spec.name), entries: &entries });
    let pl = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some(spec.name),
        bind_group_layouts: &[Some(&layout)],
        immediate_size: 0,
    });
    let desc = wgpu::ShaderModuleDescriptor { label: Some(spec.name), source: wgpu::ShaderSource::Wgsl(spec.text(source)) };
    let trusted = std::ptr::eq(source, spec.source);
    let module = if trusted {
        // Our own shaders only, every loop bounded by its params: wgpu's default loop bounding adds a
        // second exit to every loop, which keeps Mesa's NIR from unrolling the tap loops and costs
        // lavapipe a masked update per iteration (conv2d 64->32 5x5 ran at half speed with it).
        // Bounds checks stay on.
        let checks = wgpu::ShaderRuntimeChecks { force_loop_bounding: false, ..wgpu::ShaderRuntimeChecks::checked() };
        // SAFETY: this is the text compiled into the binary (`source` is `spec.source`, no user
        // input) and every loop in it runs to a bound taken from its params, so none can spin
        // forever; bounds checks are kept. `Engine::new` documents the same duty for specs a
        // library user passes.
        unsafe { device.create_shader_module_trusted(desc, checks) }
    } else {
        device.create_shader_module(desc)
    };
    let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some(spec.name),
        layout: Some(&pl),
        module: &module,
        entry_point: Some("main"),
        compilation_options: wgpu::PipelineCompilationOptions { constants: spec.constants, ..Default::default() },
        cache: None,
    });
    Pipeline { spec, layout, pipeline, trusted }
}
