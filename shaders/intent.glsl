// The intent pass (phases 1-3, intent_rule.glsl) on its own: the first step
// after a load, an explosion or an edit. In place on the state and on the
// intent codes, which hold the occupancy on entry (0: empty; resolve.glsl).
// The previous step's codes (sliding's occupancy, the rest flags) are
// u_codes_prev: the other intent buffer, or this one after a load or an
// edit. That in-place neighbour read is safe: code + 1 and the occupancy it
// replaces are both nonzero exactly where a particle is, and the rest flags
// are not read then (u_fresh).

layout(binding = B_COLOR, rgba8ui) readonly uniform uimage2D u_color;
layout(binding = B_STATE, STATE_FMT) uniform STATE_IMG u_state;
layout(binding = B_INTENT, r8ui) uniform uimage2D u_intent;
#if defined(SLIDING) || defined(REST)
layout(binding = B_CODES_PREV, r8ui) readonly uniform uimage2D u_codes_prev;
#endif
#define PREV_CODES u_codes_prev

#include_rule

void main() {
    ivec2 p = pixel_id();
    if (!inside(p)) return;
    if (imageLoad(u_intent, p).r == 0u) {
        imageStore(u_state, p, encode(SVEC4(0)));
        return;
    }
    uvec4 c = imageLoad(u_color, p);
    SVEC4 s = decode(imageLoad(u_state, p));
    uint code = next_intent(p, c, s);
    imageStore(u_state, p, encode(s));
    imageStore(u_intent, p, uvec4(code));
}
