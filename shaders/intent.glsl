// The intent pass (phases 1-3, intent_rule.glsl) on its own: the first step
// after a load, an explosion or a readback. In place on the state; empty
// pixels get intent code 0.

layout(binding = 0, rgba8ui) readonly uniform uimage2D u_color;
layout(binding = 1, STATE_FMT) uniform STATE_IMG u_state;
layout(binding = 2, r8ui) writeonly uniform uimage2D u_intent;
#ifdef SLIDING
layout(binding = 3, rgba8ui) readonly uniform uimage2D u_color_prev;
#endif
#define SLIDE_COLOR u_color_prev

#include_rule

void main() {
    ivec2 p = pixel_id();
    if (!inside(p)) return;
    uvec4 c = imageLoad(u_color, p);
    if (c.a == 0u) {
        imageStore(u_state, p, encode(SVEC4(0)));
        imageStore(u_intent, p, uvec4(0u));
        return;
    }
    SVEC4 s = decode(imageLoad(u_state, p));
    uint code = next_intent(p, c, s);
    imageStore(u_state, p, encode(s));
    imageStore(u_intent, p, uvec4(code));
}
