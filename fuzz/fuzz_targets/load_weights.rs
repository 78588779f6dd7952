//! Fuzzes the weights loader (`--weights`, `--init`, `--resume` checkpoints): whatever the
//! bytes, it returns a model that passed every check or an error, never a panic; an accepted
//! model survives a save/load round trip unchanged.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;
use ten::model::Weights;

fuzz_target!(|data: &[u8]| {
    if let Ok((w, extra)) = Weights::from_bytes(data, Path::new("fuzz.safetensors")) {
        assert_eq!(w.params.len(), ten::model::param_count());
        assert!(w.params.iter().all(|v| v.is_finite()));
        let bytes = w.to_bytes(&extra).expect("re-serialising an accepted model");
        let (w2, extra2) = Weights::from_bytes(&bytes, Path::new("again")).expect("reloading");
        assert_eq!(w.params, w2.params);
        assert_eq!(w.scale, w2.scale);
        assert_eq!(extra.len(), extra2.len());
    }
});
