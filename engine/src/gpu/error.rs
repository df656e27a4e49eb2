//! The GPU layer's error type, and the one place `vk::Result` is mapped to it.

use ash::vk;

#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    #[error(
        "the Vulkan loader could not be loaded ({0}); install libvulkan1 and a driver (Debian: mesa-vulkan-drivers)"
    )]
    Loader(String),
    #[error("no Vulkan 1.3 device with a graphics queue was found (Debian: install mesa-vulkan-drivers for lavapipe)")]
    NoDevice,
    #[error("the validation layer VK_LAYER_KHRONOS_validation was requested but is not installed (Debian: vulkan-validationlayers)")]
    NoValidationLayer,
    #[error("{what}: {result}")]
    Vk { what: &'static str, result: vk::Result },
    #[error("the device has lost its state during {0} (VK_ERROR_DEVICE_LOST)")]
    DeviceLost(&'static str),
    #[error("GPU memory allocation for {name} failed: {message}")]
    Alloc { name: String, message: String },
    #[error("{0}")]
    Limit(String),
    #[error("{0}")]
    Unsupported(String),
}

/// Maps a Vulkan result to the crate's error, naming the call that failed.
pub fn check<T>(what: &'static str, r: Result<T, vk::Result>) -> Result<T, GpuError> {
    r.map_err(|result| match result {
        vk::Result::ERROR_DEVICE_LOST => GpuError::DeviceLost(what),
        result => GpuError::Vk { what, result },
    })
}
