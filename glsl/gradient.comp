#version 460
// The gradient volume (render/gradient.rs), built once per dataset at
// upload: at every voxel centre the central differences v(i+1) - v(i-1)
// per axis (indices clamped, as CLAMP_TO_EDGE clamps the raycast's
// on-the-fly fetches), divided by the dataset's largest |difference| and
// coded round(511 s) + 512 in 10 bits (0 is exact), packed as
// A2B10G10R10 (R = x, G = y, B = z, A unused). The codes are linear in the
// difference, so the raycast's trilinear fetch of them decodes to the
// trilinear interpolation of the differences: the on-the-fly central
// difference up to the quantization. The model: reference/raycast/
// gradient_volume.rs.
//
// PASS 0 finds the scale (the largest |difference|, NaN left out) by one
// atomic max per workgroup over the whole volume; PASS 1 writes the codes
// of a slab of z-slices into a buffer, which the host copies into the
// image (no storage-image format feature needed).

layout(local_size_x = 8, local_size_y = 8, local_size_z = 1) in;

layout(constant_id = 0) const int PASS = 0;

layout(set = 0, binding = 0) uniform sampler3D volume;
// Float bits of the scale (non-negative floats order as their bits do).
layout(std430, set = 0, binding = 1) buffer Scale { uint scale_bits; };
layout(std430, set = 0, binding = 2) writeonly buffer Codes { uint codes[]; };

// x: the slab's first z, y: its slices (PASS 1). render/gradient.rs's
// GradientPush (checked by render/block_layouts.rs).
layout(push_constant) uniform GradientPush { ivec4 slab; } push;

shared float group_max[64];

vec3 central(ivec3 p, ivec3 n) {
    ivec3 lo = max(p - 1, ivec3(0));
    ivec3 hi = min(p + 1, n - 1);
    return vec3(texelFetch(volume, ivec3(hi.x, p.y, p.z), 0).r - texelFetch(volume, ivec3(lo.x, p.y, p.z), 0).r,
                texelFetch(volume, ivec3(p.x, hi.y, p.z), 0).r - texelFetch(volume, ivec3(p.x, lo.y, p.z), 0).r,
                texelFetch(volume, ivec3(p.x, p.y, hi.z), 0).r - texelFetch(volume, ivec3(p.x, p.y, lo.z), 0).r);
}

uint code(float d, float scale) {
    float s = scale > 0.0 ? clamp(d / scale, -1.0, 1.0) : 0.0;
    if (isnan(s)) {
        s = 0.0;
    }
    return uint(floor(s * 511.0 + 0.5) + 512.0);
}

void main() {
    ivec3 n = textureSize(volume, 0);
    ivec3 p = ivec3(gl_GlobalInvocationID);
    if (PASS == 0) {
        float m = 0.0;
        if (all(lessThan(p, n))) {
            vec3 d = abs(central(p, n));
            for (int c = 0; c < 3; c++) {
                if (!isnan(d[c])) {
                    m = max(m, d[c]);
                }
            }
        }
        uint i = gl_LocalInvocationIndex;
        group_max[i] = m;
        barrier();
        for (uint w = 32u; w > 0u; w >>= 1u) {
            if (i < w) {
                group_max[i] = max(group_max[i], group_max[i + w]);
            }
            barrier();
        }
        if (i == 0u) {
            atomicMax(scale_bits, floatBitsToUint(group_max[0]));
        }
        return;
    }
    p.z += push.slab.x;
    if (any(greaterThanEqual(p, n)) || p.z >= push.slab.x + push.slab.y) {
        return;
    }
    float scale = uintBitsToFloat(scale_bits);
    vec3 d = central(p, n);
    uint packed = code(d.x, scale) | (code(d.y, scale) << 10u) | (code(d.z, scale) << 20u) | (3u << 30u);
    codes[uint(p.x) + uint(n.x) * (uint(p.y) + uint(n.y) * uint(p.z - push.slab.x))] = packed;
}
