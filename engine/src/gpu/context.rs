//! Instance, device, queue, allocator and the validation messenger.

use std::ffi::{c_void, CStr, CString};
use std::mem::ManuallyDrop;
use std::sync::atomic::{AtomicI64, Ordering};
use std::sync::{Arc, Mutex};

use ash::{ext, vk};
use gpu_allocator::vulkan::{Allocator, AllocatorCreateDesc};

use super::error::{check, GpuError};

/// How to create a context.
#[derive(Clone, Debug, Default)]
pub struct ContextOptions {
    /// Enable VK_LAYER_KHRONOS_validation with synchronization validation.
    pub validation: bool,
    /// Pick the first device whose name contains this (case-insensitive).
    pub device_filter: Option<String>,
    /// Instance extensions a window surface needs (from `present::surface_extensions`).
    pub surface_extensions: Vec<&'static CStr>,
    /// Enable VK_KHR_swapchain on the device (and require it).
    pub swapchain: bool,
    /// Enable VK_KHR_display on the instance where the loader offers it, so
    /// a kiosk can ask whether the device drives a display directly.
    pub display: bool,
}

impl ContextOptions {
    /// Validation when `LOUPE_VALIDATION=1`; device from `LOUPE_DEVICE`.
    pub fn from_env() -> Self {
        ContextOptions {
            validation: std::env::var("LOUPE_VALIDATION").map(|v| v == "1").unwrap_or(false),
            device_filter: std::env::var("LOUPE_DEVICE").ok().filter(|s| !s.is_empty()),
            ..ContextOptions::default()
        }
    }
}

/// Driver facts, filled once at device creation. Code that depends on what
/// a driver can or cannot do reads it here instead of testing driver names.
#[derive(Clone, Debug)]
pub struct Capabilities {
    pub device_name: String,
    pub driver_name: String,
    pub driver_info: String,
    pub driver_version: u32,
    pub api_version: (u32, u32, u32),
    pub vendor_id: u32,
    pub device_id: u32,
    /// A CPU implementation (lavapipe).
    pub is_cpu: bool,
    pub max_image_dimension_3d: u32,
    pub max_image_dimension_2d: u32,
    pub max_image_array_layers: u32,
    pub max_memory_allocation_size: u64,
    /// Size of the largest device-local heap (lavapipe: one 2 GiB heap).
    pub device_local_heap_bytes: u64,
    pub timestamp_period_ns: f64,
    pub timestamps: bool,
    /// Non-uniform indexing of sampler arrays (lavapipe: no).
    pub descriptor_indexing: bool,
    /// The loader offers the VK_KHR_display instance extension (it does with
    /// lavapipe installed, but lavapipe itself drives no display: whether a
    /// device has displays is for the kiosk to ask when it enables it).
    pub display_extension: bool,
    /// VK_KHR_display was enabled on this instance (`ContextOptions::display`).
    pub display_enabled: bool,
    pub linear_filter_r16_unorm: bool,
    pub linear_filter_r32_sfloat: bool,
    pub blend_rgba32_sfloat: bool,
    /// The first stencil format that can be an attachment: S8_UINT, else
    /// one of the two combined formats (Vulkan requires one of those).
    pub stencil_format: Option<vk::Format>,
}

type Messages = Arc<Mutex<Vec<String>>>;

pub struct Context {
    entry: ash::Entry,
    pub instance: ash::Instance,
    debug_instance: Option<ext::debug_utils::Instance>,
    messenger: vk::DebugUtilsMessengerEXT,
    messenger_data: *const Mutex<Vec<String>>,
    debug_device: Option<ext::debug_utils::Device>,
    pub physical: vk::PhysicalDevice,
    pub device: ash::Device,
    pub queue: vk::Queue,
    pub queue_family: u32,
    command_pool: vk::CommandPool,
    allocator: ManuallyDrop<Mutex<Allocator>>,
    pub caps: Capabilities,
    messages: Messages,
    live: AtomicI64,
}

unsafe extern "system" fn on_message(
    severity: vk::DebugUtilsMessageSeverityFlagsEXT,
    kind: vk::DebugUtilsMessageTypeFlagsEXT,
    data: *const vk::DebugUtilsMessengerCallbackDataEXT<'_>,
    user: *mut c_void,
) -> vk::Bool32 {
    // Loader chatter (GENERAL) is not a validation finding.
    if kind == vk::DebugUtilsMessageTypeFlagsEXT::GENERAL {
        return vk::FALSE;
    }
    let text = if data.is_null() || (*data).p_message.is_null() {
        String::from("(no message)")
    } else {
        CStr::from_ptr((*data).p_message).to_string_lossy().into_owned()
    };
    let store = &*(user as *const Mutex<Vec<String>>);
    if let Ok(mut v) = store.lock() {
        v.push(format!("{severity:?} {kind:?}: {text}"));
    }
    vk::FALSE
}

fn cstr(bytes: &[std::ffi::c_char]) -> String {
    let b: Vec<u8> = bytes.iter().take_while(|&&c| c != 0).map(|&c| c as u8).collect();
    String::from_utf8_lossy(&b).into_owned()
}

impl Context {
    pub fn new(opts: &ContextOptions) -> Result<Self, GpuError> {
        // SAFETY: loading the system Vulkan loader; failure is reported.
        let entry = unsafe { ash::Entry::load() }.map_err(|e| GpuError::Loader(e.to_string()))?;
        let validation_name = c"VK_LAYER_KHRONOS_validation";
        let layers_avail = unsafe { entry.enumerate_instance_layer_properties() }.unwrap_or_default();
        let has_validation =
            layers_avail.iter().any(|l| l.layer_name_as_c_str().map(|n| n == validation_name).unwrap_or(false));
        if opts.validation && !has_validation {
            return Err(GpuError::NoValidationLayer);
        }
        let ext_avail = unsafe { entry.enumerate_instance_extension_properties(None) }.unwrap_or_default();
        let has_ext =
            |name: &CStr| ext_avail.iter().any(|e| e.extension_name_as_c_str().map(|n| n == name).unwrap_or(false));
        let debug_utils = has_ext(ext::debug_utils::NAME);
        let display_extension = has_ext(ash::khr::display::NAME);

        let app = vk::ApplicationInfo::default()
            .application_name(c"loupe")
            .engine_name(c"loupe-engine")
            .api_version(vk::API_VERSION_1_3);
        let mut layer_ptrs = Vec::new();
        if opts.validation {
            layer_ptrs.push(validation_name.as_ptr());
        }
        let mut ext_ptrs = Vec::new();
        if debug_utils {
            ext_ptrs.push(ext::debug_utils::NAME.as_ptr());
        }
        for e in &opts.surface_extensions {
            if !has_ext(e) {
                return Err(GpuError::Unsupported(format!(
                    "the Vulkan loader lacks the instance extension {} a window surface needs",
                    e.to_string_lossy()
                )));
            }
            ext_ptrs.push(e.as_ptr());
        }
        let display_enabled = opts.display && display_extension;
        if display_enabled {
            ext_ptrs.push(ash::khr::display::NAME.as_ptr());
        }
        let enables = [vk::ValidationFeatureEnableEXT::SYNCHRONIZATION_VALIDATION];
        let mut features = vk::ValidationFeaturesEXT::default().enabled_validation_features(&enables);
        let messages: Messages = Arc::new(Mutex::new(Vec::new()));
        let messenger_data = Arc::into_raw(messages.clone());
        let severity = vk::DebugUtilsMessageSeverityFlagsEXT::WARNING | vk::DebugUtilsMessageSeverityFlagsEXT::ERROR;
        let kinds = vk::DebugUtilsMessageTypeFlagsEXT::GENERAL
            | vk::DebugUtilsMessageTypeFlagsEXT::VALIDATION
            | vk::DebugUtilsMessageTypeFlagsEXT::PERFORMANCE;
        let mut messenger_info = vk::DebugUtilsMessengerCreateInfoEXT::default()
            .message_severity(severity)
            .message_type(kinds)
            .pfn_user_callback(Some(on_message))
            .user_data(messenger_data as *mut c_void);
        let mut info = vk::InstanceCreateInfo::default()
            .application_info(&app)
            .enabled_layer_names(&layer_ptrs)
            .enabled_extension_names(&ext_ptrs);
        if opts.validation {
            info = info.push_next(&mut features);
        }
        if debug_utils {
            // Chained so that instance creation and destruction are covered too.
            info = info.push_next(&mut messenger_info);
        }
        let instance = match check("vkCreateInstance", unsafe { entry.create_instance(&info, None) }) {
            Ok(i) => i,
            Err(e) => {
                // SAFETY: the pointer came from Arc::into_raw above and was not handed to Vulkan.
                unsafe { drop(Arc::from_raw(messenger_data)) };
                return Err(e);
            }
        };
        let (debug_instance, messenger) = if debug_utils {
            let d = ext::debug_utils::Instance::new(&entry, &instance);
            // A fresh create info: the chained one now points at other structs.
            let info = vk::DebugUtilsMessengerCreateInfoEXT::default()
                .message_severity(severity)
                .message_type(kinds)
                .pfn_user_callback(Some(on_message))
                .user_data(messenger_data as *mut c_void);
            let m = unsafe { d.create_debug_utils_messenger(&info, None) }.unwrap_or_default();
            (Some(d), m)
        } else {
            (None, vk::DebugUtilsMessengerEXT::null())
        };

        // From here on, a failure must still tear down the instance.
        let teardown = |instance: &ash::Instance| unsafe {
            if let Some(d) = &debug_instance {
                d.destroy_debug_utils_messenger(messenger, None);
            }
            instance.destroy_instance(None);
            drop(Arc::from_raw(messenger_data));
        };
        let picked = match Self::pick_device(&instance, opts) {
            Ok(p) => p,
            Err(e) => {
                teardown(&instance);
                return Err(e);
            }
        };
        let (physical, queue_family) = picked;
        let device = match Self::create_device(&instance, physical, queue_family, opts.swapchain) {
            Ok(d) => d,
            Err(e) => {
                teardown(&instance);
                return Err(e);
            }
        };
        let mut caps = Self::capabilities(&instance, physical, display_extension);
        caps.display_enabled = display_enabled;
        let queue = unsafe { device.get_device_queue(queue_family, 0) };
        let pool_info = vk::CommandPoolCreateInfo::default()
            .queue_family_index(queue_family)
            .flags(vk::CommandPoolCreateFlags::RESET_COMMAND_BUFFER);
        let command_pool = check("vkCreateCommandPool", unsafe { device.create_command_pool(&pool_info, None) })?;
        let allocator = Allocator::new(&AllocatorCreateDesc {
            instance: instance.clone(),
            device: device.clone(),
            physical_device: physical,
            debug_settings: Default::default(),
            buffer_device_address: false,
            allocation_sizes: Default::default(),
        })
        .map_err(|e| GpuError::Alloc { name: "allocator".into(), message: e.to_string() })?;
        let debug_device = debug_instance.as_ref().map(|_| ext::debug_utils::Device::new(&instance, &device));
        let ctx = Context {
            entry,
            instance,
            debug_instance,
            messenger,
            messenger_data,
            debug_device,
            physical,
            device,
            queue,
            queue_family,
            command_pool,
            allocator: ManuallyDrop::new(Mutex::new(allocator)),
            caps,
            messages,
            live: AtomicI64::new(0),
        };
        ctx.name(ctx.queue, "queue.graphics");
        ctx.name(ctx.command_pool, "commands.pool");
        Ok(ctx)
    }

    fn pick_device(instance: &ash::Instance, opts: &ContextOptions) -> Result<(vk::PhysicalDevice, u32), GpuError> {
        let devices = check("vkEnumeratePhysicalDevices", unsafe { instance.enumerate_physical_devices() })?;
        let mut best: Option<(u32, vk::PhysicalDevice, u32)> = None;
        for pd in devices {
            let props = unsafe { instance.get_physical_device_properties(pd) };
            if props.api_version < vk::API_VERSION_1_3 {
                continue;
            }
            let name = cstr(&props.device_name).to_lowercase();
            if let Some(f) = &opts.device_filter {
                if !name.contains(&f.to_lowercase()) {
                    continue;
                }
            }
            let families = unsafe { instance.get_physical_device_queue_family_properties(pd) };
            let Some(qf) = families.iter().position(|f| f.queue_flags.contains(vk::QueueFlags::GRAPHICS)) else {
                continue;
            };
            let rank = match props.device_type {
                vk::PhysicalDeviceType::DISCRETE_GPU => 3,
                vk::PhysicalDeviceType::INTEGRATED_GPU => 2,
                vk::PhysicalDeviceType::CPU => 1,
                _ => 0,
            };
            if best.map(|b| rank > b.0).unwrap_or(true) {
                best = Some((rank, pd, qf as u32));
            }
        }
        best.map(|(_, pd, qf)| (pd, qf)).ok_or(GpuError::NoDevice)
    }

    fn create_device(
        instance: &ash::Instance,
        pd: vk::PhysicalDevice,
        qf: u32,
        swapchain: bool,
    ) -> Result<ash::Device, GpuError> {
        let mut f13 = vk::PhysicalDeviceVulkan13Features::default();
        let mut f2 = vk::PhysicalDeviceFeatures2::default().push_next(&mut f13);
        unsafe { instance.get_physical_device_features2(pd, &mut f2) };
        if f13.dynamic_rendering == 0 || f13.synchronization2 == 0 || f13.maintenance4 == 0 {
            return Err(GpuError::Unsupported(
                "the device lacks dynamic rendering, synchronization2 or maintenance4 (Vulkan 1.3 features)".into(),
            ));
        }
        let mut want13 = vk::PhysicalDeviceVulkan13Features::default()
            .dynamic_rendering(true)
            .synchronization2(true)
            .maintenance4(true);
        let prio = [1.0f32];
        let queues = [vk::DeviceQueueCreateInfo::default().queue_family_index(qf).queue_priorities(&prio)];
        let mut exts = Vec::new();
        if swapchain {
            let avail = unsafe { instance.enumerate_device_extension_properties(pd) }.unwrap_or_default();
            let name = ash::khr::swapchain::NAME;
            if !avail.iter().any(|e| e.extension_name_as_c_str().map(|n| n == name).unwrap_or(false)) {
                return Err(GpuError::Unsupported("the device lacks VK_KHR_swapchain: it cannot present".into()));
            }
            exts.push(name.as_ptr());
        }
        let info = vk::DeviceCreateInfo::default()
            .queue_create_infos(&queues)
            .enabled_extension_names(&exts)
            .push_next(&mut want13);
        check("vkCreateDevice", unsafe { instance.create_device(pd, &info, None) })
    }

    fn capabilities(instance: &ash::Instance, pd: vk::PhysicalDevice, display_extension: bool) -> Capabilities {
        let mut driver = vk::PhysicalDeviceDriverProperties::default();
        let mut props2 = vk::PhysicalDeviceProperties2::default().push_next(&mut driver);
        unsafe { instance.get_physical_device_properties2(pd, &mut props2) };
        let props = props2.properties;
        let mut f12 = vk::PhysicalDeviceVulkan12Features::default();
        let mut f2 = vk::PhysicalDeviceFeatures2::default().push_next(&mut f12);
        unsafe { instance.get_physical_device_features2(pd, &mut f2) };
        let mem = unsafe { instance.get_physical_device_memory_properties(pd) };
        let heap = mem
            .memory_heaps_as_slice()
            .iter()
            .filter(|h| h.flags.contains(vk::MemoryHeapFlags::DEVICE_LOCAL))
            .map(|h| h.size)
            .max()
            .unwrap_or(0);
        let mut m3 = vk::PhysicalDeviceMaintenance3Properties::default();
        let mut p2 = vk::PhysicalDeviceProperties2::default().push_next(&mut m3);
        unsafe { instance.get_physical_device_properties2(pd, &mut p2) };
        let fmt =
            |f: vk::Format| unsafe { instance.get_physical_device_format_properties(pd, f) }.optimal_tiling_features;
        let families = unsafe { instance.get_physical_device_queue_family_properties(pd) };
        let v = props.api_version;
        Capabilities {
            device_name: cstr(&props.device_name),
            driver_name: cstr(&driver.driver_name),
            driver_info: cstr(&driver.driver_info),
            driver_version: props.driver_version,
            api_version: (vk::api_version_major(v), vk::api_version_minor(v), vk::api_version_patch(v)),
            vendor_id: props.vendor_id,
            device_id: props.device_id,
            is_cpu: props.device_type == vk::PhysicalDeviceType::CPU,
            max_image_dimension_3d: props.limits.max_image_dimension3_d,
            max_image_dimension_2d: props.limits.max_image_dimension2_d,
            max_image_array_layers: props.limits.max_image_array_layers,
            max_memory_allocation_size: m3.max_memory_allocation_size,
            device_local_heap_bytes: heap,
            timestamp_period_ns: props.limits.timestamp_period as f64,
            timestamps: families.iter().any(|f| f.timestamp_valid_bits > 0) && props.limits.timestamp_period > 0.0,
            descriptor_indexing: f12.shader_sampled_image_array_non_uniform_indexing != 0,
            display_extension,
            display_enabled: false,
            linear_filter_r16_unorm: fmt(vk::Format::R16_UNORM)
                .contains(vk::FormatFeatureFlags::SAMPLED_IMAGE_FILTER_LINEAR),
            linear_filter_r32_sfloat: fmt(vk::Format::R32_SFLOAT)
                .contains(vk::FormatFeatureFlags::SAMPLED_IMAGE_FILTER_LINEAR),
            blend_rgba32_sfloat: fmt(vk::Format::R32G32B32A32_SFLOAT)
                .contains(vk::FormatFeatureFlags::COLOR_ATTACHMENT_BLEND),
            stencil_format: [vk::Format::S8_UINT, vk::Format::D24_UNORM_S8_UINT, vk::Format::D32_SFLOAT_S8_UINT]
                .into_iter()
                .find(|&f| fmt(f).contains(vk::FormatFeatureFlags::DEPTH_STENCIL_ATTACHMENT)),
        }
    }

    /// The loader's entry points (surface creation needs them).
    pub fn entry(&self) -> &ash::Entry {
        &self.entry
    }

    /// Gives a Vulkan object a debug name, so validation messages name it.
    pub fn name<H: vk::Handle>(&self, handle: H, name: &str) {
        if let Some(d) = &self.debug_device {
            let n = CString::new(name.replace('\0', " ")).unwrap_or_default();
            let info = vk::DebugUtilsObjectNameInfoEXT::default().object_handle(handle).object_name(&n);
            // A failure to name is not worth failing the caller for.
            let _ = unsafe { d.set_debug_utils_object_name(&info) };
        }
    }

    /// Validation messages collected so far (warnings and errors).
    pub fn messages(&self) -> Vec<String> {
        self.messages.lock().map(|m| m.clone()).unwrap_or_default()
    }

    /// The shared message store; it outlives the context, so a test can read
    /// what the layer reported at shutdown (leaked objects).
    pub fn message_store(&self) -> Arc<Mutex<Vec<String>>> {
        self.messages.clone()
    }

    pub(crate) fn allocator(&self) -> std::sync::MutexGuard<'_, Allocator> {
        // A poisoned lock means a panic elsewhere; the allocator itself is intact.
        self.allocator.lock().unwrap_or_else(|e| e.into_inner())
    }

    pub(crate) fn track(&self, delta: i64) {
        self.live.fetch_add(delta, Ordering::Relaxed);
    }

    /// Buffers and images created through this context and not yet destroyed.
    pub fn live_resources(&self) -> i64 {
        self.live.load(Ordering::Relaxed)
    }

    /// Records commands into a fresh command buffer, submits it, and waits.
    pub fn submit_and_wait<R>(&self, name: &str, record: impl FnOnce(vk::CommandBuffer) -> R) -> Result<R, GpuError> {
        let d = &self.device;
        let alloc = vk::CommandBufferAllocateInfo::default()
            .command_pool(self.command_pool)
            .level(vk::CommandBufferLevel::PRIMARY)
            .command_buffer_count(1);
        let cmd = check("vkAllocateCommandBuffers", unsafe { d.allocate_command_buffers(&alloc) })?[0];
        self.name(cmd, name);
        let fence = match check("vkCreateFence", unsafe { d.create_fence(&vk::FenceCreateInfo::default(), None) }) {
            Ok(f) => f,
            Err(e) => {
                unsafe { d.free_command_buffers(self.command_pool, &[cmd]) };
                return Err(e);
            }
        };
        self.name(fence, name);
        let run = || -> Result<R, GpuError> {
            let begin = vk::CommandBufferBeginInfo::default().flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT);
            check("vkBeginCommandBuffer", unsafe { d.begin_command_buffer(cmd, &begin) })?;
            let out = record(cmd);
            check("vkEndCommandBuffer", unsafe { d.end_command_buffer(cmd) })?;
            let cmds = [vk::CommandBufferSubmitInfo::default().command_buffer(cmd)];
            let submit = [vk::SubmitInfo2::default().command_buffer_infos(&cmds)];
            check("vkQueueSubmit2", unsafe { d.queue_submit2(self.queue, &submit, fence) })?;
            check("vkWaitForFences", unsafe { d.wait_for_fences(&[fence], true, u64::MAX) })?;
            Ok(out)
        };
        let out = run();
        unsafe {
            d.destroy_fence(fence, None);
            d.free_command_buffers(self.command_pool, &[cmd]);
        }
        out
    }
}

impl Drop for Context {
    fn drop(&mut self) {
        let live = self.live_resources();
        if live != 0 {
            if let Ok(mut m) = self.messages.lock() {
                m.push(format!("loupe: {live} buffers/images were not destroyed before shutdown"));
            }
        }
        unsafe {
            let _ = self.device.device_wait_idle();
            self.device.destroy_command_pool(self.command_pool, None);
            ManuallyDrop::drop(&mut self.allocator);
            self.device.destroy_device(None);
            if let Some(d) = &self.debug_instance {
                d.destroy_debug_utils_messenger(self.messenger, None);
            }
            self.instance.destroy_instance(None);
            // SAFETY: Vulkan no longer calls back once the instance is gone.
            drop(Arc::from_raw(self.messenger_data));
        }
    }
}
