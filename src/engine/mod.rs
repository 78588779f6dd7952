//! `Engine`: the wgpu instance, adapter, device and queue and the compute pipelines of the kernel
//! specs it is given, built once and passed to all work. Owns buffer creation, submission
//! ([`Engine::run`] lends a [`Recorder`] to a closure, submits and checks) and the one function
//! that maps buffers back to the host. It knows kernels only as [`KernelSpec`]s: the registry is
//! `kernels::all()`, above it.

mod choices;
mod pipeline;
mod recorder;
pub mod tensor;

use std::sync::{Arc, Mutex};

use wgpu::util::DeviceExt;

use crate::error::{Error, Result};
use choices::Choices;
pub use choices::{Choice, ShapeKey, Tuned};
use pipeline::Pipeline;
pub use pipeline::{Binding, Interface, KernelSpec};
pub use recorder::Recorder;
use recorder::Submissions;

/// How to pick an adapter. `name` (substring of the adapter name, case-insensitive, or an index
/// into `ten devices`) wins over `WGPU_ADAPTER_NAME`; `WGPU_BACKEND` limits the backends searched.
#[derive(Clone, Debug, Default)]
pub struct AdapterChoice {
    pub name: Option<String>,
}

pub struct Engine {
    /// Kept for the engine's lifetime, as the adapter was found through it.
    _instance: wgpu::Instance,
    adapter: wgpu::Adapter,
    device: wgpu::Device,
    queue: wgpu::Queue,
    info: wgpu::AdapterInfo,
    limits: wgpu::Limits,
    pipelines: Vec<Pipeline>,
    /// A lost device (sticky) and the errors raised outside any error scope (not sticky).
    watch: Arc<Watch>,
    /// The params arena and bind-group cache, locked by each submission for its whole
    /// record-submit-wait (so `run` must not be called from inside its own recording closure).
    ///
    /// Lock order, the one order every path takes: `staging` (a read-back), then `submissions`
    /// (its `run`), then `choices` (a dispatch asking for a tuned pick, held only to clone a
    /// snapshot), then `watch`'s (held only to copy or set a message). `set_choices` takes
    /// `choices` alone. tests/engine.rs runs readers, writers and tuning side by side and fails
    /// on a timeout if an order comes back that can wait in a circle.
    submissions: Mutex<Submissions>,
    /// Read-back staging buffer, grown on demand and reused.
    staging: Mutex<Option<wgpu::Buffer>>,
    /// Subgroup operations available with subgroups of at least 8 invocations (what
    /// `conv2d_sg.wgsl` broadcasts across); see [`Engine::subgroups`].
    subgroups: bool,
    /// Why the subgroup kernels are not used although the adapter offers subgroups (shown by
    /// `describe`).
    fallback_note: Option<String>,
    /// Tuned kernel choices (`crate::net::tune`); empty: the launchers' rules.
    choices: Choices,
}

/// Host-side counters of an engine: dispatches recorded and bind groups created (a cached bind
/// group serves a dispatch without creating one).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Counters {
    pub dispatches: u64,
    pub bind_groups: u64,
}

/// Storage buffers: shaders read and write them, the host uploads into and copies out of them.
pub const STORAGE: wgpu::BufferUsages = wgpu::BufferUsages::STORAGE.union(wgpu::BufferUsages::COPY_DST).union(wgpu::BufferUsages::COPY_SRC);

/// What launchers may ask of an engine while a submission is being recorded: its limits, its
/// subgroups, its tuned choices. [`Recorder::caps`] hands out this, never
/// the [`Engine`]: `Engine::run` and `Engine::read` take the submission lock that the recording
/// holds, so either one called from inside a recording would deadlock, and through `Caps` neither
/// can be written (a compile-fail doctest on `Recorder` checks it).
#[derive(Clone, Copy)]
pub struct Caps<'e>(&'e Engine);

impl<'e> From<&'e Engine> for Caps<'e> {
    fn from(e: &'e Engine) -> Caps<'e> {
        Caps(e)
    }
}

impl<'e> Caps<'e> {
    /// The limits the device was created with.
    pub fn limits(self) -> &'e wgpu::Limits {
        &self.0.limits
    }
    /// See [`Engine::subgroups`].
    pub fn subgroups(self) -> bool {
        self.0.subgroups
    }
    /// See [`Engine::choice`].
    pub fn choice(self, kernel: Tuned, shape: ShapeKey, size: u64) -> Option<String> {
        self.0.choice(kernel, shape, size)
    }
}

/// The environment variable of the shader-directory development hook ([`EngineOptions::shader_dir`]).
pub const SHADER_DIR_ENV: &str = "TEN_SHADER_DIR";

/// What [`Engine::with_options`] can change; the default is [`Engine::new`]'s engine without
/// the environment's hook.
#[derive(Clone, Debug, Default)]
pub struct EngineOptions {
    /// Read each spec's shader from `dir/<spec.file>` in place of the copy compiled in: a
    /// development hook, so that a changed shader (a mutant of `scripts/mutants.sh`) costs a
    /// test run, not a rebuild. A file that cannot be read is an error naming it; the shaders
    /// there must keep the specs' binding contracts.
    pub shader_dir: Option<std::path::PathBuf>,
    /// Ask the device for at most this many workgroups per grid dimension (wgpu's default is
    /// 65,535): the kernels that fold a long 1-D grid into two dimensions then fold at this
    /// limit, so tests reach that path on small buffers.
    pub max_workgroups_per_dimension: Option<u32>,
    /// Build no subgroup kernels even where the adapter has them: the fallback variants, as on
    /// an adapter without subgroups (`TEN_NO_SUBGROUPS=1` sets it).
    pub no_subgroups: bool,
}

impl EngineOptions {
    /// The options [`Engine::new`] uses: the shader directory from `TEN_SHADER_DIR` (unset or
    /// empty: the shaders compiled in) and `no_subgroups` from `TEN_NO_SUBGROUPS`, nothing else
    /// changed.
    pub fn from_env() -> EngineOptions {
        let shader_dir = std::env::var_os(SHADER_DIR_ENV).filter(|d| !d.is_empty()).map(std::path::PathBuf::from);
        EngineOptions { shader_dir, no_subgroups: no_subgroups_env(), ..EngineOptions::default() }
    }
}

pub fn instance() -> wgpu::Instance {
    wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env())
}

/// Every adapter wgpu can see (the backends `WGPU_BACKEND` allows).
pub fn list_adapters(instance: &wgpu::Instance) -> Vec<wgpu::Adapter> {
    pollster::block_on(instance.enumerate_adapters(wgpu::Backends::from_env().unwrap_or(wgpu::Backends::all())))
}

impl Engine {
    /// Builds an engine on the chosen adapter with a pipeline for each of `specs` (ten's are
    /// `kernels::all()`). The shaders are built with wgpu's loop bounding off (it costs lavapipe
    /// half the speed of the conv kernels), so every loop of a spec's shader must end by a bound
    /// it reads from its params, as ten's do.
    ///
    /// With `TEN_SHADER_DIR` set ([`SHADER_DIR_ENV`]) the shaders are read from that directory
    /// instead ([`EngineOptions::shader_dir`]).
    pub fn new(choice: &AdapterChoice, specs: &'static [&'static KernelSpec]) -> Result<Engine> {
        Engine::with_options(choice, specs, &EngineOptions::from_env())
    }

    /// [`Engine::new`] with the [`EngineOptions`] of development and testing.
    pub fn with_options(choice: &AdapterChoice, specs: &'static [&'static KernelSpec], options: &EngineOptions) -> Result<Engine> {
        let sources: Vec<std::borrow::Cow<'static, str>> = specs
            .iter()
            .map(|spec| match &options.shader_dir {
                None => Ok(std::borrow::Cow::Borrowed(spec.source)),
                Some(d) => {
                    let p = d.join(spec.file);
                    std::fs::read_to_string(&p).map(std::borrow::Cow::Owned).map_err(|e| Error::io(p, e))
                }
            })
            .collect::<Result<_>>()?;
        let instance = instance();
        let adapter = pick_adapter(&instance, choice)?;
        let info = adapter.get_info();
        let limits = limits(&adapter, options);
        // Subgroup kernels broadcast from lanes 0..7: only where every subgroup has 8 lanes or more.
        let subgroups = adapter.features().contains(wgpu::Features::SUBGROUP) && info.subgroup_min_size >= 8 && !options.no_subgroups;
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

        let watch = watch_device(&device);
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let built = |sg: bool| -> Vec<Pipeline> {
            specs
                .iter()
                .zip(&sources)
                .filter(|(spec, _)| spec.subgroups == sg)
                .map(|(spec, src)| pipeline::build(&device, spec, src))
                .collect()
        };
        let mut pipelines = built(false);
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Gpu { what: "building pipelines".into(), message: e.to_string() });
        }
        // The subgroup variants are an optimisation: a driver that advertises subgroups but
        // rejects these pipelines gets the fallback kernels, not a failed engine.
        let mut subgroups = subgroups;
        let mut fallback_note = None;
        if subgroups {
            let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
            let sg = built(true);
            match pollster::block_on(scope.pop()) {
                None => pipelines.extend(sg),
                Some(e) => {
                    subgroups = false;
                    fallback_note = Some(format!("subgroup kernels rejected by the driver ({e}); fallback kernels"));
                }
            }
        }
        Ok(Engine {
            _instance: instance,
            adapter,
            device,
            queue,
            info,
            limits,
            pipelines,
            watch,
            submissions: Mutex::new(Submissions::default()),
            staging: Mutex::new(None),
            subgroups,
            fallback_note,
            choices: Choices::default(),
        })
    }

    /// Whether subgroup kernels (`KernelSpec::subgroups`) are built: the adapter has subgroup
    /// operations with at least 8 invocations per subgroup, and `TEN_NO_SUBGROUPS` is not set.
    pub fn subgroups(&self) -> bool {
        self.subgroups
    }

    pub fn adapter(&self) -> &wgpu::Adapter {
        &self.adapter
    }
    pub fn device(&self) -> &wgpu::Device {
        &self.device
    }
    pub fn queue(&self) -> &wgpu::Queue {
        &self.queue
    }
    pub fn info(&self) -> &wgpu::AdapterInfo {
        &self.info
    }
    /// The limits the device was created with.
    pub fn limits(&self) -> &wgpu::Limits {
        &self.limits
    }

    /// Dispatches recorded and bind groups created since the engine was built.
    pub fn counters(&self) -> Counters {
        self.submissions.lock().map(|s| Counters { dispatches: s.dispatches, bind_groups: s.groups_created }).unwrap_or_default()
    }

    /// Replaces the tuned choices (`crate::net::tune` installs them; an empty list restores the
    /// launchers' rules).
    pub fn set_choices(&self, choices: Vec<Choice>) {
        self.choices.set(choices);
    }

    /// The tuned choices in use.
    pub fn choices(&self) -> Vec<Choice> {
        self.choices.all()
    }

    /// The tuned pick for `kernel` on `shape`, from the timing at the size nearest `size`
    /// pixels, if the engine was tuned for that shape.
    pub fn choice(&self, kernel: Tuned, shape: ShapeKey, size: u64) -> Option<String> {
        self.choices.get(kernel, shape, size)
    }

    /// Whether a pipeline is built for `spec` (subgroup specs only where the engine has
    /// subgroups).
    pub fn has(&self, spec: &'static KernelSpec) -> bool {
        self.pipelines.iter().any(|p| std::ptr::eq(p.spec, spec))
    }

    /// Whether `spec`'s pipeline was built through wgpu's trusted path: only from the shader text
    /// compiled into the binary, never from a `TEN_SHADER_DIR` copy (None: not built).
    pub fn trusted(&self, spec: &'static KernelSpec) -> Option<bool> {
        self.pipelines.iter().find(|p| std::ptr::eq(p.spec, spec)).map(|p| p.trusted)
    }

    /// The pipeline built for `spec` and its index, or why there is none.
    fn pipeline(&self, spec: &'static KernelSpec) -> Result<(usize, &Pipeline)> {
        self.pipelines.iter().enumerate().find(|(_, p)| std::ptr::eq(p.spec, spec)).ok_or_else(|| {
            Error::Shape(if spec.subgroups && !self.subgroups {
                format!("{}: needs subgroups of >= 8 invocations, which this engine on {} does not use", spec.name, self.info.name)
            } else {
                format!("kernel {} not built", spec.name)
            })
        })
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
        self.scoped(label, || {
            self.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: bytes.max(16).div_ceil(16) * 16,
                usage: STORAGE,
                mapped_at_creation: false,
            })
        })
    }

    pub fn upload(&self, label: &str, data: &[f32]) -> Result<wgpu::Buffer> {
        self.check_size(label, (data.len() * 4) as u64)?;
        let mut v = data.to_vec();
        // Keep every buffer a multiple of 16 bytes so vec4 views are whole.
        v.resize(data.len().max(4).div_ceil(4) * 4, 0.0);
        self.scoped(label, || {
            self.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents: bytemuck::cast_slice(&v),
                usage: STORAGE,
            })
        })
    }

    /// Queues a write of `data` at `offset_floats` of `buffer` (before the next submission); a
    /// write past the buffer's end is this call's error.
    pub fn write(&self, buffer: &wgpu::Buffer, offset_floats: usize, data: &[f32]) -> Result<()> {
        self.scoped("writing a buffer", || self.queue.write_buffer(buffer, (offset_floats * 4) as u64, bytemuck::cast_slice(data)))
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

    /// Lends a [`Recorder`] to `f`, submits what it recorded, waits, and turns any validation or
    /// out-of-memory error (or a lost device) into an `Error` naming `what`. Work that fails here
    /// produced no result.
    pub fn run<T>(&self, what: &str, f: impl FnOnce(&mut Recorder<'_>) -> Result<T>) -> Result<T> {
        self.check_lost()?;
        let state = self.submissions.lock().map_err(|_| Error::Internal("submission lock poisoned".into()))?;
        let oom = self.device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let val = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let mut rec = Recorder::new(self, state);
        let out = f(&mut rec);
        let (commands, mut state) = rec.finish();
        let out = match out {
            Ok(v) => v,
            Err(e) => {
                // A recording that failed is not submitted: its commands are dropped and the
                // params it wrote are discarded; its scopes are closed (what they caught came
                // from the same failed recording).
                drop(commands);
                state.discard();
                let _ = pollster::block_on(val.pop());
                let _ = pollster::block_on(oom.pop());
                return Err(e);
            }
        };
        state.finish(&self.queue);
        self.queue.submit([commands]);
        let ev = pollster::block_on(val.pop());
        let eo = pollster::block_on(oom.pop());
        if let Some(e) = ev.or(eo) {
            return Err(Error::Gpu { what: what.into(), message: e.to_string() });
        }
        self.wait()?;
        drop(state);
        Ok(out)
    }

    /// Runs `make` (buffer creation, a queue write) inside validation and out-of-memory scopes,
    /// so that its error is this operation's, named by `what`, and not an uncaptured one.
    fn scoped<T>(&self, what: &str, make: impl FnOnce() -> T) -> Result<T> {
        let oom = self.device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let val = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let v = make();
        let ev = pollster::block_on(val.pop());
        let eo = pollster::block_on(oom.pop());
        match ev.or(eo) {
            Some(e) => Err(Error::Gpu { what: what.into(), message: e.to_string() }),
            None => Ok(v),
        }
    }

    pub fn wait(&self) -> Result<()> {
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| Error::Gpu { what: "waiting for the queue".into(), message: e.to_string() })?;
        self.check_lost()
    }

    /// Only a lost device is sticky: every later operation fails with it.
    fn check_lost(&self) -> Result<()> {
        if let Some(m) = self.watch.lost.lock().ok().and_then(|g| g.clone()) {
            return Err(Error::DeviceLost(m));
        }
        Ok(())
    }

    /// The errors wgpu raised outside any of this engine's error scopes since the last call (a
    /// library user's own use of [`Engine::device`]), oldest first, at most 16 kept. They fail no
    /// later operation: the engine's own work runs inside scopes and reports its own errors.
    pub fn take_uncaptured(&self) -> Vec<String> {
        self.watch.uncaptured.lock().map(|mut g| std::mem::take(&mut *g)).unwrap_or_default()
    }

    /// Copies `len` floats from `offset` (floats) of `buffer` to the host and returns them.
    pub fn read(&self, buffer: &wgpu::Buffer, offset: usize, len: usize) -> Result<Vec<f32>> {
        self.read_with(buffer, offset, len, <[f32]>::to_vec)
    }

    /// The one place buffers come back to the host: copies `len` floats from `offset` (floats)
    /// into a staging buffer, maps it and lends them to `f` (which copies out only what it
    /// needs: a tile's core, not its padded planes).
    pub fn read_with<T>(&self, buffer: &wgpu::Buffer, offset: usize, len: usize, f: impl FnOnce(&[f32]) -> T) -> Result<T> {
        if len == 0 {
            return Ok(f(&[]));
        }
        let bytes = (len * 4) as u64;
        let mut cache = self.staging.lock().map_err(|_| Error::Internal("staging buffer lock poisoned".into()))?;
        if cache.as_ref().is_none_or(|b| b.size() < bytes) {
            *cache = Some(self.scoped("readback buffer", || {
                self.device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("readback"),
                    size: bytes.div_ceil(1 << 16) << 16,
                    usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                })
            })?);
        }
        let staging = cache.as_ref().ok_or_else(|| Error::Internal("no staging buffer".into()))?;
        self.run("reading back", |rec| {
            rec.copy(buffer, (offset * 4) as u64, staging, 0, bytes);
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
            f(bytemuck::cast_slice::<u8, f32>(&view))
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
            return all.into_iter().nth(i).ok_or(Error::AdapterNotFound { wanted: format!("number {i}"), found: names });
        }
        let lw = w.to_lowercase();
        return all
            .into_iter()
            .find(|a| a.get_info().name.to_lowercase().contains(&lw))
            .ok_or(Error::AdapterNotFound { wanted: format!("named like {w:?}"), found: names });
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

/// The limits an engine asks for: everything the adapter offers for large bindings (large
/// images), the downlevel defaults otherwise, and the testing cap on workgroups per dimension.
fn limits(adapter: &wgpu::Adapter, options: &EngineOptions) -> wgpu::Limits {
    let al = adapter.limits();
    let limits = wgpu::Limits {
        max_storage_buffer_binding_size: al.max_storage_buffer_binding_size,
        max_buffer_size: al.max_buffer_size,
        max_storage_buffers_per_shader_stage: al.max_storage_buffers_per_shader_stage.min(8),
        ..wgpu::Limits::downlevel_defaults()
    };
    match options.max_workgroups_per_dimension {
        Some(m) => wgpu::Limits { max_compute_workgroups_per_dimension: m.clamp(1, limits.max_compute_workgroups_per_dimension), ..limits },
        None => limits,
    }
}

/// Where a lost device and errors outside an error scope are recorded (they must not panic the
/// process). A lost device fails every later operation; an uncaptured error is kept for
/// [`Engine::take_uncaptured`] and fails nothing: one stray validation error must not poison the
/// engine for the rest of the process.
#[derive(Default)]
struct Watch {
    lost: Mutex<Option<String>>,
    uncaptured: Mutex<Vec<String>>,
}

fn watch_device(device: &wgpu::Device) -> Arc<Watch> {
    let watch = Arc::new(Watch::default());
    let w = watch.clone();
    device.set_device_lost_callback(move |reason, msg| {
        if let Ok(mut g) = w.lost.lock() {
            *g = Some(format!("{reason:?}: {msg}"));
        }
    });
    let w = watch.clone();
    device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
        if let Ok(mut g) = w.uncaptured.lock() {
            if g.len() < 16 {
                g.push(e.to_string());
            }
        }
    }));
    watch
}

/// `TEN_NO_SUBGROUPS=1` (any value but empty or 0) builds an engine without subgroup kernels:
/// the fallback variants, as on an adapter without subgroups.
fn no_subgroups_env() -> bool {
    std::env::var("TEN_NO_SUBGROUPS").is_ok_and(|v| !v.is_empty() && v != "0")
}
