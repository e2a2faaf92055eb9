// Phase 5: a particle whose target took it clears itself (it has moved); one
// leaving through an open side clears itself and is counted. A particle that
// arrived takes its source's colour, move and the speed its source ended the
// move pass with, so pushes it received in the same step are kept.

layout(binding = 0, rgba8ui) readonly uniform uimage2D u_color;
layout(binding = 1, STATE_FMT) readonly uniform STATE_IMG u_state;
layout(binding = 2, r8ui) readonly uniform uimage2D u_intent;
layout(binding = 3, VEL_FMT) readonly uniform VEL_IMG u_vel;
layout(binding = 4, r8ui) readonly uniform uimage2D u_src;
layout(binding = 5, rgba8ui) writeonly uniform uimage2D u_color_out;
layout(binding = 6, STATE_FMT) writeonly uniform STATE_IMG u_state_out;

layout(std430, binding = 0) buffer Counters { uint gone; };

void keep(ivec2 p, ivec2 from) {
    imageStore(u_color_out, p, imageLoad(u_color, from));
    SVEC2 v = decode(imageLoad(u_vel, from)).xy;
    imageStore(u_state_out, p, encode(SVEC4(v, decode(imageLoad(u_state, from)).zw)));
}

void clear(ivec2 p) {
    imageStore(u_color_out, p, uvec4(0));
    imageStore(u_state_out, p, encode(SVEC4(0)));
}

void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    if (!inside(p)) return;
    if (imageLoad(u_color, p).a != 0u) {
        uint own = imageLoad(u_intent, p).r;
        if (own == LEAVE) {
            atomicAdd(gone, 1u);
            clear(p);
        } else if (own < 8u && imageLoad(u_src, p + RING[own]).r == opposite(own)) {
            clear(p);
        } else {
            keep(p, p);
        }
    } else {
        uint src = imageLoad(u_src, p).r;
        if (src < 8u) keep(p, p + RING[src]); else clear(p);
    }
}
