//! `Recorder`: one submission being recorded. `Engine::run` makes it, hands it to the recording
//! closure and submits what it recorded, so a dispatch outside a submission cannot be written.
//! It owns the command encoder, one open compute pass (ended only for a clear or a copy), the
//! params arena and a bind-group cache.
//!
//! Params: fixed-size chunks of uniform memory, filled on the host while recording and uploaded
//! with one `write_buffer` per chunk just before the submit; each dispatch gets a 256-byte slot,
//! bound through a dynamic offset. Bind groups are keyed by (pipeline, arena chunk, buffers), so
//! steady-state work (every tile of every frame, every training step) creates neither buffers
//! nor bind groups. Entries unused for [`KEEP`] submissions are dropped, so a cached bind group
//! keeps a freed workspace alive only briefly.

use std::collections::HashMap;
use std::sync::MutexGuard;

use super::pipeline::KernelSpec;
use super::{Caps, Counters, Engine};
use crate::error::{Error, Result};

/// Bytes per arena chunk and the slot of one dispatch's params (the largest
/// min_uniform_buffer_offset_alignment wgpu allows).
const ARENA_CHUNK: u64 = 64 << 10;
const ARENA_SLOT: u64 = 256;
/// Submissions a cached bind group survives unused.
const KEEP: u64 = 16;
/// Cached bind groups at most; past it the cache starts over.
const MAX_GROUPS: usize = 1024;

#[derive(Clone, PartialEq, Eq, Hash)]
struct GroupKey {
    pipeline: usize,
    chunk: usize,
    buffers: Vec<wgpu::Buffer>,
}

/// What outlives one submission: the arena's chunks and the bind-group cache. Held locked by
/// the `Recorder` for the whole record-submit-wait, so one submission records at a time.
#[derive(Default)]
pub(super) struct Submissions {
    chunks: Vec<(wgpu::Buffer, Vec<u8>)>,
    cur: usize,
    groups: HashMap<GroupKey, (wgpu::BindGroup, u64)>,
    serial: u64,
    /// Dispatches recorded and bind groups created, since the engine was built.
    pub dispatches: u64,
    pub groups_created: u64,
}

impl Submissions {
    /// Uploads the params recorded into the arena (write_buffer lands before the next submit and
    /// after every earlier one, so the chunks can be refilled by the next submission) and ages
    /// the bind-group cache.
    pub(super) fn finish(&mut self, queue: &wgpu::Queue) {
        for (b, data) in self.chunks.iter_mut() {
            if !data.is_empty() {
                queue.write_buffer(b, 0, data);
                data.clear();
            }
        }
        self.cur = 0;
        self.serial += 1;
        let serial = self.serial;
        self.groups.retain(|_, (_, last)| serial - *last <= KEEP);
    }

    /// Forgets the params of a recording that is not submitted (nothing is uploaded).
    pub(super) fn discard(&mut self) {
        for (_, data) in self.chunks.iter_mut() {
            data.clear();
        }
        self.cur = 0;
        self.serial += 1;
    }

    /// Writes `bytes` into the next `slot` of the params arena (a new chunk when the current one
    /// is full): the chunk and the offset within it.
    fn write_params(&mut self, device: &wgpu::Device, bytes: &[u8], slot: u64, name: &str) -> Result<(usize, u32)> {
        if bytes.len() as u64 > slot {
            return Err(Error::Shape(format!("{name}: params of {} bytes exceed a uniform slot", bytes.len())));
        }
        if self.chunks.get(self.cur).is_some_and(|c| c.1.len() as u64 + slot > ARENA_CHUNK) {
            self.cur += 1;
        }
        if self.cur == self.chunks.len() {
            let b = device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("params arena"),
                size: ARENA_CHUNK,
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            self.chunks.push((b, Vec::with_capacity(ARENA_CHUNK as usize)));
        }
        let data = &mut self.chunks[self.cur].1;
        let offset = data.len() as u32;
        data.extend_from_slice(bytes);
        data.resize(offset as usize + slot as usize, 0);
        Ok((self.cur, offset))
    }
}

/// A dispatch's contract: params of the spec's size, one buffer per binding after the params,
/// a grid within the adapter's `max` workgroups per dimension.
fn check(spec: &KernelSpec, params: usize, buffers: usize, grid: [u32; 3], max: u32) -> Result<()> {
    if params != spec.params_size {
        return Err(Error::Shape(format!("{}: params of {params} bytes, the spec says {}", spec.name, spec.params_size)));
    }
    if buffers + 1 != spec.bindings.len() {
        return Err(Error::Shape(format!("{}: {buffers} buffers for {} bindings", spec.name, spec.bindings.len() - 1)));
    }
    if grid.iter().any(|&g| g > max) {
        return Err(Error::Shape(format!("{}: grid {grid:?} exceeds {max} workgroups per dimension", spec.name)));
    }
    Ok(())
}

/// Records the dispatches, clears and copies of one submission (see the module header).
/// Made only by [`Engine::run`], so it cannot outlive the closure it is lent to:
///
/// ```no_run
/// # fn demo(e: &ten::Engine, w: &wgpu::Buffer, g: &wgpu::Buffer, v: &wgpu::Buffer) -> ten::Result<()> {
/// let step = ten::op::SgdStep { lr: 1e-3, momentum: 0.9, wd: 0.0 };
/// e.run("one step", |rec| ten::kernels::sgd::sgd(rec, 64, step, w, g, v))?;
/// # Ok(()) }
/// ```
///
/// Nor can a recording reach the engine's own submissions (they would wait for the lock this one
/// holds): [`Recorder::caps`] has no `run` or `read`.
///
/// ```compile_fail,E0599
/// # fn demo(e: &ten::Engine, b: &wgpu::Buffer) -> ten::Result<()> {
/// e.run("deadlock", |rec| {
///     rec.caps().read(b, 0, 4)?;
///     Ok(())
/// })?;
/// # Ok(()) }
/// ```
///
/// Keeping it past the closure does not compile:
///
/// ```compile_fail
/// # fn demo(e: &ten::Engine) -> ten::Result<()> {
/// let mut kept = None;
/// e.run("escape", |rec| {
///     kept = Some(rec);
///     Ok(())
/// })?;
/// # Ok(()) }
/// ```
pub struct Recorder<'e> {
    // Declared before `enc`: the pass borrows the encoder and must end first.
    pass: Option<wgpu::ComputePass<'static>>,
    enc: wgpu::CommandEncoder,
    engine: &'e Engine,
    state: MutexGuard<'e, Submissions>,
    /// This submission's dispatches and bind groups created so far.
    counted: Counters,
}

impl<'e> Recorder<'e> {
    pub(super) fn new(engine: &'e Engine, state: MutexGuard<'e, Submissions>) -> Recorder<'e> {
        let enc = engine.device().create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("ten") });
        Recorder { pass: None, enc, engine, state, counted: Counters::default() }
    }

    /// What the launchers may ask of this submission's engine (limits, subgroups, tuned choices):
    /// [`Caps`], not the engine, whose `run` and `read` would deadlock on the lock this recording
    /// holds.
    pub fn caps(&self) -> Caps<'e> {
        Caps::from(self.engine)
    }

    /// Records one dispatch of `spec`: `params` into the arena, a bind group over `buffers`
    /// (bindings 1..), and `grid` workgroups. A grid with a zero dimension records nothing.
    pub fn dispatch<P: bytemuck::Pod>(
        &mut self,
        spec: &'static KernelSpec,
        params: &P,
        buffers: &[&wgpu::Buffer],
        grid: [u32; 3],
    ) -> Result<()> {
        let engine = self.engine;
        let (index, pl) = engine.pipeline(spec)?;
        let maxg = engine.limits().max_compute_workgroups_per_dimension;
        check(spec, std::mem::size_of::<P>(), buffers.len(), grid, maxg)?;
        if grid.contains(&0) {
            return Ok(());
        }
        let slot = ARENA_SLOT.max(engine.limits().min_uniform_buffer_offset_alignment as u64);
        let st = &mut *self.state;
        let (chunk, offset) = st.write_params(engine.device(), bytemuck::bytes_of(params), slot, spec.name)?;
        let ubuf = &st.chunks[chunk].0;
        let key = GroupKey { pipeline: index, chunk, buffers: buffers.iter().map(|&b| b.clone()).collect() };
        let serial = st.serial;
        let bg = match st.groups.get_mut(&key) {
            Some((bg, last)) => {
                *last = serial;
                bg.clone()
            }
            None => {
                let mut entries = vec![wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                        buffer: ubuf,
                        offset: 0,
                        size: std::num::NonZeroU64::new(spec.params_size as u64),
                    }),
                }];
                for (i, b) in buffers.iter().enumerate() {
                    entries.push(wgpu::BindGroupEntry { binding: i as u32 + 1, resource: b.as_entire_binding() });
                }
                let bg = engine.device().create_bind_group(&wgpu::BindGroupDescriptor {
                    label: Some(spec.name),
                    layout: &pl.layout,
                    entries: &entries,
                });
                if st.groups.len() >= MAX_GROUPS {
                    st.groups.clear();
                }
                st.groups.insert(key, (bg.clone(), serial));
                st.groups_created += 1;
                self.counted.bind_groups += 1;
                bg
            }
        };
        st.dispatches += 1;
        self.counted.dispatches += 1;
        let enc = &mut self.enc;
        let pass = self.pass.get_or_insert_with(|| {
            enc.begin_compute_pass(&wgpu::ComputePassDescriptor { label: Some("ten"), timestamp_writes: None }).forget_lifetime()
        });
        pass.set_pipeline(&pl.pipeline);
        pass.set_bind_group(0, &bg, &[offset]);
        pass.dispatch_workgroups(grid[0], grid[1], grid[2]);
        Ok(())
    }

    /// Dispatches recorded and bind groups created by this submission so far.
    pub fn counters(&self) -> Counters {
        self.counted
    }

    /// Zeroes the first `bytes` of `buffer` (a multiple of 4), in recording order.
    pub fn clear(&mut self, buffer: &wgpu::Buffer, bytes: u64) {
        self.pass = None;
        self.enc.clear_buffer(buffer, 0, Some(bytes.min(buffer.size())));
    }

    /// Copies `bytes` from `src` at `src_offset` to `dst` at `dst_offset` (bytes), in recording
    /// order.
    pub fn copy(&mut self, src: &wgpu::Buffer, src_offset: u64, dst: &wgpu::Buffer, dst_offset: u64, bytes: u64) {
        self.pass = None;
        self.enc.copy_buffer_to_buffer(src, src_offset, dst, dst_offset, bytes);
    }

    /// Ends recording: the command buffer and the still-locked state (its params not yet
    /// uploaded).
    pub(super) fn finish(mut self) -> (wgpu::CommandBuffer, MutexGuard<'e, Submissions>) {
        self.pass = None;
        (self.enc.finish(), self.state)
    }
}
