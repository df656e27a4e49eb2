#version 460
// Pre-pass: each fragment's ray distance t. Blending keeps, per pixel,
// R = nearest front face, G = nearest back face (MIN), A = farthest (MAX).
// A back face nearer than every front face means the ray starts inside.
#include "common.glsl"
layout(constant_id = 0) const bool ORTHO = false;
// The index-to-patient affine is a reflection (e.g. InVesalius and many
// NIfTI files): an outward mesh in index space is inward in patient space.
layout(constant_id = 1) const bool REFLECTED = false;
// ROLE_MESH: a region's mesh; a selection draws its two meshes into one
// layer: ROLE_KEPT, whose nearest surface goes to R, and ROLE_DEFORMED,
// whose nearest surface goes to G. The selection is the ray between them.
layout(constant_id = 2) const int ROLE = ROLE_MESH;
layout(location = 0) in vec3 p_view;
layout(location = 0) out vec4 interval;

void main() {
    float t = ORTHO ? -p_view.z : length(p_view);
    bool front = gl_FrontFacing != REFLECTED;
    if (ROLE == ROLE_KEPT) {
        interval = vec4(t, FAR_T, FAR_T, -FAR_T);
    } else if (ROLE == ROLE_DEFORMED) {
        interval = vec4(FAR_T, t, FAR_T, -FAR_T);
    } else {
        interval = front ? vec4(t, FAR_T, FAR_T, t) : vec4(FAR_T, t, FAR_T, t);
    }
}
