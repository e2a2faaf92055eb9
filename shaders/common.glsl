// Shared by every pass. The assembler prepends #version and the feature
// #defines (PRECISION_RGBA8 or not, LOCAL_X/LOCAL_Y), so each pass is
// compiled only with what the configuration uses.
//
// Float arithmetic is `precise` wherever the CPU reference must reproduce it
// bit for bit: no fused multiply-add, same operation order as numpy_backend.

layout(local_size_x = LOCAL_X, local_size_y = LOCAL_Y) in;

uniform ivec2 u_size;

// RING, MOVE_INDEX, NONE, LEAVE, the border codes (CLOSED, OPEN, BOUNCE), the
// 8-bit scales and the intent-texture bits come from model.py (the assembler
// writes them above). The intent texture stores code + INTENT_BIAS for a
// particle and 0 for an empty pixel: the 0 an out-of-bounds imageLoad returns
// then also means "nothing there", reads back as 0xFFFFFFFF after the bias
// (matching no ring index, no LEAVE), and neighbour scans need no bounds
// checks. Above the code (CODE_MASK), REST_BIT flags a particle that rests
// this step (SimConfig.resting).

#ifdef TILED
// Only the tiles in the list run (one workgroup per tile): see tiles.glsl,
// which stores each as x | y << 16 (no integer division per lane here).
layout(std430, binding = B_TILE_LIST) readonly buffer TileList { uint dispatch[3]; uint tile_list[]; };
uniform int u_tiles_x;
ivec2 tile_id() {
    uint t = tile_list[gl_WorkGroupID.x];
    return ivec2(t & 0xFFFFu, t >> 16);
}
ivec2 pixel_id() { return tile_id() * ivec2(LOCAL_X, LOCAL_Y) + ivec2(gl_LocalInvocationID.xy); }
#else
ivec2 pixel_id() { return ivec2(gl_GlobalInvocationID.xy); }
#endif

bool inside(ivec2 p) {
    return all(greaterThanEqual(p, ivec2(0))) && all(lessThan(p, u_size));
}

uint opposite(uint k) { return (k + 4u) & 7u; }
// ring index of the j-th neighbour a gather scan of `order` looks at: from its start (bits 0-2),
// clockwise or, with bit 3 set, counter-clockwise (model.scan_ring)
uint scan_ring(uint j, uint order) { return ((order & SCAN_BACKWARDS) != 0u ? order - j : order + j) & 7u; }

float round_half_away(float x) { return sign(x) * floor(abs(x) + 0.5); }
vec2 round_half_away(vec2 x) { return sign(x) * floor(abs(x) + 0.5); }

#ifdef PRECISION_RGBA8
// 8-bit mode: integer speed codes (1 = max_speed/SPEED_CODE_MAX px/s) and move
// codes (1 = 1/MOVE_CODES_PER_PX px), stored as code + CODE_OFFSET.
#define SVEC2 ivec2
#define SVEC4 ivec4
#define SCALAR int
#define STATE_FMT rgba8ui
#define STATE_IMG uimage2D
SVEC4 decode(uvec4 b) { return ivec4(b) - CODE_OFFSET; }
uvec4 encode(SVEC4 s) { return uvec4(s + CODE_OFFSET); }

SVEC2 clamp_speed(SVEC2 v) {
    precise vec2 f = vec2(v);
    precise float m2 = f.x * f.x + f.y * f.y;
    if (m2 > float(SPEED_CODE_MAX * SPEED_CODE_MAX)) {
        precise float s = float(SPEED_CODE_MAX) / sqrt(m2);
        precise vec2 scaled = f * s;
        return ivec2(trunc(scaled));
    }
    return v;
}

SCALAR reflect_speed(SCALAR v, float factor) {
    precise float r = factor * float(v);
    return -int(round_half_away(r));
}

SVEC2 transfer(float ratio, SVEC2 v) {
    precise vec2 t = ratio * vec2(v);
    return ivec2(round_half_away(t));
}

// move += 2v codes; returns the whole-pixel step and leaves the remainder in m
// (the original's update, from the speed after the forces; v0 is not used)
int accumulate(inout int m, int v0, int v) {
    m = m + 2 * v;
    int step = int(m >= MOVE_CODES_PER_PX / 2) - int(m <= -(MOVE_CODES_PER_PX / 2));
    m = m - step * MOVE_CODES_PER_PX;
    return step;
}
#else
#define SVEC2 vec2
#define SVEC4 vec4
#define SCALAR float
#define STATE_FMT rgba32f
#define STATE_IMG image2D
uniform float u_half_dt;     // half a step, s
uniform float u_max2;          // max_speed²
uniform float u_clamp_target;  // a hair under max_speed
SVEC4 decode(vec4 b) { return b; }
vec4 encode(SVEC4 s) { return s; }

SVEC2 clamp_speed(SVEC2 v) {
    precise float m2 = v.x * v.x + v.y * v.y;
    if (m2 > u_max2) {
        precise float s = u_clamp_target / sqrt(m2);
        precise vec2 scaled = v * s;
        return scaled;
    }
    return v;
}

SCALAR reflect_speed(SCALAR v, float factor) {
    precise float r = factor * v;
    return -r;
}

SVEC2 transfer(float ratio, SVEC2 v) {
    precise vec2 t = ratio * v;
    return t;
}

// move += (v0 + v1)·dt/2 from the speeds before and after the forces: exact for an acceleration
// constant over the step
int accumulate(inout float m, float v0, float v1) {
    precise float moved = m + (v0 + v1) * u_half_dt;
    int step = int(moved >= 0.5) - int(moved <= -0.5);
    precise float rest = moved - float(step);
    m = rest;
    return step;
}
#endif
