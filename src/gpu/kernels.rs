//! The registry of WGSL kernels and their compute pipelines. Each kernel is one file of
//! `shaders/` with entry point `main`; bind group layouts come from the shader itself.

use super::context::GpuContext;
use crate::error::{Error, Result};

/// One table of the kernels: variant and file stem (in `shaders/` and, for the twin, in
/// `src/kernels_cpu/`), in pipeline order, and the preludes a kernel opts into (files of
/// `shaders/prelude/` compiled before the kernel's own, in order, for what kernels share). The
/// enum, its list, its names and its sources are all made from it.
macro_rules! kernels {
    ($($variant:ident => $stem:literal $(after $($prelude:literal)+)?,)+) => {
        /// Every kernel of `shaders/`, in pipeline order.
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
        pub enum Kernel {
            $($variant,)+
        }

        impl Kernel {
            pub const ALL: &[Kernel] = &[$(Kernel::$variant,)+];

            /// File stem in `shaders/` (and in `src/kernels_cpu/` for the twin).
            pub fn name(self) -> &'static str {
                match self {
                    $(Kernel::$variant => $stem,)+
                }
            }

            /// File stems in `shaders/prelude/` of the preludes compiled before the kernel.
            pub fn preludes(self) -> &'static [&'static str] {
                match self {
                    $(Kernel::$variant => &[$($($prelude),+)?],)+
                }
            }

            /// WGSL source (the preludes, then the kernel's file), compiled into the binary.
            pub fn source(self) -> &'static str {
                match self {
                    $(Kernel::$variant => concat!(
                        $($(include_str!(concat!("../../shaders/prelude/", $prelude, ".wgsl")),)+)?
                        include_str!(concat!("../../shaders/", $stem, ".wgsl"))
                    ),)+
                }
            }
        }
    };
}

kernels! {
    ExtractWindows => "extract_windows" after "invocation" "correlation" "window",
    Fft => "fft" after "invocation" "correlation" "fft",
    CrossSpectrum => "cross_spectrum" after "invocation" "correlation",
    ColumnSpectrum => "column_spectrum" after "invocation" "correlation" "fft",
    PeakFit => "peak_fit" after "invocation" "correlation" "peak",
    CorrelateFused => "correlate_fused" after "invocation" "correlation" "window" "peak",
    EnhanceMinMax => "enhance_minmax" after "invocation" "enhance",
    EnhanceAffine => "enhance_affine" after "invocation" "enhance",
    EnhanceBlur => "enhance_blur" after "invocation" "enhance",
    EnhancePointwise => "enhance_pointwise" after "invocation" "enhance",
    EnhanceMoments => "enhance_moments" after "invocation" "enhance",
    EnhanceHistogram => "enhance_histogram" after "invocation" "enhance",
    EnhanceWiener => "enhance_wiener" after "invocation" "enhance",
    EnhanceClahe => "enhance_clahe" after "invocation" "enhance",
    Deform => "deform" after "invocation",
    BsplinePrefilter => "bspline_prefilter" after "invocation",
    MedianTest => "median_test" after "invocation",
}

/// A compiled kernel.
pub struct Pipeline {
    pub kernel: Kernel,
    pub pipeline: wgpu::ComputePipeline,
    pub layout: wgpu::BindGroupLayout,
}

impl Pipeline {
    /// Compiles `kernel` on the context's device; shader errors become `Error::Gpu`.
    pub fn new(ctx: &GpuContext, kernel: Kernel) -> Result<Self> {
        Pipeline::with_constants(ctx, kernel, &[])
    }

    /// Compiles `kernel` with values for its pipeline-overridable constants.
    pub fn with_constants(
        ctx: &GpuContext,
        kernel: Kernel,
        constants: &[(&str, f64)],
    ) -> Result<Self> {
        let scope = ctx.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let module = ctx
            .device
            .create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some(kernel.name()),
                source: wgpu::ShaderSource::Wgsl(kernel.source().into()),
            });
        let pipeline = ctx
            .device
            .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(kernel.name()),
                layout: None,
                module: &module,
                entry_point: Some("main"),
                compilation_options: wgpu::PipelineCompilationOptions {
                    constants,
                    // Every kernel writes its workgroup memory before reading it.
                    zero_initialize_workgroup_memory: false,
                },
                cache: None,
            });
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Gpu(format!(
                "kernel shaders/{}.wgsl does not compile on {}: {e}",
                kernel.name(),
                ctx.adapter
            )));
        }
        let layout = pipeline.get_bind_group_layout(0);
        Ok(Pipeline {
            kernel,
            pipeline,
            layout,
        })
    }

    /// A bind group with `buffers` at bindings 0, 1, … in order.
    pub fn bind(&self, ctx: &GpuContext, buffers: &[&wgpu::Buffer]) -> wgpu::BindGroup {
        let entries: Vec<wgpu::BindGroupEntry> = buffers
            .iter()
            .enumerate()
            .map(|(i, b)| wgpu::BindGroupEntry {
                binding: i as u32,
                resource: b.as_entire_binding(),
            })
            .collect();
        ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some(self.kernel.name()),
            layout: &self.layout,
            entries: &entries,
        })
    }

    /// As [`Pipeline::bind`], noting each buffer's binding and size in `record`.
    pub fn bind_recorded(
        &self,
        ctx: &GpuContext,
        buffers: &[&wgpu::Buffer],
        record: &mut Vec<crate::plan::traffic::BoundBuffer>,
    ) -> wgpu::BindGroup {
        record.extend(
            buffers
                .iter()
                .enumerate()
                .map(|(i, b)| crate::plan::traffic::BoundBuffer {
                    kernel: self.kernel.name(),
                    binding: i as u32,
                    bytes: b.size(),
                }),
        );
        self.bind(ctx, buffers)
    }

    /// Records one dispatch of `groups` workgroups (split over x and y when needed).
    pub fn dispatch(
        &self,
        pass: &mut wgpu::ComputePass<'_>,
        bind_group: &wgpu::BindGroup,
        groups: usize,
        max_per_dim: u32,
    ) {
        let (x, y) = crate::plan::dispatch_dims(groups, max_per_dim);
        if x == 0 {
            return;
        }
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, bind_group, &[]);
        pass.dispatch_workgroups(x, y, 1);
    }
}

impl Pipeline {
    /// Binds `buffers`, dispatches `groups` workgroups on their own and waits: one kernel in
    /// isolation, for tests against its twin and for benchmarks.
    pub fn run_once(
        &self,
        ctx: &GpuContext,
        buffers: &[&wgpu::Buffer],
        groups: usize,
    ) -> Result<()> {
        let scope = ctx.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let bind = self.bind(ctx, buffers);
        let mut enc = ctx
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some(self.kernel.name()),
            });
        {
            let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some(self.kernel.name()),
                timestamp_writes: None,
            });
            self.dispatch(
                &mut pass,
                &bind,
                groups,
                ctx.limits.max_compute_workgroups_per_dimension,
            );
        }
        ctx.queue.submit([enc.finish()]);
        ctx.wait()?;
        match pollster::block_on(scope.pop()) {
            Some(e) => Err(Error::Gpu(format!(
                "kernel {} on {}: {e}",
                self.kernel.name(),
                ctx.adapter
            ))),
            None => Ok(()),
        }
    }
}

/// All correlation kernels, compiled once per engine.
pub struct Pipelines {
    pub extract_windows: Pipeline,
    pub fft: Pipeline,
    pub column_spectrum: Pipeline,
    pub peak_fit: Pipeline,
}

impl Pipelines {
    pub fn new(ctx: &GpuContext) -> Result<Self> {
        Ok(Pipelines {
            extract_windows: Pipeline::new(ctx, Kernel::ExtractWindows)?,
            fft: Pipeline::new(ctx, Kernel::Fft)?,
            column_spectrum: Pipeline::new(ctx, Kernel::ColumnSpectrum)?,
            peak_fit: Pipeline::new(ctx, Kernel::PeakFit)?,
        })
    }
}
