// Phases 4 and 5 in one pass (DESIGN.md §2 allows fusing phases whose result
// stays the same). Each pixel works out its own end state:
// - an empty pixel gathers the first neighbour (scan from a rotating ring
//   position) whose intent targets it: colour, move, and the speed that
//   source ends the move phase with (its own plus the pushes it received);
// - a filled pixel whose target gathers it has moved and clears itself; one
//   leaving through an open side clears itself and is counted; otherwise it
//   stays, with transfer_ratio·v from each neighbour that tried to enter it,
//   less what it pushed into a filled target.
// Instead of storing a delete signal, a mover re-runs its target's scan.

// With FUSED, phases 1-3 of the next step (intent_rule.glsl) follow for the
// pixel's own particle, so the next step needs no intent pass: the state
// written is then the next step's post-force state, and the intents go to
// u_intent_out. Sliding reads the occupancy at the start of this step, u_intent.
// Without FUSED, u_intent_out gets the occupancy (NONE + 1 or 0) and each
// particle's rest flag of this step, which for a particle that stays at rest
// is what the next step's intent pass would give it.
//
// Colour is one texture, updated in place. Only pixels filled at the start
// are read (as sources), each by the one empty pixel that gathers it, and
// that pixel writes both colours: the particle's into itself, zero into the
// source it emptied. A particle leaving through an open side has no
// gatherer and zeroes its own. So no pixel is read by one invocation and
// written by another, and the colour is clean after every pass.

layout(binding = B_COLOR, rgba8ui) uniform uimage2D u_color;
layout(binding = B_STATE, STATE_FMT) readonly uniform STATE_IMG u_state;
layout(binding = B_INTENT, r8ui) readonly uniform uimage2D u_intent;
layout(binding = B_STATE_OUT, STATE_FMT) writeonly uniform STATE_IMG u_state_out;
layout(binding = B_INTENT_OUT, r8ui) writeonly uniform uimage2D u_intent_out;
#ifdef FUSED
#define PREV_CODES u_intent
#include_rule
#endif

layout(std430, binding = B_GONE) buffer Counters { uint gone; };
#ifdef TILED
// A pixel with a particle that is not resting, at the start or at the end of
// the pass, stamps its tile busy with this pass's generation (every writer
// stores the same value, so no barrier or reset is needed); tiles.glsl reads
// a tile as busy when its stamp is current. Without REST every particle is
// "not resting", and busy means occupied.
layout(std430, binding = B_BUSY) writeonly buffer Busy { uint busy_tiles[]; };
uniform uint u_generation;
#endif

uniform uint u_scan_order;    // the gather scan's start and direction (model.scan_order)
uniform float u_ratio;

// intent code + 1 of a particle, 0 for an empty pixel or one off the canvas
uint code_at(ivec2 q) { return imageLoad(u_intent, q).r & CODE_MASK; }
uint rest_at(ivec2 q) { return imageLoad(u_intent, q).r & REST_BIT; }
uint intent_at(ivec2 q) { return code_at(q) - INTENT_BIAS; }   // empty: 0xFFFFFFFF, matches nothing
bool filled_at(ivec2 q) { return code_at(q) != 0u; }

// the neighbour an empty pixel t gathers, as a ring index from t, or NONE
uint gathered_by(ivec2 t) {
    for (uint j = 0u; j < 8u; ++j) {
        uint k = scan_ring(j, u_scan_order);
        if (intent_at(t + RING[k]) == opposite(k)) return k;
    }
    return NONE;
}

// speed of filled pixel q at the end of the move phase
SVEC2 end_speed(ivec2 q, SVEC2 v) {
    SVEC2 nv = v;
    for (uint k = 0u; k < 8u; ++k) {
        ivec2 n = q + RING[k];
        if (intent_at(n) == opposite(k)) nv = nv + transfer(u_ratio, decode(imageLoad(u_state, n)).xy);
    }
    uint own = intent_at(q);
    if (own < 8u && filled_at(q + RING[own & 7u])) nv = nv - transfer(u_ratio, v);
    return clamp_speed(nv);
}

// llvmpipe runs every branch under a lane mask, so each piece of work appears
// once: one gather scan (of p itself if empty, else of its target) and one
// end-speed sum (of whichever particle ends up in p).
void resolve(ivec2 p, out bool busy) {
    bool filled = filled_at(p);
    uint own = filled ? intent_at(p) : NONE;
    ivec2 t = own < 8u ? p + RING[own & 7u] : p;
    bool t_empty = !filled_at(t);
    uint gathered = t_empty ? gathered_by(t) : NONE;

    ivec2 from = p;
    bool occupied;
    if (filled) {
        bool moved = own < 8u && t_empty && gathered == opposite(own);
        if (own == LEAVE) atomicAdd(gone, 1u);
        occupied = !moved && own != LEAVE;
    } else {
        occupied = gathered < 8u;
        if (occupied) from = p + RING[gathered];
    }
    if (occupied) {
        SVEC4 s = decode(imageLoad(u_state, from));
        SVEC4 end = SVEC4(end_speed(from, s.xy), s.zw);
        uvec4 c = imageLoad(u_color, from);
        if (!filled) {
            imageStore(u_color, p, c);
            imageStore(u_color, from, uvec4(0u));
        }
#ifdef FUSED
        uint next = next_intent(p, c, end);
#else
        uint next = NONE + INTENT_BIAS + rest_at(from);
#endif
        imageStore(u_intent_out, p, uvec4(next));
        imageStore(u_state_out, p, encode(end));
        busy = (next & REST_BIT) == 0u;
    } else {
        if (filled && own == LEAVE) imageStore(u_color, p, uvec4(0u));
        imageStore(u_state_out, p, encode(SVEC4(0)));
        imageStore(u_intent_out, p, uvec4(0u));
        busy = false;
    }
    busy = busy || (filled && rest_at(p) == 0u);
}

void main() {
    ivec2 p = pixel_id();
    bool busy = false;
    if (inside(p)) resolve(p, busy);
#ifdef TILED
    if (busy) {
        ivec2 t = tile_id();
        busy_tiles[t.y * u_tiles_x + t.x] = u_generation;
    }
#endif
}
