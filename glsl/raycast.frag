#version 460
// Raycast: per pixel, read every region's [entry, exit] from the pre-pass
// layers, cut the ray into ordered segments (the highest-priority region
// wins each), and march them front to back on one global grid of samples
// s_k = (k + j) * h along the ray. Sample k stands for its cell
// [s_k - h/2, s_k + h/2]; a cell cut by a segment boundary is shared by the
// two segments, each piece composited with its own region and its true
// length, so boundaries show neither seams nor gaps. The sample loop is the
// same code for every segment: no per-sample inside/outside test.
//
// MODE 1 (branching) and MODE 2 (mask) are the baselines the benchmark
// measures against: the plain march over the union of the intervals with a
// per-sample region decision (analytic shape tests, or a label volume).
// MODE 3 (samples) is the segmented march writing, instead of a colour,
// how many samples it took (R). MODE 4 (roofline) is the limit the
// segmented march is measured against: the same grid over the same union
// of intervals, stopping after the number of samples MODE 3 counted for
// the pixel (so early termination stops it where it stops the raycast),
// each sample only a fetch and a transfer-function lookup. MODE 5 (mark)
// marches nothing: it keeps (for the stencil it writes) only the pixels
// where some selection's interval is open, and discards the rest.
#include "common.glsl"

layout(constant_id = 0) const bool ORTHO = false;
layout(constant_id = 1) const bool SHADING = false;  // any region shaded
layout(constant_id = 2) const bool MIP = false;
layout(constant_id = 3) const int REGIONS = 1;       // 1..MAX_REGIONS
layout(constant_id = 4) const int DATASETS = 1;      // 1..MAX_DATASETS
layout(constant_id = 5) const int MODE = 0;          // 0 segmented, 1 branching, 2 mask, 3 samples, 4 roofline, 5 mark
// The first region this draw considers: the pixels where no selection is
// open (outside every selection's edited rectangle, or left unmarked by
// MODE 5 inside it) are drawn by a variant that skips the selections
// (regions 0..FIRST-1) altogether, so that they cost what they would
// without them. 0 for the baselines (MODE 1, 2).
layout(constant_id = 6) const int FIRST = 0;

// lavapipe has no descriptor indexing, so the datasets are separate
// bindings chosen by a branch on the (per-segment uniform) dataset index;
// the transfer functions are layers of one array texture, indexed by a
// coordinate, which needs no descriptor indexing at all.
layout(set = 0, binding = 1) uniform sampler3D volume0;
layout(set = 0, binding = 2) uniform sampler3D volume1;
layout(set = 0, binding = 3) uniform sampler3D volume2;
layout(set = 0, binding = 4) uniform sampler3D volume3;
layout(set = 0, binding = 5) uniform sampler2DArray luts;
layout(set = 0, binding = 6) uniform sampler2DArray layers;
layout(set = 0, binding = 7) uniform usampler3D mask;
// The branching baseline's convex-lens planes; for the roofline, each
// pixel's sample budget (4 per vec4, row-major pixels).
layout(std430, set = 0, binding = 8) readonly buffer Planes { vec4 planes[]; };

layout(location = 0) out vec4 color;

vec3 ot[MAX_DATASETS];
vec3 dt[MAX_DATASETS];
vec3 ray_d;
int taken = 0;  // MODE 3: samples marched

float fetch(int d, vec3 p) {
    // Explicit LOD 0: the march is non-uniform control flow.
    if (DATASETS == 1 || d == 0) return textureLod(volume0, p, 0.0).r;
    if (DATASETS == 2 || d == 1) return textureLod(volume1, p, 0.0).r;
    if (DATASETS == 3 || d == 2) return textureLod(volume2, p, 0.0).r;
    return textureLod(volume3, p, 0.0).r;
}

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

// A region's look, read once per segment: the uniforms of a region that
// varies from pixel to pixel would be gathered again at every sample.
struct Style {
    int d;            // its dataset
    vec3 o;           // the ray in that dataset's texture space
    vec3 dir;
    vec2 lut;         // texel value -> LUT coordinate
    float layer;      // its LUT layer
    bool shaded;
    float threshold;  // gradient magnitude below which a sample is unshaded
    vec4 light;       // ambient, diffuse, specular, shininess
    vec4 mip;         // texel value -> TF domain, for MIP
    vec3 texel;       // one voxel, for the gradient
    mat3 grad;        // texel differences -> view-space gradient
};

Style style_of(int r) {
    Style st;
    st.d = frame.region_info[r].x;
    st.o = ot[st.d];
    st.dir = dt[st.d];
    st.lut = frame.region_lut[r].xy;
    st.layer = float(r);
    st.shaded = SHADING && frame.region_info[r].y != 0;
    st.threshold = frame.region_lut[r].z;
    st.light = frame.region_light[r];
    st.mip = frame.region_mip[r];
    st.texel = frame.texel[st.d].xyz;
    st.grad = mat3(frame.grad_to_view[st.d]);
    return st;
}

vec3 shade(Style st, vec3 c, vec3 p) {
    vec3 tx = st.texel;
    int d = st.d;
    vec3 g = vec3(fetch(d, p + vec3(tx.x, 0, 0)) - fetch(d, p - vec3(tx.x, 0, 0)),
                  fetch(d, p + vec3(0, tx.y, 0)) - fetch(d, p - vec3(0, tx.y, 0)),
                  fetch(d, p + vec3(0, 0, tx.z)) - fetch(d, p - vec3(0, 0, tx.z)));
    vec3 gv = st.grad * g;
    float len = length(gv);
    if (!(len >= st.threshold)) {
        return c;
    }
    float ndl = abs(dot(gv / len, ray_d));
    vec4 l = st.light;
    return clamp(c * (l.x + l.y * ndl) + l.z * pow(ndl, l.w), 0.0, 1.0);
}

// One piece of length `len` in the region of style st, sampled at ray
// distance s. Returns true when the ray is finished (early termination).
bool piece(Style st, float s, float len, inout vec4 acc, inout float gmax) {
    vec3 p = st.o + s * st.dir;
    float v = fetch(st.d, p);
    if (MODE == 3) {
        taken++;
    }
    if (MIP) {
        vec4 m = st.mip;
        gmax = max(gmax, clamp((v * m.x + m.y - m.z) * m.w, 0.0, 1.0));
        return false;
    }
    vec4 tf = textureLod(luts, vec3(v * st.lut.x + st.lut.y, 0.5, st.layer), 0.0);
    if (tf.a <= 0.0) {
        return false;
    }
    float transmit = 1.0 - tf.a;
    float alpha = transmit <= 0.0 ? 1.0 : 1.0 - exp2(log2(transmit) * (len / frame.march.w));
    vec3 c = st.shaded ? shade(st, tf.rgb, p) : tf.rgb;
    acc.rgb += (1.0 - acc.a) * alpha * c;
    acc.a += (1.0 - acc.a) * alpha;
    return acc.a >= frame.march.y;
}

// Marches [t0, t1] with region r on the global grid.
bool march(int r, float t0, float t1, float h, float j, inout vec4 acc, inout float gmax) {
    float k0 = floor(t0 / h - j + 0.5);
    float k1 = floor(t1 / h - j + 0.5);
    // Bounded so an absurd step cannot hang the device.
    int n = int(clamp(k1 - k0, 0.0, 16777215.0));
    Style st = style_of(r);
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
        if (piece(st, s, len, acc, gmax)) {
            return true;
        }
    }
    return false;
}

// Branching baseline: is view-space point q inside region r's shape?
bool inside(int r, vec3 q, float s, vec2 iv) {
    vec4 shape = frame.region_shape[r];
    int kind = int(shape.x);
    if (kind == 0) {
        return s >= iv.x && s <= iv.y;  // hull regions: their own interval
    }
    vec3 p = (frame.region_view_to_local[r] * vec4(q, 1.0)).xyz;
    if (kind == 1) return dot(p, p) <= shape.y * shape.y;
    if (kind == 2) return all(lessThanEqual(abs(p), shape.yzw));
    if (kind == 3) return dot(p.xy, p.xy) <= shape.y * shape.y && abs(p.z) <= shape.z;
    if (kind == 4) { vec3 e = p / shape.yzw; return dot(e, e) <= 1.0; }
    ivec4 pl = frame.region_planes[r];
    for (int i = 0; i < pl.y; i++) {
        vec4 f = planes[pl.x + i];
        if (dot(f.xyz, p) > f.w) return false;
    }
    return true;
}

void main() {
    ivec2 px = ivec2(gl_FragCoord.xy);
    vec2 size = frame.viewport.xy;
    vec2 ndc = vec2(gl_FragCoord.x / size.x * 2.0 - 1.0, 1.0 - gl_FragCoord.y / size.y * 2.0);
    vec3 o = ORTHO ? vec3(ndc * frame.extent.xy, 0.0) : vec3(0.0);
    ray_d = ORTHO ? vec3(0.0, 0.0, -1.0) : normalize(vec3(ndc * frame.extent.xy, -1.0));
    for (int d = 0; d < DATASETS; d++) {
        ot[d] = (frame.view_to_tex[d] * vec4(o, 1.0)).xyz;
        dt[d] = (frame.view_to_tex[d] * vec4(ray_d, 0.0)).xyz;
    }

    // Each region's interval, clipped to its dataset's box; empty: x > y.
    float near = frame.extent.w;
    vec2 iv[MAX_REGIONS];
    float ends[2 * MAX_REGIONS];
    int count = 0;
    // The context's layer, read once: selections built on its proxy read
    // their kept surface from it.
    vec4 context_layer = texelFetch(layers, ivec3(px, REGIONS - 1), 0);
    bool open = false;  // MODE 5: a selection's interval is open here
    for (int r = FIRST; r < REGIONS; r++) {
        iv[r] = vec2(1.0, 0.0);
        float entry;
        float exit;
        int kind = frame.region_info[r].z;
        if (MODE == 5 && kind != 1 && kind != 2) {
            continue;
        }
        if (kind == 1 || kind == 2) {
            // A selection: from the kept mesh's surface to the deformed one's.
            // One whose kept mesh is the context's proxy reads that surface
            // (its nearest face) from the context's layer. Outside the
            // pixels its displaced triangles cover, it is empty (and its
            // layer is not drawn there).
            ivec4 rc = frame.region_rect[r];
            if (px.x < rc.x || px.y < rc.y || px.x >= rc.z || px.y >= rc.w) {
                continue;
            }
            vec4 l = texelFetch(layers, ivec3(px, r), 0);
            float kept = kind == 2 ? min(context_layer.r, context_layer.g) : l.r;
            entry = max(kept, near);
            exit = l.g < FAR_T ? l.g : -FAR_T;
            if (MODE == 5) {
                // Before the box clip, so without rounding: wherever the
                // full variant finds the interval open, this does.
                open = open || exit > entry;
                continue;
            }
        } else {
            vec4 l = r == REGIONS - 1 ? context_layer : texelFetch(layers, ivec3(px, r), 0);
            if (l.a < 0.0) {
                continue;  // this region's mesh does not cover the pixel
            }
            // A back face nearer than every front face: the ray starts inside.
            entry = l.g < l.r ? near : max(l.r, near);
            exit = l.a;
        }
        int d = frame.region_info[r].x;
        vec2 box = box_interval(ot[d], dt[d]);
        vec2 t = vec2(max(entry, box.x), min(exit, box.y));
        if (!(t.y > t.x)) {
            continue;
        }
        iv[r] = t;
        // Insertion sort of the endpoints (at most 2 * REGIONS of them).
        for (int e = 0; e < 2; e++) {
            float v = t[e];
            int i = count++;
            while (i > 0 && ends[i - 1] > v) {
                ends[i] = ends[i - 1];
                i--;
            }
            ends[i] = v;
        }
    }

    color = vec4(0.0);
    if (MODE == 5) {
        if (!open) {
            discard;
        }
        return;
    }
    if (count == 0) {
        return;
    }
    float h = frame.march.x;
    float j = frame.march.z > 0.5 ? pixel_hash(uvec2(px)) : 0.0;
    vec4 acc = vec4(0.0);
    float gmax = 0.0;
    if (MODE == 0 || MODE == 3) {
        // Segments between consecutive endpoints, each owned by the first
        // region whose interval holds it.
        for (int i = 0; i + 1 < count; i++) {
            float a = ends[i];
            float b = ends[i + 1];
            if (!(b > a)) {
                continue;
            }
            float mid = 0.5 * (a + b);
            int owner = -1;
            for (int r = FIRST; r < REGIONS; r++) {
                if (iv[r].x <= mid && mid <= iv[r].y) {
                    owner = r;
                    break;
                }
            }
            if (owner >= 0 && march(owner, a, b, h, j, acc, gmax)) {
                break;
            }
        }
    } else if (MODE == 4) {
        // Roofline: the segmented march's samples (for one region the same
        // grid, cells and skips as march()) with the context's dataset and
        // transfer function, summed so no fetch can be optimized away.
        uint idx = uint(px.y) * uint(size.x) + uint(px.x);
        int budget = int(planes[idx >> 2u][idx & 3u]);
        int r = REGIONS - 1;
        int d = frame.region_info[r].x;
        vec2 lut = frame.region_lut[r].xy;
        float t0 = ends[0];
        float t1 = ends[count - 1];
        float k0 = floor(t0 / h - j + 0.5);
        float k1 = floor(t1 / h - j + 0.5);
        int n = int(clamp(k1 - k0, 0.0, 16777215.0));
        vec4 sum = vec4(0.0);
        int marched = 0;
        for (int i = 0; i <= n && marched < budget; i++) {
            float s = (k0 + float(i) + j) * h;
            float lo = i == 0 ? t0 : s - 0.5 * h;
            float hi = i == n ? t1 : s + 0.5 * h;
            if (!(hi - lo > 0.0)) {
                continue;
            }
            float v = fetch(d, ot[d] + s * dt[d]);
            sum += textureLod(luts, vec3(v * lut.x + lut.y, 0.5, float(r)), 0.0);
            marched++;
        }
        color = vec4(sum.r + sum.a, sum.g, sum.b, float(marched));
        return;
    } else {
        // Baselines: one march over the union, region decided per sample.
        float t0 = ends[0];
        float t1 = ends[count - 1];
        float k0 = floor(t0 / h - j + 0.5);
        float k1 = floor(t1 / h - j + 0.5);
        int n = int(clamp(k1 - k0, 0.0, 16777215.0));
        for (int i = 0; i <= n; i++) {
            float s = (k0 + float(i) + j) * h;
            float lo = i == 0 ? t0 : s - 0.5 * h;
            float hi = i == n ? t1 : s + 0.5 * h;
            float len = hi - lo;
            if (!(len > 0.0)) {
                continue;
            }
            int owner = -1;
            if (MODE == 1) {
                vec3 q = o + s * ray_d;
                for (int r = 0; r < REGIONS - 1; r++) {
                    if (inside(r, q, s, iv[r])) {
                        owner = r;
                        break;
                    }
                }
                if (owner < 0 && s >= iv[REGIONS - 1].x && s <= iv[REGIONS - 1].y) {
                    owner = REGIONS - 1;
                }
            } else {
                // The label volume spans the context dataset's box.
                vec3 p = ot[frame.region_info[REGIONS - 1].x] + s * dt[frame.region_info[REGIONS - 1].x];
                uint label = textureLod(mask, p, 0.0).r;
                owner = label == 0u ? -1 : int(label) - 1;
                if (owner >= 0 && iv[owner].x > iv[owner].y) {
                    owner = -1;
                }
            }
            if (owner >= 0 && piece(style_of(owner), s, len, acc, gmax)) {
                break;
            }
        }
    }
    if (MODE == 3) {
        color = vec4(float(taken), 0.0, 0.0, 1.0);
        return;
    }
    color = MIP ? (count > 0 ? vec4(gmax, gmax, gmax, 1.0) : vec4(0.0)) : acc;
}
