#version 460
// Raycast: one ray per pixel through [entry, exit] from the pre-pass layer,
// clipped to the volume box, marched front to back on a global grid of
// samples s_k = (k + j) * h along the ray. Sample k stands for its cell
// [s_k - h/2, s_k + h/2] cut to [t0, t1]; a partial cell's opacity is
// corrected for its true length, so boundaries show neither seams nor gaps.
#include "common.glsl"

layout(constant_id = 0) const bool ORTHO = false;
layout(constant_id = 1) const bool SHADING = false;
layout(constant_id = 2) const bool MIP = false;

layout(set = 0, binding = 1) uniform sampler3D volume_tex;
layout(set = 0, binding = 2) uniform sampler2D lut_tex;
layout(set = 0, binding = 3) uniform sampler2DArray layers;

layout(location = 0) out vec4 color;

// Ray/box in texture space; a zero direction component must not make NaN.
vec2 box_interval(vec3 o, vec3 d) {
    vec3 safe = mix(d, vec3(1e-30), lessThan(abs(d), vec3(1e-30)));
    vec3 inv = 1.0 / safe;
    vec3 ta = -o * inv;
    vec3 tb = (1.0 - o) * inv;
    vec3 lo = min(ta, tb);
    vec3 hi = max(ta, tb);
    return vec2(max(max(lo.x, lo.y), lo.z), min(min(hi.x, hi.y), hi.z));
}

vec3 shade(vec3 c, vec3 p, vec3 d) {
    vec3 tx = frame.texel.xyz;
    vec3 g = vec3(
        texture(volume_tex, p + vec3(tx.x, 0, 0)).r - texture(volume_tex, p - vec3(tx.x, 0, 0)).r,
        texture(volume_tex, p + vec3(0, tx.y, 0)).r - texture(volume_tex, p - vec3(0, tx.y, 0)).r,
        texture(volume_tex, p + vec3(0, 0, tx.z)).r - texture(volume_tex, p - vec3(0, 0, tx.z)).r);
    vec3 gv = mat3(frame.grad_to_view) * g;
    float len = length(gv);
    if (!(len >= frame.value_map.z)) {
        return c;
    }
    float ndl = abs(dot(gv / len, d));
    vec3 lit = c * (frame.light.x + frame.light.y * ndl) + frame.light.z * pow(ndl, frame.light.w);
    return clamp(lit, 0.0, 1.0);
}

void main() {
    ivec2 px = ivec2(gl_FragCoord.xy);
    vec2 size = vec2(textureSize(layers, 0).xy);
    vec2 ndc = vec2(gl_FragCoord.x / size.x * 2.0 - 1.0, 1.0 - gl_FragCoord.y / size.y * 2.0);
    vec3 o = ORTHO ? vec3(ndc * frame.extent.xy, 0.0) : vec3(0.0);
    vec3 d = ORTHO ? vec3(0.0, 0.0, -1.0) : normalize(vec3(ndc * frame.extent.xy, -1.0));

    vec4 iv = texelFetch(layers, ivec3(px, 0), 0);
    color = vec4(0.0);
    if (iv.a < 0.0) {
        return;  // the proxy does not cover this pixel
    }
    float near = frame.extent.w;
    float entry = iv.g < iv.r ? near : max(iv.r, near);
    vec3 ot = (frame.view_to_tex * vec4(o, 1.0)).xyz;
    vec3 dt = (frame.view_to_tex * vec4(d, 0.0)).xyz;
    vec2 box = box_interval(ot, dt);
    float t0 = max(entry, box.x);
    float t1 = min(iv.a, box.y);
    if (!(t1 > t0)) {
        return;
    }

    float h = frame.march.x;
    float j = frame.march.z > 0.5 ? pixel_hash(uvec2(px)) : 0.0;
    float k0 = floor(t0 / h - j + 0.5);
    float k1 = floor(t1 / h - j + 0.5);
    // Bounded so an absurd step cannot hang the device.
    int n = int(clamp(k1 - k0, 0.0, 16777215.0));
    float unit = frame.march.w;
    float ert = frame.march.y;
    vec4 acc = vec4(0.0);
    float vmax = -FAR_T;
    for (int i = 0; i <= n; i++) {
        float s = (k0 + float(i) + j) * h;
        float len = h;
        if (i == 0 || i == n) {
            float lo = i == 0 ? t0 : s - 0.5 * h;
            float hi = i == n ? t1 : s + 0.5 * h;
            len = hi - lo;
            if (!(len > 0.0)) {
                continue;
            }
        }
        vec3 p = ot + s * dt;
        float v = texture(volume_tex, p).r;
        if (MIP) {
            vmax = max(vmax, v * frame.mip_map.x + frame.mip_map.y);
            continue;
        }
        vec4 tf = texture(lut_tex, vec2(v * frame.value_map.x + frame.value_map.y, 0.5));
        if (tf.a <= 0.0) {
            continue;
        }
        float transmit = 1.0 - tf.a;
        float alpha = transmit <= 0.0 ? 1.0 : 1.0 - exp2(log2(transmit) * (len / unit));
        vec3 c = SHADING ? shade(tf.rgb, p, d) : tf.rgb;
        acc.rgb += (1.0 - acc.a) * alpha * c;
        acc.a += (1.0 - acc.a) * alpha;
        if (acc.a >= ert) {
            break;
        }
    }
    if (MIP) {
        float g = clamp((vmax - frame.mip_map.z) * frame.mip_map.w, 0.0, 1.0);
        color = vec4(g, g, g, 1.0);
    } else {
        color = acc;
    }
}
