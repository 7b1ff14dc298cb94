//! Shared by the GPU tests: opens a device or explains why the test does not run.
//!
//! Without an adapter a GPU test prints why and returns; with `TECPIV_REQUIRE_GPU=1` (as in CI,
//! where lavapipe is installed) a missing adapter fails the test instead. Every test that runs
//! prints and checks the adapter it ran on, so that no silent CPU fallback can pass.

#![allow(dead_code)]

use std::sync::{Arc, OnceLock};
use tecpiv::gpu::{AdapterRequest, GpuContext};
use tecpiv::kernels_cpu::Complex32;

/// How far apart two results of a kernel are, element by element.
pub trait Distance {
    fn distance(&self, other: &Self) -> f32;
}

impl Distance for f32 {
    fn distance(&self, other: &f32) -> f32 {
        (self - other).abs()
    }
}

impl Distance for Complex32 {
    fn distance(&self, other: &Complex32) -> f32 {
        (self - other).norm()
    }
}

/// The largest distance between matching elements of `a` and `b`: a GPU result and its twin's.
pub fn max_diff<T: Distance>(a: &[T], b: &[T]) -> f32 {
    a.iter()
        .zip(b)
        .map(|(x, y)| x.distance(y))
        .fold(0.0, f32::max)
}

static CONTEXT: OnceLock<Option<Arc<GpuContext>>> = OnceLock::new();

fn required() -> bool {
    std::env::var("TECPIV_REQUIRE_GPU").is_ok_and(|v| v == "1")
}

/// The device every GPU test of this binary shares, or `None` (with a message) when there is no
/// adapter and none is required.
pub fn context(test: &str) -> Option<Arc<GpuContext>> {
    let ctx = CONTEXT
        .get_or_init(|| match GpuContext::new(&AdapterRequest::any()) {
            Ok(ctx) => Some(Arc::new(ctx)),
            Err(e) if required() => panic!("TECPIV_REQUIRE_GPU=1 but no GPU device: {e}"),
            Err(e) => {
                eprintln!(
                    "no GPU adapter, GPU tests do not run ({e}); set TECPIV_REQUIRE_GPU=1 to \
                     make this a failure"
                );
                None
            }
        })
        .clone();
    match &ctx {
        Some(c) => {
            println!("{test}: running on {}", c.adapter);
            check_adapter(c);
        }
        None => eprintln!("{test}: skipped, no GPU adapter"),
    }
    ctx
}

/// The adapter is a real compute backend (never GL) with a name, and is the one asked for in
/// `TECPIV_EXPECT_ADAPTER` when that is set (CI sets it to `llvmpipe`).
pub fn check_adapter(ctx: &GpuContext) {
    let a = &ctx.adapter;
    assert!(!a.name.is_empty(), "adapter without a name: {a:?}");
    assert!(
        matches!(
            a.backend,
            wgpu::Backend::Vulkan | wgpu::Backend::Metal | wgpu::Backend::Dx12
        ),
        "unexpected backend {a:?}"
    );
    if let Ok(expected) = std::env::var("TECPIV_EXPECT_ADAPTER") {
        assert!(
            a.name.to_lowercase().contains(&expected.to_lowercase()),
            "ran on {a} but TECPIV_EXPECT_ADAPTER={expected}"
        );
    }
    if a.name.contains("llvmpipe") {
        assert_eq!(a.device_type, wgpu::DeviceType::Cpu, "{a}");
    }
}

/// Seeded values in [−0.5, 0.5) (a 64-bit LCG; no dependency on the crate's generators).
pub fn seeded(len: usize, seed: u64) -> Vec<f32> {
    let mut s = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    (0..len)
        .map(|_| {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 40) as f32 / (1u64 << 24) as f32) - 0.5
        })
        .collect()
}
