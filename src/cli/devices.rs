//! `ten devices`: every adapter wgpu finds, with the limits that matter here.

use std::process::ExitCode;

use ten::Result;

pub fn run() -> Result<ExitCode> {
    let inst = ten::engine::instance();
    let all = ten::engine::list_adapters(&inst);
    if all.is_empty() {
        return Err(ten::Error::NoAdapter { detail: "wgpu enumerated none".into() });
    }
    for (i, a) in all.iter().enumerate() {
        let info = a.get_info();
        let l = a.limits();
        outln!(
            "{i}: {} | {:?} | {:?} | driver {} {} | subgroup {}..{} | max storage binding {} MiB | max workgroup invocations {} | workgroup memory {} KiB",
            info.name,
            info.backend,
            info.device_type,
            info.driver,
            info.driver_info,
            info.subgroup_min_size,
            info.subgroup_max_size,
            l.max_storage_buffer_binding_size >> 20,
            l.max_compute_invocations_per_workgroup,
            l.max_compute_workgroup_storage_size >> 10
        )?;
    }
    Ok(ExitCode::SUCCESS)
}
