//! Wall-clock timing for benchmarks and the tuner: the median of repeated runs (robust against
//! the noisy machines this runs on, where a mean is pulled up by one descheduled run).

/// Runs `f` `runs` times (at least once) and returns the median wall time in seconds; the first
/// error ends it.
pub fn median_seconds<E>(runs: usize, mut f: impl FnMut() -> Result<(), E>) -> Result<f64, E> {
    let mut t = Vec::with_capacity(runs.max(1));
    for _ in 0..runs.max(1) {
        let t0 = std::time::Instant::now();
        f()?;
        t.push(t0.elapsed().as_secs_f64());
    }
    t.sort_by(f64::total_cmp);
    Ok(t[t.len() / 2])
}
