//! Uploads: a volume into a 3D texture at its native bit depth, and a
//! transfer function into its lookup table. The value-to-physical mapping of
//! each texture format is kept exact (`ValueMap`).

use ash::vk;

use crate::gpu::{Buffer, Context, Destroy, GpuError, Image, ImageDesc, ImageState};
use crate::scene::{TransferFunction, LUT_SIZE};
use crate::volume::{Volume, Voxels};

use super::uniforms::ValueMap;

pub struct VolumeTexture {
    pub image: Image,
    pub map: ValueMap,
}

impl Destroy for VolumeTexture {
    fn destroy(self, ctx: &Context) {
        self.image.destroy(ctx);
    }
}

/// Texture format, texel bytes and value map for a volume's voxel type.
/// i16 goes to R16_UNORM biased by 32768 rather than to R16_SNORM, whose
/// -32768 and -32767 both read as -1.0: the bias keeps every value exact.
fn format_for(volume: &Volume) -> (vk::Format, Vec<u8>, ValueMap) {
    let (s, c) = (volume.slope, volume.intercept);
    match &volume.voxels {
        Voxels::U8(v) => (vk::Format::R8_UNORM, v.clone(), ValueMap { scale: 255.0 * s, offset: c }),
        Voxels::U16(v) => (
            vk::Format::R16_UNORM,
            v.iter().flat_map(|x| x.to_le_bytes()).collect(),
            ValueMap { scale: 65535.0 * s, offset: c },
        ),
        Voxels::I16(v) => (
            vk::Format::R16_UNORM,
            v.iter().flat_map(|&x| ((x as i32 + 32768) as u16).to_le_bytes()).collect(),
            ValueMap { scale: 65535.0 * s, offset: c - 32768.0 * s },
        ),
        Voxels::F32(v) => {
            (vk::Format::R32_SFLOAT, v.iter().flat_map(|x| x.to_le_bytes()).collect(), ValueMap { scale: s, offset: c })
        }
    }
}

/// Refuses a volume the device cannot hold, saying how to reduce it.
pub fn check_fits(ctx: &Context, volume: &Volume) -> Result<(), GpuError> {
    let caps = &ctx.caps;
    let [x, y, z] = volume.dims;
    let max = caps.max_image_dimension_3d;
    if x > max || y > max || z > max {
        return Err(GpuError::Limit(format!(
            "volume {} is {x}×{y}×{z} voxels but {} allows at most {max} per axis for a 3D texture; \
             crop it or downsample the longest axis by {}",
            volume.source,
            caps.device_name,
            x.max(y).max(z).div_ceil(max)
        )));
    }
    let bytes = volume.voxel_count() as u64 * volume.voxels.bytes_per_voxel() as u64;
    // Texture and staging copy both live in memory during the upload.
    let budget = caps.max_memory_allocation_size.min(caps.device_local_heap_bytes / 2);
    if bytes > budget {
        return Err(GpuError::Limit(format!(
            "volume {} needs {} MiB as a texture but {} allows {} MiB; downsample it by {} per axis or crop it",
            volume.source,
            bytes >> 20,
            caps.device_name,
            budget >> 20,
            ((bytes as f64 / budget as f64).cbrt().ceil()) as u32
        )));
    }
    Ok(())
}

/// Copies `bytes` into all of `image` and leaves it ready for sampling in
/// fragment shaders.
pub fn upload(ctx: &Context, image: &Image, bytes: &[u8], name: &str) -> Result<(), GpuError> {
    upload_layers(ctx, image, 0, image.desc.layers, bytes, name)
}

/// Copies `bytes` into layers `first .. first + count` of `image`; the whole
/// image is left ready for sampling (the other layers keep their contents).
pub fn upload_layers(
    ctx: &Context,
    image: &Image,
    first: u32,
    count: u32,
    bytes: &[u8],
    name: &str,
) -> Result<(), GpuError> {
    let staging = Buffer::with_data(ctx, &format!("{name}.staging"), bytes, vk::BufferUsageFlags::TRANSFER_SRC)?;
    let e = image.desc.extent;
    let keep = first > 0 || count < image.desc.layers;
    let result = ctx.submit_tracked(name, &[image], |cmd| {
        // A partial upload keeps the other layers.
        if keep {
            image.require(ctx, cmd, ImageState::COPY_DESTINATION);
        } else {
            image.require_discarding(ctx, cmd, ImageState::COPY_DESTINATION);
        }
        let region = vk::BufferImageCopy::default()
            .image_subresource(
                vk::ImageSubresourceLayers::default()
                    .aspect_mask(vk::ImageAspectFlags::COLOR)
                    .base_array_layer(first)
                    .layer_count(count),
            )
            .image_extent(e);
        unsafe {
            ctx.device.cmd_copy_buffer_to_image(
                cmd,
                staging.raw,
                image.raw,
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                &[region],
            )
        };
        image.require(ctx, cmd, ImageState::FRAGMENT_SAMPLED);
    });
    staging.destroy(ctx);
    result
}

pub fn upload_volume(ctx: &Context, volume: &Volume, name: &str) -> Result<VolumeTexture, GpuError> {
    check_fits(ctx, volume)?;
    let (format, bytes, map) = format_for(volume);
    let linear_ok = match format {
        vk::Format::R32_SFLOAT => ctx.caps.linear_filter_r32_sfloat,
        vk::Format::R16_UNORM => ctx.caps.linear_filter_r16_unorm,
        _ => true,
    };
    if !linear_ok {
        return Err(GpuError::Unsupported(format!(
            "{} cannot filter {format:?} textures linearly; convert {} to 8 or 16 bits",
            ctx.caps.device_name, volume.source
        )));
    }
    let [x, y, z] = volume.dims;
    let image = Image::new(
        ctx,
        name,
        ImageDesc {
            kind: vk::ImageType::TYPE_3D,
            view: vk::ImageViewType::TYPE_3D,
            extent: vk::Extent3D { width: x, height: y, depth: z },
            layers: 1,
            format,
            usage: vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::TRANSFER_DST,
        },
    )?;
    if let Err(e) = upload(ctx, &image, &bytes, name) {
        image.destroy(ctx);
        return Err(e);
    }
    Ok(VolumeTexture { image, map })
}

/// The regions' lookup tables: LUT_SIZE × 1 RGBA32F, one layer per region,
/// RGB the colour and A the log2 transmittance (see `lut_entry`).
pub fn create_luts(ctx: &Context, tfs: &[&TransferFunction], name: &str) -> Result<Image, GpuError> {
    let image = Image::new(
        ctx,
        name,
        ImageDesc {
            kind: vk::ImageType::TYPE_2D,
            view: vk::ImageViewType::TYPE_2D_ARRAY,
            extent: vk::Extent3D { width: LUT_SIZE as u32, height: 1, depth: 1 },
            layers: tfs.len().max(1) as u32,
            format: vk::Format::R32G32B32A32_SFLOAT,
            usage: vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::TRANSFER_DST,
        },
    )?;
    let bytes: Vec<u8> = tfs.iter().flat_map(|tf| lut_bytes(tf)).collect();
    if let Err(e) = upload(ctx, &image, &bytes, name) {
        image.destroy(ctx);
        return Err(e);
    }
    Ok(image)
}

fn lut_bytes(tf: &TransferFunction) -> Vec<u8> {
    tf.bake().iter().flat_map(|e| lut_entry(*e).into_iter().flat_map(|c| c.to_le_bytes())).collect()
}

/// An entry as the raycast reads it: the colour, and instead of the opacity
/// a per opacity unit its log2 transmittance log2(1 - a), so a sample's
/// opacity over a length of `e` units is 1 - exp2(A e) and the march pays
/// no log2 per sample (glsl/raycast.frag, `piece`). Transparent is exactly
/// 0; opaque (a >= 1) is OPAQUE_LOG2, whose exp2 is 0 for any length.
fn lut_entry(e: [f32; 4]) -> [f32; 4] {
    let a = f64::from(e[3]);
    let log_t = if a >= 1.0 { OPAQUE_LOG2 } else { (-a.max(0.0)).ln_1p() / std::f64::consts::LN_2 };
    [e[0], e[1], e[2], log_t as f32]
}

/// The log2 transmittance of an opaque entry: finite, so linear filtering
/// and the roofline's sums stay finite, and far below any length's exp2
/// range (f32 exp2 is 0 below -150; cells down to 1e-25 units stay opaque).
/// A linear lookup between it and an entry that is not opaque is opaque
/// over the whole cell (the opacity's own ramp reaches 1 only at its end):
/// the one place this table's images differ from interpolating the opacity.
const OPAQUE_LOG2: f64 = -1e27;

/// Rewrites one region's lookup table in place: changing a transfer function
/// needs no new pipeline or descriptor.
pub fn write_lut(ctx: &Context, image: &Image, layer: u32, tf: &TransferFunction, name: &str) -> Result<(), GpuError> {
    upload_layers(ctx, image, layer, 1, &lut_bytes(tf), name)
}

/// A 3D texture of the given format and size filled with `bytes`.
pub fn create_3d(
    ctx: &Context,
    name: &str,
    dims: [u32; 3],
    format: vk::Format,
    bytes: &[u8],
) -> Result<Image, GpuError> {
    let image = Image::new(
        ctx,
        name,
        ImageDesc {
            kind: vk::ImageType::TYPE_3D,
            view: vk::ImageViewType::TYPE_3D,
            extent: vk::Extent3D { width: dims[0], height: dims[1], depth: dims[2] },
            layers: 1,
            format,
            usage: vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::TRANSFER_DST,
        },
    )?;
    if let Err(e) = upload(ctx, &image, bytes, name) {
        image.destroy(ctx);
        return Err(e);
    }
    Ok(image)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Transparent stays exactly 0 (the skip test), an opacity's correction
    /// over a length is 1 - exp2(A e), opaque is opaque at any length.
    #[test]
    fn the_lookup_table_holds_log2_transmittance() {
        assert_eq!(lut_entry([0.1, 0.2, 0.3, 0.0]), [0.1, 0.2, 0.3, 0.0]);
        for a in [1e-6f32, 0.02, 0.5, 0.99, 0.999_99] {
            let l = lut_entry([0.0, 0.0, 0.0, a])[3];
            assert!(l < 0.0, "a {a}: {l}");
            for len in [0.01, 0.245, 1.0, 3.0] {
                let want = 1.0 - (1.0 - f64::from(a)).powf(len);
                let got = 1.0 - (f64::from(l) * len).exp2();
                assert!((got - want).abs() < 1e-6 * want.max(1e-3), "a {a}, length {len}: {got} against {want}");
            }
        }
        let opaque = lut_entry([1.0; 4]);
        assert_eq!(opaque, [1.0, 1.0, 1.0, OPAQUE_LOG2 as f32]);
        assert_eq!(1.0 - (opaque[3] * 1e-20f32).exp2(), 1.0);
        assert!((opaque[3] * 1e6).is_finite());
    }
}
