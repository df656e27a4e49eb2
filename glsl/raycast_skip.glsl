// Empty-space skipping for raycast.frag: the bricks of BRICK_SIZE^3 voxels
// (engine/src/volume/bricks.rs) hold the range of texel values a trilinear
// sample inside them can mix; a region's transfer function shows a brick
// when some lookup-table entry its range can reach (linear filtering
// included) is not transparent. The table of those entries is a prefix
// count per region (render/bricks.rs), so the test is two reads, and it
// follows a transfer-function change as the lookup table does. A march
// leaps over a hidden brick's samples but stays on the global grid: every
// sample it takes is the one it would have taken without skipping.
#ifndef LOUPE_RAYCAST_SKIP_GLSL
#define LOUPE_RAYCAST_SKIP_GLSL

layout(constant_id = 7) const bool SKIP = false;

// x: where each dataset's bricks start in `range` (in bricks).
layout(std430, set = 0, binding = 9) readonly buffer BrickRanges {
    uvec4 brick_base;
    vec2 brick_range[];  // texel values [min, max], x fastest
};
// Per region (LUT_SIZE + 1 each): visible_before[r][i] = how many of the
// lookup table's entries below i are not transparent.
layout(std430, set = 0, binding = 10) readonly buffer Visible { uint visible_before[]; };

// A dataset's bricks, as a ray o + t dir (texture space) walks them: what
// does not change along the ray is worked out once per segment.
struct Bricks {
    ivec3 dims;
    vec3 scale;  // texture coordinates -> brick coordinates
    uint base;   // its first brick in brick_range
    vec3 ob;     // the ray in brick coordinates
    vec3 inv;    // 1 / its direction (no zero component)
    vec3 ahead;  // 1 where the direction is positive: the wall it leaves by
};

Bricks bricks_of(ivec3 voxels, int d, vec3 o, vec3 dir) {
    Bricks b;
    b.dims = (voxels + (BRICK_SIZE - 1)) / BRICK_SIZE;
    b.scale = vec3(voxels) / float(BRICK_SIZE);
    b.base = brick_base[d];
    b.ob = o * b.scale;
    vec3 db = dir * b.scale;
    vec3 safe = mix(db, vec3(1e-30), lessThan(abs(db), vec3(1e-30)));
    b.inv = 1.0 / safe;
    b.ahead = step(vec3(0.0), safe);
    return b;
}

// Whether region r (its LUT mapping texel value -> coordinate) shows
// anything of brick c. NaN values (a float volume's) count as shown.
bool brick_shown(Bricks b, ivec3 c, vec2 lut, int r, int lut_size) {
    vec2 v = brick_range[b.base + uint(c.x + b.dims.x * (c.y + b.dims.y * c.z))];
    vec2 u = (v * lut.x + lut.y) * float(lut_size) - 0.5;
    if (any(isnan(u))) {
        return true;
    }
    // The entries a linear lookup between them can read, one more each side
    // for rounding.
    float top = float(lut_size - 1);
    int lo = int(clamp(floor(min(u.x, u.y)) - 1.0, 0.0, top));
    int hi = int(clamp(floor(max(u.x, u.y)) + 2.0, 0.0, top));
    uint first = uint(r * (lut_size + 1));
    return visible_before[first + uint(hi + 1)] != visible_before[first + uint(lo)];
}

// The brick holding texture point p (clamped to the grid) and the ray
// distance where b's ray leaves it (within f32 rounding: the march's
// margin, see brick_run, is far above it).
float brick_exit(Bricks b, vec3 p, out ivec3 c) {
    vec3 q = p * b.scale;
    c = clamp(ivec3(floor(q)), ivec3(0), b.dims - 1);
    vec3 t = (vec3(c) + b.ahead - b.ob) * b.inv;
    return min(min(t.x, t.y), t.z);
}

#endif
