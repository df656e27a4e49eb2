#version 460
// Edit pass: the lens as a brush. Every vertex of a selection's deformable
// mesh that lies inside the lens moves along the view ray through it to the
// lens's back face; its old position goes to the undo log. Two inside tests:
// the dissertation's, against the lens's interval layer from the pre-pass
// (a depth image: fast, as accurate as a pixel), and an analytic one against
// the lens primitive or its convex planes.
#include "codes.glsl"
// The host dispatches enough groups for BRUSH_PER_INVOCATION vertices per
// invocation: on lavapipe an invocation costs more than the test of a vertex.
layout(local_size_x = BRUSH_GROUP) in;

layout(constant_id = 0) const bool ORTHO = false;
layout(constant_id = 1) const bool DEPTH_TEST = false;
// The lens shape (SHAPE_SPHERE ... SHAPE_CONVEX) is a specialization
// constant, not a uniform, and the plane count is the planes buffer's
// length: lavapipe recompiles, at every bind, a shader whose branches depend
// on uniforms alone (it inlines their values).
layout(constant_id = 2) const int SHAPE = SHAPE_SPHERE;

layout(std140, set = 0, binding = 0) uniform Brush {
    mat4 mesh_to_view;
    mat4 view_to_mesh;
    mat4 view_to_local;  // lens local frame
    mat4 local_to_view;
    vec4 shape;          // yzw: sizes (x unused: the kind is SHAPE)
    vec4 extent;         // xy: half extents, zw: image size (pixels)
    uvec4 counts;        // x: vertices, y: undo capacity
    vec4 layer;          // x: the lens's layer in the interval image
    vec4 bound;          // the lens's bounding sphere in view space: centre, radius²
} brush;

layout(std430, set = 0, binding = 1) buffer Positions { float pos[]; };
// The index stays an integer (a float's bits could be flushed as a denormal).
struct Moved { uint index; float x; float y; float z; };
layout(std430, set = 0, binding = 2) buffer Undo { uint moved; uint pad0; uint pad1; uint pad2; Moved entries[]; };
layout(set = 0, binding = 3) uniform sampler2DArray layers;
layout(std430, set = 0, binding = 4) readonly buffer Planes { vec4 planes[]; };

// Ray (local frame) against the shape: the exit distance, or -1 if missed.
float exit_distance(vec3 o, vec3 d) {
    vec4 s = brush.shape;
    if (SHAPE == SHAPE_SPHERE || SHAPE == SHAPE_ELLIPSOID) {
        vec3 r = SHAPE == SHAPE_SPHERE ? vec3(s.y) : s.yzw;
        vec3 os = o / r;
        vec3 ds = d / r;
        float a = dot(ds, ds);
        float b = dot(os, ds);
        float c = dot(os, os) - 1.0;
        float disc = b * b - a * c;
        return disc < 0.0 ? -1.0 : (-b + sqrt(disc)) / a;
    }
    float t_exit = 3.0e38;
    float t_entry = -3.0e38;
    if (SHAPE == SHAPE_BOX) {
        vec3 safe = mix(d, vec3(1e-30), lessThan(abs(d), vec3(1e-30)));
        vec3 ta = (-s.yzw - o) / safe;
        vec3 tb = (s.yzw - o) / safe;
        vec3 hi = max(ta, tb);
        vec3 lo = min(ta, tb);
        t_exit = min(min(hi.x, hi.y), hi.z);
        t_entry = max(max(lo.x, lo.y), lo.z);
    } else if (SHAPE == SHAPE_CYLINDER) {
        float a = dot(d.xy, d.xy);
        if (a > 1e-30) {
            float b = dot(o.xy, d.xy);
            float c = dot(o.xy, o.xy) - s.y * s.y;
            float disc = b * b - a * c;
            if (disc < 0.0) return -1.0;
            t_exit = (-b + sqrt(disc)) / a;
            t_entry = (-b - sqrt(disc)) / a;
        }
        float dz = abs(d.z) < 1e-30 ? 1e-30 : d.z;
        float za = (-s.z - o.z) / dz;
        float zb = (s.z - o.z) / dz;
        t_exit = min(t_exit, max(za, zb));
        t_entry = max(t_entry, min(za, zb));
    } else {
        for (int i = 0; i < planes.length(); i++) {
            vec4 p = planes[i];
            float den = dot(p.xyz, d);
            float t = (p.w - dot(p.xyz, o)) / (abs(den) < 1e-30 ? 1e-30 : den);
            if (den > 0.0) t_exit = min(t_exit, t);
            else if (den < 0.0) t_entry = max(t_entry, t);
        }
    }
    return t_exit >= t_entry ? t_exit : -1.0;
}

bool inside_local(vec3 p) {
    vec4 s = brush.shape;
    if (SHAPE == SHAPE_SPHERE) return dot(p, p) < s.y * s.y;
    if (SHAPE == SHAPE_BOX) return all(lessThan(abs(p), s.yzw));
    if (SHAPE == SHAPE_CYLINDER) return dot(p.xy, p.xy) < s.y * s.y && abs(p.z) < s.z;
    if (SHAPE == SHAPE_ELLIPSOID) { vec3 e = p / s.yzw; return dot(e, e) < 1.0; }
    for (int i = 0; i < planes.length(); i++) {
        vec4 f = planes[i];
        if (dot(f.xyz, p) >= f.w) return false;
    }
    return true;
}

// How close to the lens's back face a vertex counts as already there: a
// vertex the brush moved lands on the back face only up to rounding, and
// must not move again (and again) when the brush is held still.
float settled(float t_back) {
    return 1e-5 * max(abs(t_back), 1.0);
}

void brush_vertex(uint i) {
    vec3 m = vec3(pos[3 * i], pos[3 * i + 1], pos[3 * i + 2]);
    vec3 p = (brush.mesh_to_view * vec4(m, 1.0)).xyz;
    // Most vertices are far from the lens: one distance rejects them.
    vec3 c = p - brush.bound.xyz;
    if (dot(c, c) > brush.bound.w) {
        return;
    }
    // The view ray through the vertex, and the vertex's distance along it.
    vec3 o = ORTHO ? vec3(p.xy, 0.0) : vec3(0.0);
    vec3 d = ORTHO ? vec3(0.0, 0.0, -1.0) : normalize(p);
    float tv = ORTHO ? -p.z : length(p);
    float t_back;
    if (DEPTH_TEST) {
        if (!ORTHO && p.z >= 0.0) return;
        vec2 ndc = ORTHO ? p.xy / brush.extent.xy : (p.xy / -p.z) / brush.extent.xy;
        vec2 px = vec2(ndc.x * 0.5 + 0.5, 0.5 - ndc.y * 0.5) * brush.extent.zw;
        if (any(lessThan(px, vec2(0.0))) || any(greaterThanEqual(px, brush.extent.zw))) return;
        vec4 iv = texelFetch(layers, ivec3(ivec2(px), int(brush.layer.x)), 0);
        float entry = iv.g < iv.r ? 0.0 : iv.r;
        if (!(iv.a >= 0.0 && tv > entry && tv < iv.a - settled(iv.a))) return;
        t_back = iv.a;
    } else {
        vec3 ol = (brush.view_to_local * vec4(o, 1.0)).xyz;
        vec3 dl = (brush.view_to_local * vec4(d, 0.0)).xyz;
        if (!inside_local(ol + tv * dl)) return;
        t_back = exit_distance(ol, dl);
        if (!(t_back > tv + settled(t_back))) return;
    }
    uint slot = atomicAdd(moved, 1u);
    if (slot < brush.counts.y) {
        entries[slot] = Moved(i, m.x, m.y, m.z);
    }
    vec3 q = (brush.view_to_mesh * vec4(o + t_back * d, 1.0)).xyz;
    pos[3 * i] = q.x;
    pos[3 * i + 1] = q.y;
    pos[3 * i + 2] = q.z;
}

void main() {
    // Neighbouring invocations take neighbouring vertices.
    uint stride = gl_NumWorkGroups.x * gl_WorkGroupSize.x;
    for (uint i = gl_GlobalInvocationID.x; i < brush.counts.x; i += stride) {
        brush_vertex(i);
    }
}
