// Phase 4, gather: no pixel writes another. An empty pixel takes the first
// neighbour (scan starting at a rotating ring position) whose intent targets
// it and records that source (the delete signal). A filled pixel receives
// transfer_ratio·v from each neighbour that tried to enter it, and a mover
// blocked by a particle gives up exactly what it pushed.

layout(binding = 0, rgba8ui) readonly uniform uimage2D u_color;
layout(binding = 1, STATE_FMT) readonly uniform STATE_IMG u_state;
layout(binding = 2, r8ui) readonly uniform uimage2D u_intent;
layout(binding = 3, VEL_FMT) writeonly uniform VEL_IMG u_vel;
layout(binding = 4, r8ui) writeonly uniform uimage2D u_src;

uniform uint u_rotation;
uniform float u_ratio;

uint intent_at(ivec2 q) { return inside(q) ? imageLoad(u_intent, q).r : NONE; }
bool filled_at(ivec2 q) { return imageLoad(u_color, q).a != 0u; }

void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    if (!inside(p)) return;
    uint src = NONE;
    SVEC2 nv = SVEC2(0);
    if (filled_at(p)) {
        SVEC2 v = decode(imageLoad(u_state, p)).xy;
        nv = v;
        for (uint k = 0u; k < 8u; ++k) {
            ivec2 q = p + RING[k];
            if (intent_at(q) == opposite(k)) nv = nv + transfer(u_ratio, decode(imageLoad(u_state, q)).xy);
        }
        uint own = imageLoad(u_intent, p).r;
        if (own < 8u && filled_at(p + RING[own])) nv = nv - transfer(u_ratio, v);
        nv = clamp_speed(nv);
    } else {
        for (uint j = 0u; j < 8u; ++j) {
            uint k = (j + u_rotation) & 7u;
            if (intent_at(p + RING[k]) == opposite(k)) { src = k; break; }
        }
    }
    imageStore(u_vel, p, encode(SVEC4(nv, 0, 0)));
    imageStore(u_src, p, uvec4(src));
}
