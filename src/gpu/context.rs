//! Adapter discovery and device creation.
//!
//! wgpu hands a device only the limits that were requested, so the device is opened with the
//! adapter's own values for the few limits the chunk plan depends on; the plan is then computed
//! from the *device's* limits. The GL backend is never used: its compute support is partial and
//! lavapipe exposes a GL adapter next to its Vulkan one.

use crate::error::{Error, Result};
use crate::plan::DeviceLimits;
use std::fmt;

/// Which adapters a request accepts.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct AdapterRequest {
    /// Accept only discrete or integrated GPUs (a software rasteriser is slower than the CPU
    /// engine). Ignored when `name` is given: naming an adapter is an explicit choice.
    pub hardware_only: bool,
    /// Case-insensitive substring of the adapter name.
    pub name: Option<String>,
}

impl AdapterRequest {
    /// Any adapter, best first (discrete, integrated, virtual, software).
    pub fn any() -> Self {
        AdapterRequest::default()
    }

    /// Only a hardware GPU.
    pub fn hardware() -> Self {
        AdapterRequest {
            hardware_only: true,
            name: None,
        }
    }

    /// The adapter whose name contains `name`.
    pub fn named(name: impl Into<String>) -> Self {
        AdapterRequest {
            hardware_only: false,
            name: Some(name.into()),
        }
    }
}

/// What is recorded about the adapter that produced a result.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct AdapterSummary {
    pub name: String,
    pub device_type: wgpu::DeviceType,
    pub backend: wgpu::Backend,
    pub driver: String,
}

impl AdapterSummary {
    fn from_info(info: &wgpu::AdapterInfo) -> Self {
        let driver = match (info.driver.is_empty(), info.driver_info.is_empty()) {
            (false, false) => format!("{} {}", info.driver, info.driver_info),
            (false, true) => info.driver.clone(),
            (true, false) => info.driver_info.clone(),
            (true, true) => String::new(),
        };
        AdapterSummary {
            name: info.name.clone(),
            device_type: info.device_type,
            backend: info.backend,
            driver,
        }
    }

    /// True for discrete and integrated GPUs.
    pub fn is_hardware(&self) -> bool {
        is_hardware(self.device_type)
    }
}

impl fmt::Display for AdapterSummary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} ({}, {}",
            self.name,
            device_type_name(self.device_type),
            self.backend
        )?;
        if !self.driver.is_empty() {
            write!(f, ", {}", self.driver)?;
        }
        write!(f, ")")
    }
}

/// A short lower-case name of a device type, as written into outputs.
pub fn device_type_name(t: wgpu::DeviceType) -> &'static str {
    match t {
        wgpu::DeviceType::DiscreteGpu => "discrete GPU",
        wgpu::DeviceType::IntegratedGpu => "integrated GPU",
        wgpu::DeviceType::VirtualGpu => "virtual GPU",
        wgpu::DeviceType::Cpu => "software/CPU",
        wgpu::DeviceType::Other => "other",
    }
}

fn is_hardware(t: wgpu::DeviceType) -> bool {
    matches!(
        t,
        wgpu::DeviceType::DiscreteGpu | wgpu::DeviceType::IntegratedGpu
    )
}

/// Lower is better when choosing among several matching adapters.
fn preference(t: wgpu::DeviceType) -> u8 {
    match t {
        wgpu::DeviceType::DiscreteGpu => 0,
        wgpu::DeviceType::IntegratedGpu => 1,
        wgpu::DeviceType::VirtualGpu => 2,
        wgpu::DeviceType::Cpu => 3,
        wgpu::DeviceType::Other => 4,
    }
}

/// The backends compute work may run on: Vulkan, Metal, DX12; never GL or the browser.
fn compute_backends() -> wgpu::Backends {
    wgpu::Backends::VULKAN | wgpu::Backends::METAL | wgpu::Backends::DX12
}

fn instance() -> wgpu::Instance {
    let mut desc = wgpu::InstanceDescriptor::new_without_display_handle();
    desc.backends = compute_backends();
    // WGPU_BACKEND etc. may narrow the choice; GL is still filtered out below.
    let mut desc = desc.with_env();
    desc.backends &= compute_backends();
    if desc.backends.is_empty() {
        desc.backends = compute_backends();
    }
    wgpu::Instance::new(desc)
}

fn usable_adapters(instance: &wgpu::Instance) -> Vec<wgpu::Adapter> {
    pollster::block_on(instance.enumerate_adapters(compute_backends()))
        .into_iter()
        .filter(|a| {
            let info = a.get_info();
            info.backend != wgpu::Backend::Gl
                && a.get_downlevel_capabilities()
                    .flags
                    .contains(wgpu::DownlevelFlags::COMPUTE_SHADERS)
        })
        .collect()
}

/// Every adapter compute work could run on, best first.
pub fn list_adapters() -> Vec<AdapterSummary> {
    let mut all: Vec<AdapterSummary> = usable_adapters(&instance())
        .iter()
        .map(|a| AdapterSummary::from_info(&a.get_info()))
        .collect();
    all.sort_by_key(|a| preference(a.device_type));
    all
}

fn device_limits(l: &wgpu::Limits) -> DeviceLimits {
    DeviceLimits {
        max_storage_buffer_binding_size: l.max_storage_buffer_binding_size,
        max_buffer_size: l.max_buffer_size,
        max_compute_workgroup_storage_size: l.max_compute_workgroup_storage_size,
        max_compute_invocations_per_workgroup: l.max_compute_invocations_per_workgroup,
        max_compute_workgroups_per_dimension: l.max_compute_workgroups_per_dimension,
        max_storage_buffers_per_shader_stage: l.max_storage_buffers_per_shader_stage,
    }
}

/// Every kernel uses 256 invocations and at most 8 KiB of workgroup memory (the fused kernel
/// more, where the device has it: `gpu::fused::fits_device`), and binds at most this many
/// storage buffers; an adapter below these values cannot run them.
pub const REQUIRED_INVOCATIONS: u32 = 256;
pub const REQUIRED_WORKGROUP_STORAGE: u32 = 8 * 1024;
pub const REQUIRED_STORAGE_BUFFERS: u32 = 6;

/// An opened device with its queue and what is known about its adapter.
pub struct GpuContext {
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub adapter: AdapterSummary,
    pub limits: DeviceLimits,
}

impl fmt::Debug for GpuContext {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("GpuContext")
            .field("adapter", &self.adapter)
            .field("limits", &self.limits)
            .finish()
    }
}

impl GpuContext {
    /// Opens the best adapter matching `request`, or says why none could be used.
    pub fn new(request: &AdapterRequest) -> Result<Self> {
        let instance = instance();
        let adapters = usable_adapters(&instance);
        let adapter = choose(&adapters, request)?;
        let info = AdapterSummary::from_info(&adapter.get_info());
        let available = adapter.limits();
        let wanted = wgpu::Limits {
            max_storage_buffer_binding_size: available.max_storage_buffer_binding_size,
            max_buffer_size: available.max_buffer_size,
            max_compute_workgroup_storage_size: available.max_compute_workgroup_storage_size,
            max_compute_invocations_per_workgroup: available.max_compute_invocations_per_workgroup,
            max_compute_workgroup_size_x: available.max_compute_workgroup_size_x,
            max_compute_workgroups_per_dimension: available.max_compute_workgroups_per_dimension,
            max_storage_buffers_per_shader_stage: available.max_storage_buffers_per_shader_stage,
            ..wgpu::Limits::default()
        };
        // Never ask for more than the adapter has, in any field.
        let wanted = wanted.or_worse_values_from(&available);
        if wanted.max_compute_invocations_per_workgroup < REQUIRED_INVOCATIONS
            || wanted.max_compute_workgroup_size_x < REQUIRED_INVOCATIONS
            || wanted.max_compute_workgroup_storage_size < REQUIRED_WORKGROUP_STORAGE
            || wanted.max_storage_buffers_per_shader_stage < REQUIRED_STORAGE_BUFFERS
        {
            return Err(Error::Gpu(format!(
                "adapter {info} is too small for the PIV kernels (needs {REQUIRED_INVOCATIONS} \
                 invocations per workgroup, {REQUIRED_WORKGROUP_STORAGE} bytes of workgroup \
                 memory and {REQUIRED_STORAGE_BUFFERS} storage buffers per stage)"
            )));
        }
        let desc = wgpu::DeviceDescriptor {
            label: Some("tecpiv"),
            required_features: wgpu::Features::empty(),
            required_limits: wanted,
            experimental_features: wgpu::ExperimentalFeatures::disabled(),
            memory_hints: wgpu::MemoryHints::Performance,
            trace: wgpu::Trace::Off,
        };
        let (device, queue) = pollster::block_on(adapter.request_device(&desc))
            .map_err(|e| Error::Gpu(format!("cannot open a device on {info}: {e}")))?;
        let limits = device_limits(&device.limits());
        Ok(GpuContext {
            device,
            queue,
            adapter: info,
            limits,
        })
    }

    /// One line for outputs and logs: adapter, type, backend, driver.
    pub fn describe(&self) -> String {
        self.adapter.to_string()
    }

    /// The most bytes a kernel can bind as one buffer, lowered to `cap` where one is forced
    /// (in tests, to make frames split into bands).
    pub fn binding_bytes(&self, cap: Option<u64>) -> u64 {
        let device = self.limits.max_bound_buffer();
        cap.map_or(device, |c| c.min(device))
    }

    /// Blocks until all submitted work has finished.
    pub fn wait(&self) -> Result<()> {
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map(|_| ())
            .map_err(|e| Error::Gpu(format!("waiting for {}: {e}", self.adapter.name)))
    }
}

fn choose<'a>(
    adapters: &'a [wgpu::Adapter],
    request: &AdapterRequest,
) -> Result<&'a wgpu::Adapter> {
    let listing = || {
        if adapters.is_empty() {
            "no Vulkan/Metal/DX12 adapter was found (on Linux install a Vulkan driver, e.g. \
             mesa-vulkan-drivers for the lavapipe software adapter)"
                .to_string()
        } else {
            let names: Vec<String> = adapters
                .iter()
                .map(|a| AdapterSummary::from_info(&a.get_info()).to_string())
                .collect();
            format!("available: {}", names.join("; "))
        }
    };
    let matching = adapters.iter().filter(|a| {
        let info = a.get_info();
        match &request.name {
            Some(name) => info.name.to_lowercase().contains(&name.to_lowercase()),
            None => !request.hardware_only || is_hardware(info.device_type),
        }
    });
    let best = matching.min_by_key(|a| preference(a.get_info().device_type));
    best.ok_or_else(|| {
        let wanted = match &request.name {
            Some(name) => format!("no adapter named like '{name}'"),
            None if request.hardware_only => "no hardware GPU adapter".to_string(),
            None => "no GPU adapter".to_string(),
        };
        Error::Gpu(format!("{wanted}: {}", listing()))
    })
}
