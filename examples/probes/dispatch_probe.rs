//! dispatch_probe: the host's cost of one dispatch: records N tiny SGD dispatches (64 weights,
//! one workgroup each) into one submission, and reports the recording time and the whole
//! submission's time per dispatch, best of a few runs. The GPU work is negligible, so this is
//! what the engine's bookkeeping (params arena, bind group, compute pass) costs per dispatch.
//! `cargo run --release --example dispatch_probe -- [N]`. A lab tool: not part of `ten`.

use std::time::Instant;

use ten::kernels::sgd::sgd;
use ten::op::SgdStep;
use ten::{AdapterChoice, Engine};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let n: usize = std::env::args().nth(1).map(|s| s.parse()).transpose()?.unwrap_or(2000);
    let e = Engine::new(&AdapterChoice::default(), ten::kernels::all())?;
    let count = 64;
    let (w, g, v) = (e.upload("w", &vec![0.5; count])?, e.upload("g", &vec![0.1; count])?, e.upload("v", &vec![0.0; count])?);
    let (mut rec_best, mut run_best) = (f64::MAX, f64::MAX);
    for _ in 0..7 {
        let t = Instant::now();
        let mut rec_s = 0.0;
        e.run("dispatch probe", |rec| {
            let r = Instant::now();
            for i in 0..n {
                sgd(rec, count, SgdStep { lr: 1e-4 * (1 + i % 3) as f32, momentum: 0.9, wd: 0.0 }, &w, &g, &v)?;
            }
            rec_s = r.elapsed().as_secs_f64();
            Ok(())
        })?;
        run_best = run_best.min(t.elapsed().as_secs_f64());
        rec_best = rec_best.min(rec_s);
    }
    println!("{}", e.describe());
    println!(
        "{n} dispatches: recording {:.2} us/dispatch, whole submission {:.2} us/dispatch (best of 7)",
        rec_best / n as f64 * 1e6,
        run_best / n as f64 * 1e6
    );
    Ok(())
}
