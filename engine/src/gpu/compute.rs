//! A compute pass's fixed objects: its one descriptor set (layout, pool and
//! set), the pipeline layout with an optional push block, a nearest,
//! clamp-to-edge sampler for its sampled images, and the shader module,
//! from which [`ComputeKit::pipeline`] builds variants by specialization
//! constants. Everything is named after the pass for the validation layer;
//! a kit that fails part-way frees what it built.

use ash::vk;

use super::context::Context;
use super::error::{check, GpuError};
use super::owned::{Destroy, Guard};
use super::pipeline::shader_module;

pub struct ComputeKit {
    pub set_layout: vk::DescriptorSetLayout,
    pub layout: vk::PipelineLayout,
    pub pool: vk::DescriptorPool,
    /// Binding `i` has the type `bindings[i]` given to [`ComputeKit::new`].
    pub set: vk::DescriptorSet,
    pub sampler: vk::Sampler,
    pub module: vk::ShaderModule,
}

impl Destroy for ComputeKit {
    fn destroy(self, ctx: &Context) {
        let d = &ctx.device;
        // Destroying a null handle does nothing: a part-built kit frees what exists.
        unsafe {
            d.destroy_shader_module(self.module, None);
            d.destroy_sampler(self.sampler, None);
            d.destroy_descriptor_pool(self.pool, None);
            d.destroy_pipeline_layout(self.layout, None);
            d.destroy_descriptor_set_layout(self.set_layout, None);
        }
    }
}

impl ComputeKit {
    /// The objects of the pass `name` (e.g. "brush": "brush.set_layout",
    /// "brush.layout", ...), its bindings numbered from 0 in order, a push
    /// block of `push_bytes` (none when 0), and the shader `spirv`, named
    /// `shader`.
    pub fn new(
        ctx: &Context,
        name: &str,
        bindings: &[vk::DescriptorType],
        push_bytes: u32,
        shader: &str,
        spirv: &[u8],
    ) -> Result<Self, GpuError> {
        let mut k = Guard::new(
            ctx,
            ComputeKit {
                set_layout: vk::DescriptorSetLayout::null(),
                layout: vk::PipelineLayout::null(),
                pool: vk::DescriptorPool::null(),
                set: vk::DescriptorSet::null(),
                sampler: vk::Sampler::null(),
                module: vk::ShaderModule::null(),
            },
        );
        let d = &ctx.device;
        let layout_bindings: Vec<vk::DescriptorSetLayoutBinding> = bindings
            .iter()
            .enumerate()
            .map(|(i, &t)| {
                vk::DescriptorSetLayoutBinding::default()
                    .binding(i as u32)
                    .descriptor_type(t)
                    .descriptor_count(1)
                    .stage_flags(vk::ShaderStageFlags::COMPUTE)
            })
            .collect();
        k.set_layout = check("vkCreateDescriptorSetLayout", unsafe {
            d.create_descriptor_set_layout(
                &vk::DescriptorSetLayoutCreateInfo::default().bindings(&layout_bindings),
                None,
            )
        })?;
        ctx.name(k.set_layout, &format!("{name}.set_layout"));
        let layouts = [k.set_layout];
        let push = [vk::PushConstantRange::default().stage_flags(vk::ShaderStageFlags::COMPUTE).size(push_bytes)];
        let pushes: &[vk::PushConstantRange] = if push_bytes > 0 { &push } else { &[] };
        k.layout = check("vkCreatePipelineLayout", unsafe {
            d.create_pipeline_layout(
                &vk::PipelineLayoutCreateInfo::default().set_layouts(&layouts).push_constant_ranges(pushes),
                None,
            )
        })?;
        ctx.name(k.layout, &format!("{name}.layout"));
        let mut sizes: Vec<vk::DescriptorPoolSize> = Vec::new();
        for &t in bindings {
            match sizes.iter_mut().find(|s| s.ty == t) {
                Some(s) => s.descriptor_count += 1,
                None => sizes.push(vk::DescriptorPoolSize { ty: t, descriptor_count: 1 }),
            }
        }
        k.pool = check("vkCreateDescriptorPool", unsafe {
            d.create_descriptor_pool(&vk::DescriptorPoolCreateInfo::default().max_sets(1).pool_sizes(&sizes), None)
        })?;
        ctx.name(k.pool, &format!("{name}.descriptors"));
        k.set = check("vkAllocateDescriptorSets", unsafe {
            d.allocate_descriptor_sets(
                &vk::DescriptorSetAllocateInfo::default().descriptor_pool(k.pool).set_layouts(&layouts),
            )
        })?[0];
        ctx.name(k.set, &format!("{name}.set"));
        let sinfo = vk::SamplerCreateInfo::default()
            .mag_filter(vk::Filter::NEAREST)
            .min_filter(vk::Filter::NEAREST)
            .address_mode_u(vk::SamplerAddressMode::CLAMP_TO_EDGE)
            .address_mode_v(vk::SamplerAddressMode::CLAMP_TO_EDGE)
            .address_mode_w(vk::SamplerAddressMode::CLAMP_TO_EDGE);
        k.sampler = check("vkCreateSampler", unsafe { d.create_sampler(&sinfo, None) })?;
        ctx.name(k.sampler, &format!("{name}.sampler"));
        k.module = shader_module(ctx, shader, spirv)?;
        Ok(k.done())
    }

    /// A pipeline of the shader with `constants[i]` as specialization
    /// constant `i`, named `name`; the caller owns it.
    pub fn pipeline(&self, ctx: &Context, constants: &[u32], name: &str) -> Result<vk::Pipeline, GpuError> {
        let bytes: Vec<u8> = constants.iter().flat_map(|w| w.to_ne_bytes()).collect();
        let entries: Vec<vk::SpecializationMapEntry> = (0..constants.len() as u32)
            .map(|i| vk::SpecializationMapEntry::default().constant_id(i).offset(4 * i).size(4))
            .collect();
        let spec = vk::SpecializationInfo::default().map_entries(&entries).data(&bytes);
        let stage = vk::PipelineShaderStageCreateInfo::default()
            .stage(vk::ShaderStageFlags::COMPUTE)
            .module(self.module)
            .name(c"main")
            .specialization_info(&spec);
        let info = [vk::ComputePipelineCreateInfo::default().stage(stage).layout(self.layout)];
        let p = match unsafe { ctx.device.create_compute_pipelines(vk::PipelineCache::null(), &info, None) } {
            Ok(p) => p[0],
            Err((_, e)) => return Err(GpuError::Vk { what: "vkCreateComputePipelines", result: e }),
        };
        ctx.name(p, name);
        Ok(p)
    }
}
