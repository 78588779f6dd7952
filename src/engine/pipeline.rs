//! What the engine builds: a kernel's [`KernelSpec`] (shader source, binding table, params size,
//! pipeline constants) and the compute pipeline made from it. Binding 0 is always the params
//! uniform, bound with a dynamic offset into the submission's params arena so that one bind
//! group serves every dispatch with the same buffers.

/// One binding of a kernel's group 0, in binding order (0 is always the params uniform).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Binding {
    Uniform,
    Read,
    ReadWrite,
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
}

impl KernelSpec {
    /// The WGSL the pipeline is built from: `source` (the embedded text or the development
    /// hook's copy) with the generated [`KernelSpec::prelude`], if any, appended.
    pub fn text<'a>(&self, source: &'a str) -> std::borrow::Cow<'a, str> {
        match self.prelude {
            Some(p) => std::borrow::Cow::Owned(format!("{source}\n{}", p())),
            None => std::borrow::Cow::Borrowed(source),
        }
    }
}

pub(super) struct Pipeline {
    pub spec: &'static KernelSpec,
    pub layout: wgpu::BindGroupLayout,
    pub pipeline: wgpu::ComputePipeline,
}

/// Builds `spec`'s pipeline from `source` (its embedded text, or the development hook's copy).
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
    // Our own shaders only, every loop bounded by its params: wgpu's default loop bounding adds a
    // second exit to every loop, which keeps Mesa's NIR from unrolling the tap loops and costs
    // lavapipe a masked update per iteration (conv2d 64->32 5x5 ran at half speed with it).
    // Bounds checks stay on.
    let checks = wgpu::ShaderRuntimeChecks { force_loop_bounding: false, ..wgpu::ShaderRuntimeChecks::checked() };
    // SAFETY: ten's shaders are compiled into its binary (no user input; the TEN_SHADER_DIR
    // development hook reads a developer's copies of the same files) and every loop in them
    // runs to a bound taken from its params, so none can spin forever; bounds checks are kept.
    // `Engine::new` documents the same duty for specs a library user passes.
    let module = unsafe { device.create_shader_module_trusted(desc, checks) };
    let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some(spec.name),
        layout: Some(&pl),
        module: &module,
        entry_point: Some("main"),
        compilation_options: wgpu::PipelineCompilationOptions { constants: spec.constants, ..Default::default() },
        cache: None,
    });
    Pipeline { spec, layout, pipeline }
}
