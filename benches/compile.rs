//! Front-end benchmark: parse + check + lower of the example scenes.
//! Run with `cargo bench --bench compile`. Target: harbor.shoal well under 50 ms.

use std::path::Path;
use std::time::Instant;

fn main() {
    for file in [
        "lang_examples/harbor.shoal",
        "lang_examples/aerial_hyperspectral.shoal",
        "lang_examples/validation/slab.shoal",
    ] {
        let text = std::fs::read_to_string(file).expect("example");
        let dir = Path::new(file).parent().map(Path::to_path_buf);
        // Warm up, then take the median of repeated compiles.
        for _ in 0..3 {
            let _ = shoal::compile_source(file, &text, dir.clone(), &shoal::FsResolver, &[]);
        }
        let mut times: Vec<f64> = (0..30)
            .map(|_| {
                let t = Instant::now();
                let c = shoal::compile_source(file, &text, dir.clone(), &shoal::FsResolver, &[]);
                assert!(!c.has_errors());
                t.elapsed().as_secs_f64() * 1e3
            })
            .collect();
        times.sort_by(f64::total_cmp);
        println!(
            "{file:45} median {:7.2} ms   min {:7.2} ms   max {:7.2} ms",
            times[15], times[0], times[29]
        );
    }
}
