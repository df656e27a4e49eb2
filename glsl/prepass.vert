#version 460
// Pre-pass: proxy mesh vertices (volume index space) to clip space; the
// view-space position goes on for the ray distance.
layout(push_constant) uniform Push {
    mat4 index_to_clip;
    mat4 index_to_view;
} pc;
layout(location = 0) in vec3 position;
layout(location = 0) out vec3 p_view;

void main() {
    p_view = (pc.index_to_view * vec4(position, 1.0)).xyz;
    gl_Position = pc.index_to_clip * vec4(position, 1.0);
}
