#version 460
// Raycast: per pixel, read every region's [entry, exit] from the pre-pass
// layers, cut the ray into ordered segments (the highest-priority region
// wins each), and march them front to back on one global grid of samples
// s_k = (k + j) * h along the ray (Grid). Sample k stands for its cell
// [s_k - h/2, s_k + h/2]; a cell cut by a segment boundary is shared by the
// two segments, each piece composited with its own region and its true
// length, so boundaries show neither seams nor gaps. The sample loop is the
// same code for every segment: no per-sample inside/outside test.
//
// The MODEs (engine/src/codes.rs): MODE_SEGMENTED is that march
// (march_segments). MODE_BRANCHING and MODE_MASK are the baselines the
// benchmark measures against: the plain march over the union of the
// intervals with a per-sample region decision (march_union: analytic shape
// tests, or a label volume). MODE_SAMPLES is the segmented march writing,
// instead of a colour, how many samples it took (R). MODE_ROOFLINE is the
// limit the segmented march is measured against (roofline). The marking
// draw of an edited frame is raycast_mark.frag.
#include "common.glsl"

layout(constant_id = 0) const bool ORTHO = false;
layout(constant_id = 1) const bool SHADING = false;  // any region shaded
layout(constant_id = 2) const bool MIP = false;
layout(constant_id = 4) const int DATASETS = 1;      // 1..MAX_DATASETS
layout(constant_id = 5) const int MODE = MODE_SEGMENTED;
layout(constant_id = 8) const bool FORWARD = false;  // forward differences (Gradient::Forward)
layout(constant_id = 9) const bool GRADIENT_VOLUME = false;  // the gradient volume (Gradient::Volume)
// REGIONS (3), FIRST (6), the layers and each selection's interval.
#include "raycast_intervals.glsl"
// SKIP (7), the bricks and the regions' visible entries.
#include "raycast_skip.glsl"

// lavapipe has no descriptor indexing, so the datasets are separate
// bindings chosen by a branch on the (per-segment uniform) dataset index;
// the transfer functions are layers of one array texture, indexed by a
// coordinate, which needs no descriptor indexing at all.
layout(set = 0, binding = 1) uniform sampler3D volume0;
layout(set = 0, binding = 2) uniform sampler3D volume1;
layout(set = 0, binding = 3) uniform sampler3D volume2;
layout(set = 0, binding = 4) uniform sampler3D volume3;
layout(set = 0, binding = 5) uniform sampler2DArray luts;
layout(set = 0, binding = 7) uniform usampler3D mask;
// Each dataset's gradient volume (render/gradient.rs, glsl/gradient.comp):
// central differences coded in 10 bits, a placeholder where none is built.
layout(set = 0, binding = 11) uniform sampler3D gradient0;
layout(set = 0, binding = 12) uniform sampler3D gradient1;
layout(set = 0, binding = 13) uniform sampler3D gradient2;
layout(set = 0, binding = 14) uniform sampler3D gradient3;
// The branching baseline's convex-lens planes; for the roofline, each
// pixel's sample budget (4 per vec4, row-major pixels).
layout(std430, set = 0, binding = 8) readonly buffer Planes { vec4 planes[]; };

layout(location = 0) out vec4 color;

// The pixel's ray and its regions' intervals, set by main (setup_ray,
// gather_intervals) and read by the marches.
vec3 ray_o;               // view space
vec3 ray_d;
vec3 ot[MAX_DATASETS];    // the ray in each dataset's texture space
vec3 dt[MAX_DATASETS];
vec2 iv[MAX_REGIONS];     // each region's interval, clipped to its dataset's box; empty: x > y
float ends[2 * MAX_REGIONS];  // their endpoints, sorted
int count = 0;            // how many endpoints
int taken = 0;            // MODE_SAMPLES: samples marched

float fetch(int d, vec3 p) {
    // Explicit LOD 0: the march is non-uniform control flow.
    if (DATASETS == 1 || d == 0) return textureLod(volume0, p, 0.0).r;
    if (DATASETS == 2 || d == 1) return textureLod(volume1, p, 0.0).r;
    if (DATASETS == 3 || d == 2) return textureLod(volume2, p, 0.0).r;
    return textureLod(volume3, p, 0.0).r;
}

// The gradient volume's central differences at p, texel units (x+ - x-):
// the codes c = (511 s + 512) / 1023 filtered, then decoded.
vec3 stored_gradient(int d, vec3 p, float scale) {
    vec3 c;
    if (DATASETS == 1 || d == 0) c = textureLod(gradient0, p, 0.0).rgb;
    else if (DATASETS == 2 || d == 1) c = textureLod(gradient1, p, 0.0).rgb;
    else if (DATASETS == 3 || d == 2) c = textureLod(gradient2, p, 0.0).rgb;
    else c = textureLod(gradient3, p, 0.0).rgb;
    return (c * 1023.0 - 512.0) * (scale / 511.0);
}

ivec3 voxels(int d) {
    if (DATASETS == 1 || d == 0) return textureSize(volume0, 0);
    if (DATASETS == 2 || d == 1) return textureSize(volume1, 0);
    if (DATASETS == 3 || d == 2) return textureSize(volume2, 0);
    return textureSize(volume3, 0);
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
    float floor;      // image weight below which a sample is unshaded
    vec4 light;       // ambient, diffuse, specular, shininess
    vec4 mip;         // texel value -> TF domain, for MIP
    vec3 texel;       // one voxel, for the gradient
    float gscale;     // the gradient volume's scale (GRADIENT_VOLUME)
    mat3 grad;        // texel differences -> view-space gradient
    int region;
    float unit;       // a whole cell's length in opacity units (h / frame.march.w)
    float per_mm;     // opacity units per mm (1 / frame.march.w), for a cut cell
    float ert;        // the early-termination opacity
    Bricks bricks;    // SKIP only
};

Style style_of(int r) {
    Style st;
    st.d = looks.region_info[r].x;
    st.o = ot[st.d];
    st.dir = dt[st.d];
    st.lut = looks.region_lut[r].xy;
    st.layer = float(r);
    st.shaded = SHADING && looks.region_info[r].y != 0;
    st.threshold = looks.region_lut[r].z;
    st.floor = looks.region_lut[r].w;
    st.light = looks.region_light[r];
    st.mip = looks.region_mip[r];
    st.texel = looks.texel[st.d].xyz;
    st.gscale = looks.texel[st.d].w;
    st.grad = mat3(frame.grad_to_view[st.d]);
    st.region = r;
    st.unit = frame.march.x / frame.march.w;
    st.per_mm = 1.0 / frame.march.w;
    st.ert = frame.march.y;
    if (SKIP) {
        st.bricks = bricks_of(voxels(st.d), st.d, st.o, st.dir);
    }
    return st;
}

// v: the sample's own value at p, which forward differences reuse (twice
// the difference: grad_to_view is for central differences, 2 voxels apart).
vec3 shade(Style st, vec3 c, vec3 p, float v) {
    vec3 tx = st.texel;
    int d = st.d;
    vec3 g;
    if (GRADIENT_VOLUME) {
        g = stored_gradient(d, p, st.gscale);
    } else if (FORWARD) {
        g = 2.0 * (vec3(fetch(d, p + vec3(tx.x, 0, 0)), fetch(d, p + vec3(0, tx.y, 0)), fetch(d, p + vec3(0, 0, tx.z))) - v);
    } else {
        g = vec3(fetch(d, p + vec3(tx.x, 0, 0)) - fetch(d, p - vec3(tx.x, 0, 0)),
                 fetch(d, p + vec3(0, tx.y, 0)) - fetch(d, p - vec3(0, tx.y, 0)),
                 fetch(d, p + vec3(0, 0, tx.z)) - fetch(d, p - vec3(0, 0, tx.z)));
    }
    vec3 gv = st.grad * g;
    float len = length(gv);
    if (!(len >= st.threshold)) {
        return c;
    }
    float ndl = abs(dot(gv, ray_d)) / len;
    vec4 l = st.light;
    return clamp(c * (l.x + l.y * ndl) + l.z * pow(ndl, l.w), 0.0, 1.0);
}

// One piece in the region of style st, sampled at ray distance s, its
// length in opacity units `expo` (len / frame.march.w: st.unit for a whole
// cell). Returns true when the ray is finished (early termination);
// `clear`: the sample was transparent.
bool piece(Style st, float s, float expo, inout vec4 acc, inout float gmax, out bool clear) {
    clear = false;
    vec3 p = st.o + s * st.dir;
    float v = fetch(st.d, p);
    if (MODE == MODE_SAMPLES) {
        taken++;
    }
    if (MIP) {
        vec4 m = st.mip;
        gmax = max(gmax, clamp((v * m.x + m.y - m.z) * m.w, 0.0, 1.0));
        return false;
    }
    // A: the log2 transmittance per opacity unit (render/textures.rs,
    // lut_entry), 0 where transparent, so the correction for the cell's
    // length is one exp2.
    vec4 tf = textureLod(luts, vec3(v * st.lut.x + st.lut.y, 0.5, st.layer), 0.0);
    if (tf.a >= 0.0) {
        clear = true;
        return false;
    }
    float alpha = 1.0 - exp2(tf.a * expo);
    bool lit = st.shaded && (1.0 - acc.a) * alpha >= st.floor;
    vec3 c = lit ? shade(st, tf.rgb, p, v) : tf.rgb;
    acc.rgb += (1.0 - acc.a) * alpha * c;
    acc.a += (1.0 - acc.a) * alpha;
    return acc.a >= st.ert;
}

// The global grid over [t0, t1]: the samples k0 .. k0 + n of
// s_k = (k + j) * h. Every march walks its interval with these helpers, so
// all of them sample the same points.
struct Grid {
    float t0;
    float t1;
    float h;   // the step
    float j;   // the pixel's jitter, in steps
    float k0;  // the first sample's k
    int n;     // the last sample's index (the first is 0)
};

Grid grid(float t0, float t1, float h, float j) {
    Grid g;
    g.t0 = t0;
    g.t1 = t1;
    g.h = h;
    g.j = j;
    g.k0 = floor(t0 / h - j + 0.5);
    float k1 = floor(t1 / h - j + 0.5);
    // Bounded so an absurd step cannot hang the device.
    g.n = int(clamp(k1 - g.k0, 0.0, 16777215.0));
    return g;
}

// The ray distance of sample i.
float grid_sample(Grid g, int i) {
    return (g.k0 + float(i) + g.j) * g.h;
}

// Only the first and the last cell can be cut by the interval's ends.
bool grid_end(Grid g, int i) {
    return i == 0 || i == g.n;
}

// The length of sample i's cell (at s) inside [t0, t1], hi - lo: what the
// opacity correction of a cut cell needs; 0 or less where an end cuts the
// cell away. The segmented march takes h for the cells inside instead
// (see march): the variants keep the rounding each has always had.
float grid_cut(Grid g, int i, float s) {
    float lo = i == 0 ? g.t0 : s - 0.5 * g.h;
    float hi = i == g.n ? g.t1 : s + 0.5 * g.h;
    return hi - lo;
}

// The last sample of g at or before the ray leaves sample i's brick, and
// whether region st shows that brick. The exit is pulled in by a margin
// above f32 rounding, so a leap never passes a sample of the next brick;
// a sample the margin keeps is tested again from its own position.
int brick_run(Style st, Grid g, int i, out bool shown) {
    vec3 p = st.o + grid_sample(g, i) * st.dir;
    ivec3 c;
    float exit = brick_exit(st.bricks, p, c);
    shown = brick_shown(st.bricks, c, st.lut, st.region, textureSize(luts, 0).x);
    float margin = 1e-3 * g.h + 1e-5 * abs(exit);
    float last = floor((exit - margin) / g.h - g.j - g.k0);
    return max(i, int(clamp(last, -1.0, float(g.n))));
}

// After a transparent sample i in a brick not yet tested: a hidden
// brick's remaining samples are leapt over (i moves to its last), a
// shown one is not tested again (shown_until).
void skip_from(Style st, Grid g, inout int i, inout int shown_until) {
    bool shown;
    int last = brick_run(st, g, i, shown);
    if (shown) {
        shown_until = last;
    } else {
        i = last;
    }
}

// Marches [t0, t1] with region r on the global grid. With SKIP, a
// transparent sample in a brick not yet tested tests it: a hidden brick's
// remaining samples are leapt over, a shown one is not tested again, so
// visible samples cost nothing more.
bool march(int r, float t0, float t1, float h, float j, inout vec4 acc, inout float gmax) {
    Grid g = grid(t0, t1, h, j);
    Style st = style_of(r);
    int shown_until = -1;  // the samples up to this one lie in a shown brick
    for (int i = 0; i <= g.n; i++) {
        float s = grid_sample(g, i);
        float expo = st.unit;
        if (grid_end(g, i)) {
            float len = grid_cut(g, i, s);
            if (!(len > 0.0)) {
                continue;
            }
            expo = len * st.per_mm;
        }
        bool clear;
        if (piece(st, s, expo, acc, gmax, clear)) {
            return true;
        }
        if (SKIP && clear && i > shown_until) {
            skip_from(st, g, i, shown_until);
        }
    }
    return false;
}

// Branching baseline: is view-space point q inside region r's shape?
bool inside(int r, vec3 q, float s, vec2 iv) {
    vec4 shape = frame.region_shape[r];
    int kind = int(shape.x);
    if (kind == SHAPE_NONE) {
        return s >= iv.x && s <= iv.y;  // hull regions: their own interval
    }
    vec3 p = (frame.region_view_to_local[r] * vec4(q, 1.0)).xyz;
    if (kind == SHAPE_SPHERE) return dot(p, p) <= shape.y * shape.y;
    if (kind == SHAPE_BOX) return all(lessThanEqual(abs(p), shape.yzw));
    if (kind == SHAPE_CYLINDER) return dot(p.xy, p.xy) <= shape.y * shape.y && abs(p.z) <= shape.z;
    if (kind == SHAPE_ELLIPSOID) { vec3 e = p / shape.yzw; return dot(e, e) <= 1.0; }
    ivec4 pl = frame.region_planes[r];
    for (int i = 0; i < pl.y; i++) {
        vec4 f = planes[pl.x + i];
        if (dot(f.xyz, p) > f.w) return false;
    }
    return true;
}

// The pixel's ray: from the eye (perspective) or the image plane (ortho),
// in view space and in every dataset's texture space.
void setup_ray() {
    vec2 size = frame.viewport.xy;
    vec2 ndc = vec2(gl_FragCoord.x / size.x * 2.0 - 1.0, 1.0 - gl_FragCoord.y / size.y * 2.0);
    ray_o = ORTHO ? vec3(ndc * frame.extent.xy, 0.0) : vec3(0.0);
    ray_d = ORTHO ? vec3(0.0, 0.0, -1.0) : normalize(vec3(ndc * frame.extent.xy, -1.0));
    for (int d = 0; d < DATASETS; d++) {
        ot[d] = (frame.view_to_tex[d] * vec4(ray_o, 1.0)).xyz;
        dt[d] = (frame.view_to_tex[d] * vec4(ray_d, 0.0)).xyz;
    }
}

// Each region's interval at pixel px, clipped to its dataset's box (iv),
// and all their endpoints in order (ends, count).
void gather_intervals(ivec2 px) {
    float near = frame.extent.w;
    vec4 context_layer = context_layer_at(px);
    for (int r = FIRST; r < REGIONS; r++) {
        iv[r] = vec2(1.0, 0.0);
        float entry;
        float exit;
        int kind = looks.region_info[r].z;
        if (is_selection(kind)) {
            if (!selection_interval(r, kind, px, context_layer, near, entry, exit)) {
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
        int d = looks.region_info[r].x;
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
}

// MODE_SEGMENTED, MODE_SAMPLES: the segments between consecutive
// endpoints, each owned by the first region whose interval holds it.
void march_segments(float h, float j, inout vec4 acc, inout float gmax) {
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
}

// MODE_BRANCHING: the first region whose shape holds the sample at s (the
// context: its own interval), or -1.
int owner_by_shape(float s) {
    vec3 q = ray_o + s * ray_d;
    for (int r = 0; r < REGIONS - 1; r++) {
        if (inside(r, q, s, iv[r])) {
            return r;
        }
    }
    if (s >= iv[REGIONS - 1].x && s <= iv[REGIONS - 1].y) {
        return REGIONS - 1;
    }
    return -1;
}

// MODE_MASK: the label volume's region at s (it spans the context
// dataset's box), or -1 where that region's interval is empty.
int owner_by_label(float s) {
    vec3 p = ot[looks.region_info[REGIONS - 1].x] + s * dt[looks.region_info[REGIONS - 1].x];
    uint label = textureLod(mask, p, 0.0).r;
    int owner = label == 0u ? -1 : int(label) - 1;
    if (owner >= 0 && iv[owner].x > iv[owner].y) {
        owner = -1;
    }
    return owner;
}

// The baselines: one march over the union, region decided per sample.
void march_union(float h, float j, inout vec4 acc, inout float gmax) {
    Grid g = grid(ends[0], ends[count - 1], h, j);
    for (int i = 0; i <= g.n; i++) {
        float s = grid_sample(g, i);
        float len = grid_cut(g, i, s);
        if (!(len > 0.0)) {
            continue;
        }
        int owner = MODE == MODE_BRANCHING ? owner_by_shape(s) : owner_by_label(s);
        bool clear;
        if (owner >= 0 && piece(style_of(owner), s, len * (1.0 / frame.march.w), acc, gmax, clear)) {
            break;
        }
    }
}

// MODE_ROOFLINE: the segmented march's samples (for one region the same
// grid, cells and skips as march()) with the context's dataset and
// transfer function, summed so no fetch can be optimized away, stopping
// after the pixel's budget (the samples MODE_SAMPLES counted, so early
// termination stops it where it stops the raycast), each sample only a
// fetch and a transfer-function lookup. With SKIP it leaps where march()
// leaps (after a transparent sample, in a brick not yet tested), so both
// take the same samples, not only as many. Sums to RGB, samples to A.
vec4 roofline(ivec2 px, float h, float j) {
    uint idx = uint(px.y) * uint(frame.viewport.x) + uint(px.x);
    int budget = int(planes[idx >> 2u][idx & 3u]);
    int r = REGIONS - 1;
    int d = looks.region_info[r].x;
    vec2 lut = looks.region_lut[r].xy;
    Grid g = grid(ends[0], ends[count - 1], h, j);
    Style st = style_of(r);
    int shown_until = -1;
    vec4 sum = vec4(0.0);
    int marched = 0;
    for (int i = 0; i <= g.n && marched < budget; i++) {
        float s = grid_sample(g, i);
        if (!(grid_cut(g, i, s) > 0.0)) {
            continue;
        }
        float v = fetch(d, ot[d] + s * dt[d]);
        vec4 tf = textureLod(luts, vec3(v * lut.x + lut.y, 0.5, float(r)), 0.0);
        sum += tf;
        marched++;
        if (SKIP && tf.a >= 0.0 && i > shown_until) {
            skip_from(st, g, i, shown_until);
        }
    }
    return vec4(sum.r + sum.a, sum.g, sum.b, float(marched));
}

void main() {
    ivec2 px = ivec2(gl_FragCoord.xy);
    setup_ray();
    gather_intervals(px);
    color = vec4(0.0);
    if (count == 0) {
        return;
    }
    float h = frame.march.x;
    float j = frame.march.z > 0.5 ? pixel_hash(uvec2(px)) : 0.0;
    if (MODE == MODE_ROOFLINE) {
        color = roofline(px, h, j);
        return;
    }
    vec4 acc = vec4(0.0);
    float gmax = 0.0;
    if (MODE == MODE_SEGMENTED || MODE == MODE_SAMPLES) {
        march_segments(h, j, acc, gmax);
    } else {
        march_union(h, j, acc, gmax);
    }
    if (MODE == MODE_SAMPLES) {
        color = vec4(float(taken), 0.0, 0.0, 1.0);
        return;
    }
    color = MIP ? vec4(gmax, gmax, gmax, 1.0) : acc;
}
