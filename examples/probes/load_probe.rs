//! load_probe: times one kind of load (see `load_probe.wgsl`) against plain multiply-adds on the
//! chosen adapter and prints ns per loaded value, to explain where the conv kernels' time goes.
//! `cargo run --release --example load_probe [-- GROUPS]`. A lab tool: not part of `ten`.

use std::time::Instant;

use ten::{AdapterChoice, Engine};

const MODES: [&str; 10] = [
    "computed value (baseline)",
    "SSBO, per-lane address",
    "SSBO, uniform address",
    "texture r32float, per-lane",
    "texture rgba32float, per-lane (4 values)",
    "workgroup memory, per-lane",
    "subgroupShuffle, per-lane index",
    "subgroupBroadcast, constant lane",
    "SSBO, consecutive addresses across lanes",
    "baseline + SSBO store, per-lane address",
];
const ITERS: u32 = 256;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let groups: u32 = std::env::args().nth(1).map(|s| s.parse()).transpose()?.unwrap_or(2048);
    let e = Engine::new(&AdapterChoice::default(), ten::kernels::all())?;
    println!("{}", e.describe());
    let d = e.device();
    let xs = e.upload("xs", &(0..65536).map(|i| i as f32 * 1e-3).collect::<Vec<_>>())?;
    let out = e.storage("out", groups as u64 * 64 * 4)?;
    let (pl, bg) = bindings(&e, &xs, &out);
    let module = d.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("load_probe"),
        source: wgpu::ShaderSource::Wgsl(include_str!("load_probe.wgsl").into()),
    });
    let values = groups as f64 * 64.0 * ITERS as f64 * 8.0;
    println!("{groups} workgroups x 64 invocations x {ITERS} iterations x 8 values; best of 5");
    println!("{:<44} {:>10} {:>14} {:>14}", "feed", "ms", "ns/value", "extra ns/value");
    let mut base = 0.0;
    for (mode, name) in MODES.iter().enumerate() {
        if (6..8).contains(&mode) && !d.features().contains(wgpu::Features::SUBGROUP) {
            println!("{name:<44} (no subgroups on this adapter)");
            continue;
        }
        let constants = [("MODE", mode as f64), ("ITERS", ITERS as f64)];
        let pipe = d.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some(name),
            layout: Some(&pl),
            module: &module,
            entry_point: Some("main"),
            compilation_options: wgpu::PipelineCompilationOptions { constants: &constants, ..Default::default() },
            cache: None,
        });
        let mut best = f64::MAX;
        for _ in 0..6 {
            let mut enc = d.create_command_encoder(&Default::default());
            {
                let mut pass = enc.begin_compute_pass(&Default::default());
                pass.set_pipeline(&pipe);
                pass.set_bind_group(0, &bg, &[]);
                pass.dispatch_workgroups(groups, 1, 1);
            }
            let t = Instant::now();
            e.queue().submit([enc.finish()]);
            e.wait()?;
            best = best.min(t.elapsed().as_secs_f64());
        }
        let ns = best * 1e9 / values;
        if mode == 0 {
            base = ns;
        }
        println!("{name:<44} {:>10.2} {ns:>14.3} {:>14.3}", best * 1e3, ns - base);
    }
    Ok(())
}

/// The probe's pipeline layout and bind group: the values (0), the output (1) and two 256x256
/// textures, r32float (2) and rgba32float (3).
fn bindings(e: &Engine, xs: &wgpu::Buffer, out: &wgpu::Buffer) -> (wgpu::PipelineLayout, wgpu::BindGroup) {
    let d = e.device();
    let tex = |format, bpp: u32| {
        let t = d.create_texture(&wgpu::TextureDescriptor {
            label: Some("probe"),
            size: wgpu::Extent3d { width: 256, height: 256, depth_or_array_layers: 1 },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
            view_formats: &[],
        });
        let data: Vec<f32> = (0..256 * 256 * bpp / 4).map(|i| (i % 977) as f32 * 1e-3).collect();
        e.queue().write_texture(
            t.as_image_copy(),
            bytemuck::cast_slice(&data),
            wgpu::TexelCopyBufferLayout { offset: 0, bytes_per_row: Some(256 * bpp), rows_per_image: None },
            t.size(),
        );
        t.create_view(&Default::default())
    };
    let (t1, t4) = (tex(wgpu::TextureFormat::R32Float, 4), tex(wgpu::TextureFormat::Rgba32Float, 16));
    let storage = |binding, read_only| wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Storage { read_only },
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    };
    let texture = |binding| wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Texture {
            sample_type: wgpu::TextureSampleType::Float { filterable: false },
            view_dimension: wgpu::TextureViewDimension::D2,
            multisampled: false,
        },
        count: None,
    };
    let layout = d.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("probe"),
        entries: &[storage(0, true), storage(1, false), texture(2), texture(3)],
    });
    let bg = d.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("probe"),
        layout: &layout,
        entries: &[
            wgpu::BindGroupEntry { binding: 0, resource: xs.as_entire_binding() },
            wgpu::BindGroupEntry { binding: 1, resource: out.as_entire_binding() },
            wgpu::BindGroupEntry { binding: 2, resource: wgpu::BindingResource::TextureView(&t1) },
            wgpu::BindGroupEntry { binding: 3, resource: wgpu::BindingResource::TextureView(&t4) },
        ],
    });
    let pl = d.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some("probe"),
        bind_group_layouts: &[Some(&layout)],
        immediate_size: 0,
    });
    (pl, bg)
}
