// Stamping an image into the canvas: each opaque pixel of the stamp becomes
// a particle with speed u_speed where the canvas is empty; filled pixels keep
// their particle. Counts what it placed. A placed particle joins the
// occupancy of this step and of the previous one (the codes sliding and the
// rest rule read), not resting; every other pixel keeps both.

layout(binding = B_COLOR, rgba8ui) uniform uimage2D u_color;
layout(binding = B_STATE, STATE_FMT) uniform STATE_IMG u_state;
layout(binding = B_STAMP, rgba8ui) readonly uniform uimage2D u_stamp;
layout(binding = B_OCCUPANCY, r8ui) uniform uimage2D u_occupancy;   // intent codes, 0: empty
layout(binding = B_CODES_PREV, r8ui) writeonly uniform uimage2D u_codes_prev;

layout(std430, binding = B_COUNTER) buffer Counters { uint placed; };

uniform ivec2 u_origin;      // where the stamp's top-left pixel lands
uniform ivec2 u_stamp_size;
uniform SVEC2 u_speed;       // px/s (float) or speed codes (rgba8)

void main() {
    ivec2 q = ivec2(gl_GlobalInvocationID.xy);
    ivec2 p = u_origin + q;
    if (any(greaterThanEqual(q, u_stamp_size)) || !inside(p)) return;
    uvec4 c = imageLoad(u_stamp, q);
    if (c.a == 0u || imageLoad(u_occupancy, p).r != 0u) return;
    imageStore(u_color, p, c);
    imageStore(u_occupancy, p, uvec4(NONE + INTENT_BIAS));
    imageStore(u_codes_prev, p, uvec4(NONE + INTENT_BIAS));
    imageStore(u_state, p, encode(SVEC4(u_speed, SVEC2(0))));
    atomicAdd(placed, 1u);
}
