// Shared by the raycast and its marking draw (raycast.frag and
// raycast_mark.frag): the regions a draw considers, the pre-pass layers,
// and a selection's interval at a pixel, so that the marking draw opens a
// pixel exactly where the raycast finds a selection's interval open.
#ifndef LOUPE_RAYCAST_INTERVALS_GLSL
#define LOUPE_RAYCAST_INTERVALS_GLSL
#include "common.glsl"

layout(constant_id = 3) const int REGIONS = 1;  // 1..MAX_REGIONS
// The first region this draw considers: the pixels where no selection is
// open (outside every selection's edited rectangle, or left unmarked by
// the marking draw inside it) are drawn by a variant that skips the
// selections (regions 0..FIRST-1) altogether, so that they cost what they
// would without them. 0 for the baselines and the marking draw.
layout(constant_id = 6) const int FIRST = 0;

// Region r's layer k holds its [entry, exit] (see prepass.frag).
layout(set = 0, binding = 6) uniform sampler2DArray layers;

// The context's layer (the last), read once per pixel: selections built on
// its proxy read their kept surface from it.
vec4 context_layer_at(ivec2 px) {
    return texelFetch(layers, ivec3(px, REGIONS - 1), 0);
}

bool is_selection(int kind) {
    return kind == SELECTION_OWN || kind == SELECTION_SHARED_KEPT;
}

// Selection r (of that kind) at pixel px: from the kept mesh's surface to
// the deformed one's; empty (exit <= entry) where they coincide. Outside
// the pixels its displaced triangles cover it is empty, and its layer is
// not drawn there: false, and entry and exit are not set.
bool selection_interval(int r, int kind, ivec2 px, vec4 context_layer, float near, out float entry, out float exit) {
    ivec4 rc = frame.region_rect[r];
    if (px.x < rc.x || px.y < rc.y || px.x >= rc.z || px.y >= rc.w) {
        return false;
    }
    vec4 l = texelFetch(layers, ivec3(px, r), 0);
    float kept = kind == SELECTION_SHARED_KEPT ? min(context_layer.r, context_layer.g) : l.r;
    entry = max(kept, near);
    exit = l.g < FAR_T ? l.g : -FAR_T;
    return true;
}

#endif
