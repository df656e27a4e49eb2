// Shared by the passes: the frame's uniforms and small helpers.
#ifndef LOUPE_COMMON_GLSL
#define LOUPE_COMMON_GLSL

// The codes shared with Rust (engine/src/codes.rs): FAR_T, MAX_REGIONS, ...
#include "codes.glsl"

// View space: eye at the origin, x right, y up, looking down -z, millimetres.
// Region k (0 = highest priority) reads interval layer k and LUT layer k.
// A storage buffer, not a uniform block: lavapipe inlines a uniform block's
// scalars that feed a branch or a loop bound into a new llvmpipe variant
// whenever their values change (lvp_inline_uniforms.c), and these change
// with the camera and the lens, so every turned frame compiled the raycast
// anew (about 0.4 s). Storage-buffer loads are never inlined.
layout(std140, set = 0, binding = 0) readonly buffer Frame {
    mat4 view_to_tex[MAX_DATASETS];   // view space -> dataset texture coordinates [0,1]^3
    mat4 grad_to_view[MAX_DATASETS];  // texel differences (x+ - x-) -> view-space gradient, value units per mm
    vec4 extent;                      // xy: half extents (tangents or mm), w: near (mm)
    vec4 march;                       // x: step (mm), y: ERT threshold, z: jitter on (1) / off (0), w: opacity unit (mm)
    // Branching baseline only: view space -> region-local frame, and the shape.
    mat4 region_view_to_local[MAX_REGIONS];
    vec4 region_shape[MAX_REGIONS];   // x: kind (SHAPE_NONE for a hull, SHAPE_SPHERE, ...); yzw: sizes
    ivec4 region_planes[MAX_REGIONS]; // x: first plane, y: plane count (convex)
    vec4 viewport;                    // xy: pixels drawn this frame (the top-left part of the layers)
    ivec4 region_rect[MAX_REGIONS];   // a selection's pixels (x0, y0, x1, y1, half-open) where it may be non-empty
} frame;

// The regions' looks: they change with a region's transfer function, dataset or
// shading, never with the camera, the view's size, the level or a lens's
// pose (render/uniforms.rs tests it), so this may stay a uniform block,
// whose values lavapipe inlines and folds (a variant per look, not per
// frame). The same buffer as `frame`, at LOOKS_OFFSET (render/uniforms.rs).
layout(std140, set = 0, binding = 15) uniform Looks {
    vec4 texel[MAX_DATASETS];         // xyz: one voxel in texture coordinates; w: the gradient volume's scale
    vec4 region_lut[MAX_REGIONS];     // x, y: texel value -> LUT coordinate; z: gradient threshold (value/mm); w: shading floor (image weight)
    vec4 region_mip[MAX_REGIONS];     // x, y: texel value -> physical; z: TF domain low; w: 1 / domain width
    vec4 region_light[MAX_REGIONS];   // ambient, diffuse, specular, shininess
    ivec4 region_info[MAX_REGIONS];   // x: dataset, y: shaded (1) or not (0), z: SELECTION_* kind
} looks;

// Integer hash of a pixel (PCG-like) -> [0, 1).
float pixel_hash(uvec2 p) {
    uint v = p.x * 1973u + p.y * 9277u + 26699u;
    v = v * 747796405u + 2891336453u;
    v = ((v >> ((v >> 28u) + 4u)) ^ v) * 277803737u;
    v = (v >> 22u) ^ v;
    return float(v >> 8u) * (1.0 / 16777216.0);
}

#endif
