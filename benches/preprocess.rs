//! Each pre-processing step on a 50-Mpixel 16-bit frame (8192×6144), on the CPU and, when a
//! GPU adapter opens (lavapipe included), on the GPU enhancer, side by side in one run.
//! `cargo bench --bench preprocess` (`-- --quick` for a 4-Mpixel frame, `-- --size WxH` for
//! another); prints seconds per frame and Mpixel/s, one run per step after a warm-up of the
//! first, and for the CPU also the processor time the step took (user + system, all threads),
//! which a machine loaded by other work inflates much less than the wall time. The GPU time
//! is the whole `GpuEnhancer::apply`: upload, every sweep, download.

use std::time::Instant;
use tecpiv::enhance::{EnhanceSettings, Step};
use tecpiv::image::Image;

#[path = "common/texture.rs"]
mod texture;
use texture::synthetic;

const STEPS: [&str; 9] = [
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

fn size() -> (usize, usize) {
    let args: Vec<String> = std::env::args().collect();
    if let Some(i) = args.iter().position(|a| a == "--size") {
        let (w, h) = args[i + 1].split_once('x').expect("--size WxH");
        return (w.parse().expect("width"), h.parse().expect("height"));
    }
    if args.iter().any(|a| a == "--quick") {
        (2048, 2048)
    } else {
        (8192, 6144)
    }
}

/// Seconds of one run of `f` on each step (after one warm-up run of the first); `f` times
/// itself, so that copying the input frame is left out.
fn timings(img: &Image, mut f: impl FnMut(&Image, Step) -> f64) -> Vec<f64> {
    f(img, Step::parse(STEPS[0]).unwrap());
    STEPS
        .iter()
        .map(|name| f(img, Step::parse(name).unwrap()))
        .collect()
}

fn main() {
    let (w, h) = size();
    let img = synthetic(w, h);
    let mpix = (w * h) as f64 / 1e6;
    println!(
        "{w}×{h} ({mpix:.1} Mpixel) 16-bit frame, {} threads",
        rayon::current_num_threads()
    );
    let mut processor = Vec::new();
    let cpu = timings(&img, |img, step| {
        let mut frame = img.clone();
        let (start, used) = (Instant::now(), processor_seconds());
        step.apply(&mut frame);
        processor.push(processor_seconds() - used);
        start.elapsed().as_secs_f64()
    });
    // The warm-up run of the first step is not reported.
    processor.remove(0);
    let gpu = gpu_timings(&img);
    for (i, name) in STEPS.iter().enumerate() {
        let step = Step::parse(name).unwrap();
        let mut line = format!(
            "{:<22} cpu {:>7.3} s/frame {:>8.1} Mpixel/s {:>7.3} processor-s",
            step.to_string(),
            cpu[i],
            mpix / cpu[i],
            processor[i]
        );
        if let Some((_, g)) = &gpu {
            line += &format!("   gpu {:>7.3} s/frame {:>8.1} Mpixel/s", g[i], mpix / g[i]);
        }
        println!("{line}");
    }
    if let Some((adapter, _)) = gpu {
        println!("gpu: {adapter}");
    }
}

/// Processor time of this process so far (user + system, every thread), seconds.
fn processor_seconds() -> f64 {
    // SAFETY: `getrusage` fills the zeroed struct it is given.
    let usage = unsafe {
        let mut usage: libc::rusage = std::mem::zeroed();
        libc::getrusage(libc::RUSAGE_SELF, &mut usage);
        usage
    };
    let seconds = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    seconds(usage.ru_utime) + seconds(usage.ru_stime)
}

#[cfg(feature = "gpu")]
fn gpu_timings(img: &Image) -> Option<(String, Vec<f64>)> {
    use std::sync::Arc;
    use tecpiv::gpu::{AdapterRequest, GpuContext, GpuEnhancer};
    let ctx = match GpuContext::new(&AdapterRequest::any()) {
        Ok(ctx) => Arc::new(ctx),
        Err(e) => {
            eprintln!("no GPU adapter, CPU only: {e}");
            return None;
        }
    };
    let adapter = ctx.adapter.to_string();
    let enhancer = GpuEnhancer::new(ctx).expect("the enhancement kernels compile");
    let times = timings(img, |img, step| {
        let settings = EnhanceSettings {
            steps: vec![step],
            ..Default::default()
        };
        let start = Instant::now();
        enhancer.apply(img, &settings).expect("GPU enhancement");
        start.elapsed().as_secs_f64()
    });
    Some((adapter, times))
}

#[cfg(not(feature = "gpu"))]
fn gpu_timings(_: &Image) -> Option<(String, Vec<f64>)> {
    None
}
