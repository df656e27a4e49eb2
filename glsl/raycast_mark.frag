#version 460
// The marking draw of an edited frame: marches nothing. It keeps (for the
// stencil its pipeline writes) only the pixels where some selection's
// interval is open, and discards the rest; the raycast's full variant then
// draws the kept pixels, the variant without the selections all others.
// Takes the raycast's specialization constants (it reads REGIONS and
// FIRST) and descriptor set.
#include "raycast_intervals.glsl"

layout(location = 0) out vec4 color;

void main() {
    ivec2 px = ivec2(gl_FragCoord.xy);
    float near = frame.extent.w;
    vec4 context_layer = context_layer_at(px);
    bool open = false;
    for (int r = FIRST; r < REGIONS; r++) {
        int kind = looks.region_info[r].z;
        float entry;
        float exit;
        // Before the raycast's box clip, so without its rounding: wherever
        // the full variant finds the interval open, this does.
        if (is_selection(kind) && selection_interval(r, kind, px, context_layer, near, entry, exit)) {
            open = open || exit > entry;
        }
    }
    if (!open) {
        discard;
    }
    color = vec4(0.0);
}
