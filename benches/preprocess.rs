//! Each pre-processing step on a 50-Mpixel 16-bit frame (8192×6144) on the CPU.
//! `cargo bench --bench preprocess` (`-- --quick` for a 4-Mpixel frame); prints seconds per
//! frame and Mpixel/s, one run per step after a warm-up of the first.

use std::time::Instant;
use tecpiv::enhance::Step;

#[path = "common/texture.rs"]
mod texture;
use texture::synthetic;
fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let (w, h) = if quick { (2048, 2048) } else { (8192, 6144) };
    let img = synthetic(w, h);
    let mpix = (w * h) as f64 / 1e6;
    println!(
        "{w}×{h} ({mpix:.1} Mpixel) 16-bit frame, {} threads",
        rayon::current_num_threads()
    );
    let steps = [
        "invert",
        "normalize",
        "stretch",
        "cap",
        "localnorm",
        "highpass",
        "background",
        "clahe",
        "wiener",
    ];
    let mut warm = img.clone();
    Step::parse(steps[0]).unwrap().apply(&mut warm);
    for name in steps {
        let step = Step::parse(name).unwrap();
        let mut frame = img.clone();
        let start = Instant::now();
        step.apply(&mut frame);
        let s = start.elapsed().as_secs_f64();
        println!(
            "{:<22} {s:>7.3} s/frame {:>8.1} Mpixel/s",
            step.to_string(),
            mpix / s
        );
    }
}
