//! The headless wgpu device: any Vulkan/Metal/DX12 adapter, on GPU-less machines Mesa's lavapipe.

use crate::DrError;

/// Quiets the window-system probe of Mesa's Vulkan device-select layer on a headless machine.
///
/// wgpu enables the Wayland surface extension wherever a driver offers it; the layer then asks
/// libwayland for a compositor, which prints "XDG_RUNTIME_DIR is invalid or not set" when there
/// is no session. With no session (`XDG_RUNTIME_DIR` not a directory, no `DISPLAY`) and no device
/// choice asked for (`MESA_VK_DEVICE_SELECT`, `DRI_PRIME`, `NODEVICE_SELECT`), this sets
/// `NODEVICE_SELECT=1`, which skips the layer; wgpu still picks the adapter itself. It changes the
/// environment, so call it first in `main`, before any thread starts.
pub fn quiet_headless_vulkan() {
    let session = std::env::var_os("XDG_RUNTIME_DIR")
        .is_some_and(|dir| std::path::Path::new(&dir).is_dir())
        || std::env::var_os("DISPLAY").is_some();
    let chosen = ["MESA_VK_DEVICE_SELECT", "DRI_PRIME", "NODEVICE_SELECT"]
        .iter()
        .any(|k| std::env::var_os(k).is_some());
    if !session && !chosen {
        std::env::set_var("NODEVICE_SELECT", "1");
    }
}

/// A wgpu device and queue without a window.
#[derive(Debug)]
pub struct GpuContext {
    /// The logical device.
    pub device: wgpu::Device,
    /// Its command queue.
    pub queue: wgpu::Queue,
    /// The adapter it runs on (name, backend, device type).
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
