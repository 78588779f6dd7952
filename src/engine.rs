//! `Engine`: the wgpu instance, adapter, device, queue and every compute pipeline, built once and
//! passed to all kernels. Owns buffer creation, dispatch recording, checked submission and the one
//! function that maps buffers back to the host.

use std::sync::{Arc, Mutex};

use wgpu::util::DeviceExt;

use crate::error::{Error, Result};
use crate::kernels::{self, Binding, KernelSpec};

/// How to pick an adapter. `name` (substring of the adapter name, case-insensitive, or an index
/// into `ten devices`) wins over `WGPU_ADAPTER_NAME`; `WGPU_BACKEND` limits the backends searched.
#[derive(Clone, Debug, Default)]
pub struct AdapterChoice {
    pub name: Option<String>,
}

struct Pipeline {
    spec: &'static KernelSpec,
    layout: wgpu::BindGroupLayout,
    pipeline: wgpu::ComputePipeline,
}

pub struct Engine {
    pub instance: wgpu::Instance,
    pub adapter: wgpu::Adapter,
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub info: wgpu::AdapterInfo,
    pub limits: wgpu::Limits,
    pipelines: Vec<Pipeline>,
    lost: Arc<Mutex<Option<String>>>,
    /// Kernel params of the submission being recorded (see [`Arena`]).
    arena: Mutex<Arena>,
    /// Read-back staging buffer, grown on demand and reused.
    staging: Mutex<Option<wgpu::Buffer>>,
    /// Held by `run` for a whole record-submit-wait, so the arena serves one submission at a time
    /// (so `run` must not be called from inside its own recording closure).
    submit: Mutex<()>,
    /// The thread inside `run`'s recording closure, if any: a dispatch from anywhere else would
    /// never get its params uploaded. A thread id, not a flag, because the engine is shared
    /// between threads: while one records, another's stray dispatch must still be refused.
    recording: Mutex<Option<std::thread::ThreadId>>,
    /// Subgroup operations available with subgroups of at least 8 invocations (what
    /// `conv2d_sg.wgsl` broadcasts across); see [`Engine::subgroups`].
    subgroups: bool,
    /// Why the subgroup kernels are not used although the adapter offers subgroups (shown by
    /// `describe`).
    fallback_note: Option<String>,
}

/// Uniform memory for the params of every dispatch of one submission: fixed-size chunks, each a
/// uniform buffer, filled on the host while recording and uploaded with one `write_buffer` per
/// chunk just before the submit. Chunks are kept, so steady-state work (every tile of every
/// frame, every training step) allocates no buffers.
struct Arena {
    chunks: Vec<(wgpu::Buffer, Vec<u8>)>,
    cur: usize,
}

/// Bytes per arena chunk and the slot of one dispatch's params (the largest
/// min_uniform_buffer_offset_alignment wgpu allows).
const ARENA_CHUNK: u64 = 64 << 10;
const ARENA_SLOT: u64 = 256;

/// Storage buffers: shaders read and write them, the host uploads into and copies out of them.
pub const STORAGE: wgpu::BufferUsages = wgpu::BufferUsages::STORAGE.union(wgpu::BufferUsages::COPY_DST).union(wgpu::BufferUsages::COPY_SRC);

pub fn instance() -> wgpu::Instance {
    wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env())
}

/// Every adapter wgpu can see (the backends `WGPU_BACKEND` allows).
pub fn list_adapters(instance: &wgpu::Instance) -> Vec<wgpu::Adapter> {
    pollster::block_on(instance.enumerate_adapters(wgpu::Backends::from_env().unwrap_or(wgpu::Backends::all())))
}

impl Engine {
    pub fn new(choice: &AdapterChoice) -> Result<Engine> {
        let instance = instance();
        let adapter = pick_adapter(&instance, choice)?;
        let info = adapter.get_info();
        let al = adapter.limits();
        // Large images need large bindings: ask for everything the adapter offers there.
        let limits = wgpu::Limits {
            max_storage_buffer_binding_size: al.max_storage_buffer_binding_size,
            max_buffer_size: al.max_buffer_size,
            max_storage_buffers_per_shader_stage: al.max_storage_buffers_per_shader_stage.min(8),
            ..wgpu::Limits::downlevel_defaults()
        };
        // Subgroup kernels broadcast from lanes 0..7: only where every subgroup has 8 lanes or more.
        let subgroups = adapter.features().contains(wgpu::Features::SUBGROUP) && info.subgroup_min_size >= 8 && !no_subgroups_env();
        let features = if subgroups { wgpu::Features::SUBGROUP } else { wgpu::Features::empty() };
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("ten"),
            required_features: features,
            required_limits: limits.clone(),
            experimental_features: wgpu::ExperimentalFeatures::disabled(),
            memory_hints: wgpu::MemoryHints::Performance,
            trace: wgpu::Trace::Off,
        }))
        .map_err(|e| Error::Device { adapter: info.name.clone(), reason: e.to_string() })?;

        let lost = Arc::new(Mutex::new(None::<String>));
        let l2 = lost.clone();
        device.set_device_lost_callback(move |reason, msg| {
            if let Ok(mut g) = l2.lock() {
                *g = Some(format!("{reason:?}: {msg}"));
            }
        });
        // Errors outside an error scope must not panic the process: record them; the next
        // checked submission reports them.
        let l3 = lost.clone();
        device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
            if let Ok(mut g) = l3.lock() {
                g.get_or_insert_with(|| format!("uncaptured: {e}"));
            }
        }));

        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let mut pipelines: Vec<Pipeline> =
            kernels::ALL.iter().filter(|spec| !spec.subgroups).map(|spec| build_pipeline(&device, spec)).collect();
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Gpu { what: "building pipelines".into(), message: e.to_string() });
        }
        // The subgroup variants are an optimisation: a driver that advertises subgroups but
        // rejects these pipelines gets the fallback kernels, not a failed engine.
        let mut subgroups = subgroups;
        let mut fallback_note = None;
        if subgroups {
            let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
            let sg: Vec<Pipeline> = kernels::ALL.iter().filter(|spec| spec.subgroups).map(|spec| build_pipeline(&device, spec)).collect();
            match pollster::block_on(scope.pop()) {
                None => pipelines.extend(sg),
                Some(e) => {
                    subgroups = false;
                    fallback_note = Some(format!("subgroup kernels rejected by the driver ({e}); fallback kernels"));
                }
            }
        }
        let arena = Mutex::new(Arena { chunks: Vec::new(), cur: 0 });
        Ok(Engine {
            instance,
            adapter,
            device,
            queue,
            info,
            limits,
            pipelines,
            lost,
            arena,
            staging: Mutex::new(None),
            submit: Mutex::new(()),
            recording: Mutex::new(None),
            subgroups,
            fallback_note,
        })
    }

    /// Whether subgroup kernels (`KernelSpec::subgroups`) are built: the adapter has subgroup
    /// operations with at least 8 invocations per subgroup, and `TEN_NO_SUBGROUPS` is not set.
    pub fn subgroups(&self) -> bool {
        self.subgroups
    }

    /// One line for logs: name, backend, driver.
    pub fn describe(&self) -> String {
        let mut d = format!(
            "{} ({:?}, {:?}, driver {} {})",
            self.info.name, self.info.backend, self.info.device_type, self.info.driver, self.info.driver_info
        );
        if let Some(n) = &self.fallback_note {
            d += &format!(" [{n}]");
        }
        d
    }

    /// Largest single storage binding, bytes.
    pub fn max_binding(&self) -> u64 {
        self.limits.max_storage_buffer_binding_size.min(self.limits.max_buffer_size)
    }

    pub fn storage(&self, label: &str, bytes: u64) -> Result<wgpu::Buffer> {
        self.check_size(label, bytes)?;
        Ok(self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size: bytes.max(16).div_ceil(16) * 16,
            usage: STORAGE,
            mapped_at_creation: false,
        }))
    }

    pub fn upload(&self, label: &str, data: &[f32]) -> Result<wgpu::Buffer> {
        self.check_size(label, (data.len() * 4) as u64)?;
        let mut v = data.to_vec();
        // Keep every buffer a multiple of 16 bytes so vec4 views are whole.
        v.resize(data.len().max(4).div_ceil(4) * 4, 0.0);
        Ok(self.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some(label),
            contents: bytemuck::cast_slice(&v),
            usage: STORAGE,
        }))
    }

    pub fn write(&self, buffer: &wgpu::Buffer, offset_floats: usize, data: &[f32]) {
        self.queue.write_buffer(buffer, (offset_floats * 4) as u64, bytemuck::cast_slice(data));
    }

    fn check_size(&self, label: &str, bytes: u64) -> Result<()> {
        if bytes > self.max_binding() {
            return Err(Error::Memory(format!(
                "{label} needs {} MiB, over the adapter's largest binding of {} MiB",
                bytes >> 20,
                self.max_binding() >> 20
            )));
        }
        Ok(())
    }

    /// Records one dispatch of `spec` into `enc`: a uniform with `params`, a bind group over
    /// `buffers` (bindings 1..), and `grid` workgroups.
    pub fn dispatch<P: bytemuck::Pod>(
        &self,
        enc: &mut wgpu::CommandEncoder,
        spec: &'static KernelSpec,
        params: &P,
        buffers: &[&wgpu::Buffer],
        grid: [u32; 3],
    ) -> Result<()> {
        let pl = self.pipelines.iter().find(|p| p.spec.name == spec.name).ok_or_else(|| {
            Error::Shape(if spec.subgroups {
                format!("{}: needs subgroups of >= 8 invocations, which this engine on {} does not use", spec.name, self.info.name)
            } else {
                format!("kernel {} not built", spec.name)
            })
        })?;
        debug_assert_eq!(std::mem::size_of::<P>(), spec.params_size, "{} params", spec.name);
        if buffers.len() + 1 != spec.bindings.len() {
            return Err(Error::Shape(format!("{}: {} buffers for {} bindings", spec.name, buffers.len(), spec.bindings.len() - 1)));
        }
        let maxg = self.limits.max_compute_workgroups_per_dimension;
        if grid.iter().any(|&g| g > maxg) {
            return Err(Error::Shape(format!("{}: grid {grid:?} exceeds {maxg} workgroups per dimension", spec.name)));
        }
        if grid.contains(&0) {
            return Ok(());
        }
        if self.recording.lock().map_or(true, |r| *r != Some(std::thread::current().id())) {
            return Err(Error::Shape(format!("{}: dispatch recorded outside Engine::run (its params would never be uploaded)", spec.name)));
        }
        let bytes = bytemuck::bytes_of(params);
        let slot = ARENA_SLOT.max(self.limits.min_uniform_buffer_offset_alignment as u64);
        if bytes.len() as u64 > slot {
            return Err(Error::Shape(format!("{}: params of {} bytes exceed a uniform slot", spec.name, bytes.len())));
        }
        let mut arena = self.arena.lock().map_err(|_| Error::Internal("uniform arena lock poisoned".into()))?;
        if arena.chunks.get(arena.cur).is_some_and(|c| c.1.len() as u64 + slot > ARENA_CHUNK) {
            arena.cur += 1;
        }
        if arena.cur == arena.chunks.len() {
            let b = self.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("params arena"),
                size: ARENA_CHUNK,
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            arena.chunks.push((b, Vec::with_capacity(ARENA_CHUNK as usize)));
        }
        let cur = arena.cur;
        let (ubuf, data) = &mut arena.chunks[cur];
        let offset = data.len() as u64;
        data.extend_from_slice(bytes);
        data.resize((offset + slot) as usize, 0);
        let ubuf = ubuf.clone();
        drop(arena);
        let ures = wgpu::BindingResource::Buffer(wgpu::BufferBinding {
            buffer: &ubuf,
            offset,
            size: std::num::NonZeroU64::new(bytes.len() as u64),
        });
        let mut entries = vec![wgpu::BindGroupEntry { binding: 0, resource: ures }];
        for (i, b) in buffers.iter().enumerate() {
            entries.push(wgpu::BindGroupEntry { binding: i as u32 + 1, resource: b.as_entire_binding() });
        }
        let bg =
            self.device.create_bind_group(&wgpu::BindGroupDescriptor { label: Some(spec.name), layout: &pl.layout, entries: &entries });
        let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor { label: Some(spec.name), timestamp_writes: None });
        pass.set_pipeline(&pl.pipeline);
        pass.set_bind_group(0, &bg, &[]);
        pass.dispatch_workgroups(grid[0], grid[1], grid[2]);
        Ok(())
    }

    fn set_recording(&self, who: Option<std::thread::ThreadId>) {
        if let Ok(mut r) = self.recording.lock() {
            *r = who;
        }
    }

    fn encoder(&self) -> wgpu::CommandEncoder {
        self.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("ten") })
    }

    /// Records with `f`, submits, waits, and turns any validation or out-of-memory error (or a
    /// lost device) into an `Error` naming `what`. Work that fails here produced no result.
    pub fn run<T>(&self, what: &str, f: impl FnOnce(&mut wgpu::CommandEncoder) -> Result<T>) -> Result<T> {
        self.check_lost()?;
        let _one = self.submit.lock().map_err(|_| Error::Internal("submission lock poisoned".into()))?;
        let oom = self.device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let val = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let mut enc = self.encoder();
        self.set_recording(Some(std::thread::current().id()));
        let out = f(&mut enc);
        self.set_recording(None);
        // Upload the params recorded into the arena; write_buffer lands before this submit and
        // after every earlier one, so the chunks can be refilled by the next run.
        if let Ok(mut arena) = self.arena.lock() {
            for (b, data) in arena.chunks.iter_mut() {
                if !data.is_empty() {
                    self.queue.write_buffer(b, 0, data);
                    data.clear();
                }
            }
            arena.cur = 0;
        }
        self.queue.submit([enc.finish()]);
        let ev = pollster::block_on(val.pop());
        let eo = pollster::block_on(oom.pop());
        let out = out?;
        if let Some(e) = ev.or(eo) {
            return Err(Error::Gpu { what: what.into(), message: e.to_string() });
        }
        self.wait()?;
        Ok(out)
    }

    pub fn wait(&self) -> Result<()> {
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| Error::Gpu { what: "waiting for the queue".into(), message: e.to_string() })?;
        self.check_lost()
    }

    fn check_lost(&self) -> Result<()> {
        if let Some(m) = self.lost.lock().ok().and_then(|g| g.clone()) {
            return Err(Error::DeviceLost(m));
        }
        Ok(())
    }

    /// The one place buffers come back to the host: copies `len` floats from `offset` (floats)
    /// into a staging buffer, maps it and returns them.
    pub fn read(&self, buffer: &wgpu::Buffer, offset: usize, len: usize) -> Result<Vec<f32>> {
        if len == 0 {
            return Ok(Vec::new());
        }
        let bytes = (len * 4) as u64;
        let mut cache = self.staging.lock().map_err(|_| Error::Internal("staging buffer lock poisoned".into()))?;
        if cache.as_ref().is_none_or(|b| b.size() < bytes) {
            *cache = Some(self.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("readback"),
                size: bytes.div_ceil(1 << 16) << 16,
                usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            }));
        }
        let staging = cache.as_ref().ok_or_else(|| Error::Internal("no staging buffer".into()))?;
        self.run("reading back", |enc| {
            enc.copy_buffer_to_buffer(buffer, (offset * 4) as u64, staging, 0, bytes);
            Ok(())
        })?;
        let slice = staging.slice(..bytes);
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        self.wait()?;
        rx.recv()
            .map_err(|_| Error::Gpu { what: "mapping".into(), message: "map callback never ran".into() })?
            .map_err(|e| Error::Gpu { what: "mapping".into(), message: e.to_string() })?;
        let data = {
            let view = slice.get_mapped_range().map_err(|e| Error::Gpu { what: "mapping".into(), message: e.to_string() })?;
            bytemuck::cast_slice::<u8, f32>(&view).to_vec()
        };
        staging.unmap();
        Ok(data)
    }
}

fn pick_adapter(instance: &wgpu::Instance, choice: &AdapterChoice) -> Result<wgpu::Adapter> {
    let wanted = choice.name.clone().or_else(|| std::env::var("WGPU_ADAPTER_NAME").ok()).filter(|s| !s.is_empty());
    let all = list_adapters(instance);
    if let Some(w) = wanted {
        let names: Vec<String> = all.iter().map(|a| a.get_info().name).collect();
        if let Ok(i) = w.parse::<usize>() {
            return all.into_iter().nth(i).ok_or_else(|| Error::NoAdapter { detail: format!("no adapter number {i}; found {names:?}") });
        }
        let lw = w.to_lowercase();
        return all
            .into_iter()
            .find(|a| a.get_info().name.to_lowercase().contains(&lw))
            .ok_or_else(|| Error::NoAdapter { detail: format!("none named like {w:?}; found {names:?}") });
    }
    match pollster::block_on(
        instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            ..Default::default()
        }),
    ) {
        Ok(a) => Ok(a),
        Err(e) => all.into_iter().next().ok_or_else(|| Error::NoAdapter { detail: e.to_string() }),
    }
}

/// `TEN_NO_SUBGROUPS=1` (any value but empty or 0) builds an engine without subgroup kernels:
/// the fallback variants, as on an adapter without subgroups.
fn no_subgroups_env() -> bool {
    std::env::var("TEN_NO_SUBGROUPS").is_ok_and(|v| !v.is_empty() && v != "0")
}

fn build_pipeline(device: &wgpu::Device, spec: &'static KernelSpec) -> Pipeline {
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
                has_dynamic_offset: false,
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
    let desc = wgpu::ShaderModuleDescriptor { label: Some(spec.name), source: wgpu::ShaderSource::Wgsl(spec.source.into()) };
    // Our own shaders only, every loop bounded by its params: wgpu's default loop bounding adds a
    // second exit to every loop, which keeps Mesa's NIR from unrolling the tap loops and costs
    // lavapipe a masked update per iteration (conv2d 64->32 5x5 ran at half speed with it).
    // Bounds checks stay on.
    let checks = wgpu::ShaderRuntimeChecks { force_loop_bounding: false, ..wgpu::ShaderRuntimeChecks::checked() };
    // SAFETY: the shaders are compiled into this binary (no user input) and every loop in them
    // runs to a bound taken from its params, so none can spin forever; bounds checks are kept.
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
