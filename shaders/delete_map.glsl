// Debug view only, run on request: the delete signal of the last step (the
// ring index of the neighbour each empty pixel gathered, or NONE), from that
// step's intents (0: a pixel empty at its start).

layout(binding = B_INTENT, r8ui) readonly uniform uimage2D u_intent;
layout(binding = B_SRC, r8ui) writeonly uniform uimage2D u_src;

uniform uint u_scan_order;
uniform ivec2 u_origin;   // the top-left pixel of the box it runs over (the canvas: 0, 0)

uint intent_at(ivec2 q) { return (imageLoad(u_intent, q).r & CODE_MASK) - INTENT_BIAS; }

void main() {
    ivec2 p = u_origin + ivec2(gl_GlobalInvocationID.xy);
    if (!inside(p)) return;
    uint src = NONE;
    if (imageLoad(u_intent, p).r == 0u) {
        for (uint j = 0u; j < 8u; ++j) {
            uint k = scan_ring(j, u_scan_order);
            if (intent_at(p + RING[k]) == opposite(k)) { src = k; break; }
        }
    }
    imageStore(u_src, p, uvec4(src));
}
