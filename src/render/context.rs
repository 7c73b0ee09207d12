//! The GPU context: instance, adapter, device and queue, headless or for a window surface,
//! with a clear error where no adapter exists.

use std::fmt;

/// Why the renderer could not start or finish a frame.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// No usable adapter (or no surface or surface format for the window); the text says why.
    #[error(
        "no GPU adapter found ({0}); install a Vulkan driver (Debian: `apt-get install mesa-vulkan-drivers libvulkan1`) or use the headless commands that need no GPU"
    )]
    NoAdapter(String),
    /// The adapter was found but refused to create a device with the requested features and limits.
    #[error("the GPU adapter `{adapter}` refused a device: {source}")]
    Device {
        /// The adapter's name, as wgpu reports it.
        adapter: String,
        /// wgpu's reason for refusing.
        source: wgpu::RequestDeviceError,
    },
    /// Mapping or copying a texture or buffer back to the CPU failed.
    #[error("reading the frame back from the GPU failed: {0}")]
    Readback(String),
    /// A wgpu validation or out-of-memory error, captured by [`RenderContext::checked`].
    #[error("the GPU reported an error: {0}")]
    Gpu(String),
    /// A scene or report that cannot be measured or written; the text is the whole message.
    #[error("{0}")]
    Scene(String),
}

/// Adapter, device and queue. `timestamps` says whether GPU timestamp queries are available
/// (they are requested when the adapter has them).
pub struct RenderContext {
    /// The wgpu instance the adapter (and a window's surface) came from.
    pub instance: wgpu::Instance,
    /// The chosen adapter (high-performance preference).
    pub adapter: wgpu::Adapter,
    /// The device, with the adapter's own storage-buffer, buffer and texture limits.
    pub device: wgpu::Device,
    /// The device's queue.
    pub queue: wgpu::Queue,
    /// Whether `TIMESTAMP_QUERY` is enabled, so GPU pass times can be measured.
    pub timestamps: bool,
}

impl fmt::Debug for RenderContext {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("RenderContext").field("adapter", &self.adapter_summary()).finish()
    }
}

impl RenderContext {
    /// A context without a window (offscreen targets only). Honours `WGPU_BACKEND` and
    /// `WGPU_ADAPTER_NAME`.
    pub fn headless() -> Result<Self, RenderError> {
        let instance = wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
        Self::with_instance(instance, None)
    }

    /// A context whose adapter can present to `surface` (made from the same `instance`).
    pub fn for_surface(instance: wgpu::Instance, surface: &wgpu::Surface<'_>) -> Result<Self, RenderError> {
        Self::with_instance(instance, Some(surface))
    }

    fn with_instance(instance: wgpu::Instance, surface: Option<&wgpu::Surface<'_>>) -> Result<Self, RenderError> {
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            force_fallback_adapter: false,
            compatible_surface: surface,
            apply_limit_buckets: false,
        }))
        .map_err(|e| RenderError::NoAdapter(e.to_string()))?;
        let available = adapter.features();
        let timestamps = available.contains(wgpu::Features::TIMESTAMP_QUERY);
        let mut required_features = wgpu::Features::empty();
        if timestamps {
            required_features |= wgpu::Features::TIMESTAMP_QUERY;
        }
        // The adapter's own limits: large crowds need big storage buffers (lavapipe: 128 MiB).
        let limits = adapter.limits();
        let required_limits = wgpu::Limits {
            max_storage_buffer_binding_size: limits.max_storage_buffer_binding_size,
            max_buffer_size: limits.max_buffer_size,
            max_texture_array_layers: limits.max_texture_array_layers,
            max_texture_dimension_2d: limits.max_texture_dimension_2d,
            max_compute_workgroups_per_dimension: limits.max_compute_workgroups_per_dimension,
            ..wgpu::Limits::default()
        };
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("crowdpatch"),
            required_features,
            required_limits,
            experimental_features: wgpu::ExperimentalFeatures::disabled(),
            memory_hints: wgpu::MemoryHints::Performance,
            trace: wgpu::Trace::Off,
        }))
        .map_err(|source| RenderError::Device { adapter: adapter.get_info().name, source })?;
        Ok(Self { instance, adapter, device, queue, timestamps })
    }

    /// "name (backend, device type)".
    #[must_use]
    pub fn adapter_summary(&self) -> String {
        let i = self.adapter.get_info();
        format!("{} ({:?}, {:?})", i.name, i.backend, i.device_type)
    }

    /// Runs `f` with wgpu's validation and out-of-memory errors captured: they come back as
    /// [`RenderError::Gpu`] instead of wgpu's default panic.
    pub fn checked<T>(&self, f: impl FnOnce() -> Result<T, RenderError>) -> Result<T, RenderError> {
        let oom = self.device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let validation = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let out = f();
        let errors = [pollster::block_on(validation.pop()), pollster::block_on(oom.pop())];
        match errors.into_iter().flatten().next() {
            Some(e) => Err(RenderError::Gpu(e.to_string())),
            None => out,
        }
    }

    /// Blocks until the GPU has finished all submitted work.
    pub fn wait(&self) -> Result<(), RenderError> {
        self.device.poll(wgpu::PollType::wait_indefinitely()).map(|_| ()).map_err(|e| RenderError::Gpu(e.to_string()))
    }
}
