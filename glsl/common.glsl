// Shared by the passes: the frame's uniforms and small helpers.
#ifndef LOUPE_COMMON_GLSL
#define LOUPE_COMMON_GLSL

// A "no surface" marker for the pre-pass layers: larger than any ray distance.
const float FAR_T = 3.0e38;

// View space: eye at the origin, x right, y up, looking down -z, millimetres.
layout(std140, set = 0, binding = 0) uniform Frame {
    mat4 view_to_tex;   // view space -> volume texture coordinates [0,1]^3
    mat4 grad_to_view;  // texel differences (x+ - x-) -> view-space gradient, value units per mm
    vec4 extent;        // xy: half extents (tangents or mm), z: unused, w: near (mm)
    vec4 march;         // x: step (mm), y: ERT threshold, z: jitter on (1) / off (0), w: opacity unit (mm)
    vec4 value_map;     // x, y: texel value -> LUT coordinate; z: gradient threshold (value/mm)
    vec4 light;         // ambient, diffuse, specular, shininess
    vec4 texel;         // xyz: one voxel in texture coordinates
    vec4 mip_map;       // x, y: texel value -> physical value; z: TF domain low; w: 1 / domain width
} frame;

// Integer hash of a pixel (PCG-like) -> [0, 1).
float pixel_hash(uvec2 p) {
    uint v = p.x * 1973u + p.y * 9277u + 26699u;
    v = v * 747796405u + 2891336453u;
    v = ((v >> ((v >> 28u) + 4u)) ^ v) * 277803737u;
    v = (v >> 22u) ^ v;
    return float(v >> 8u) * (1.0 / 16777216.0);
}

#endif
