//! The headless wgpu device: any Vulkan/Metal/DX12 adapter, on GPU-less machines Mesa's lavapipe.

use crate::DrError;

/// A wgpu device and queue without a window.
#[derive(Debug)]
pub struct GpuContext {
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub adapter_info: wgpu::AdapterInfo,
}

impl GpuContext {
    /// Opens the preferred adapter (`WGPU_BACKEND` / `WGPU_ADAPTER_NAME` may narrow the choice) with
    /// its full limits. No adapter → [`DrError::NoAdapter`], whose message says how to install lavapipe.
    pub fn new() -> Result<Self, DrError> {
        let instance = wgpu::Instance::new(
            wgpu::InstanceDescriptor {
                backends: wgpu::Backends::VULKAN | wgpu::Backends::METAL | wgpu::Backends::DX12,
                ..wgpu::InstanceDescriptor::new_without_display_handle()
            }
            .with_env(),
        );
        let options = wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            ..Default::default()
        };
        let adapter = pollster::block_on(instance.request_adapter(&options))
            .map_err(|_| DrError::NoAdapter)?;
        let descriptor = wgpu::DeviceDescriptor {
            label: Some("bodykit-dr"),
            required_limits: adapter.limits(),
            ..Default::default()
        };
        let (device, queue) =
            pollster::block_on(adapter.request_device(&descriptor)).map_err(|e| {
                DrError::Gpu(format!(
                    "requesting a device from {:?}: {e}",
                    adapter.get_info().name
                ))
            })?;
        Ok(GpuContext {
            device,
            queue,
            adapter_info: adapter.get_info(),
        })
    }

    /// Runs `work` inside validation and out-of-memory error scopes, so wgpu errors become
    /// [`DrError::Gpu`] instead of panics.
    pub fn checked<T>(
        &self,
        what: &str,
        work: impl FnOnce() -> Result<T, DrError>,
    ) -> Result<T, DrError> {
        let oom = self.device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let validation = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let result = work();
        let errors = [validation.pop(), oom.pop()].map(pollster::block_on);
        match errors.into_iter().flatten().next() {
            Some(e) => Err(DrError::Gpu(format!("{what}: {e}"))),
            None => result,
        }
    }
}
