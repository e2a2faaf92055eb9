// Phases 1-3: uniform acceleration, walls, clamp; accumulate the move; the
// intent (a ring index, NONE, or LEAVE through an open side). The move
// accumulator gives up the pixel whether or not the move will succeed.

layout(binding = 0, rgba8ui) readonly uniform uimage2D u_color;
layout(binding = 1, STATE_FMT) readonly uniform STATE_IMG u_state;
layout(binding = 2, STATE_FMT) writeonly uniform STATE_IMG u_state_out;
layout(binding = 3, r8ui) writeonly uniform uimage2D u_intent;

uniform SVEC2 u_gravity;     // speed increment of this step
uniform ivec4 u_borders;     // left, right, top, bottom: 0 closed, 1 open, 2 bounce
uniform float u_bounce;

#ifdef SLIDING
uniform uint u_salt;

// one pseudo-random bit per pixel and step (model.pixel_coin)
int pixel_coin(ivec2 p) {
    uint h = uint(p.x) * 0x9E3779B1u + uint(p.y) * 0x85EBCA77u + u_salt;
    h ^= h >> 15;
    h *= 0x2C1B3C6Du;
    h ^= h >> 12;
    return int((h >> 16) & 1u);
}

bool empty_at(ivec2 q) { return inside(q) && imageLoad(u_color, q).a == 0u; }

// granular sliding: a vertical move blocked by a particle takes a free diagonal
uint slide(ivec2 p, ivec2 step, uint code) {
    if (step.x != 0 || step.y == 0 || code >= 8u || empty_at(p + step)) return code;
    int first = pixel_coin(p) == 1 ? 1 : -1;
    for (int i = 0; i < 2; ++i) {
        ivec2 d = ivec2(i == 0 ? first : -first, step.y);
        if (empty_at(p + d)) return MOVE_INDEX[(d.y + 1) * 3 + d.x + 1];
    }
    return code;
}
#endif

float wall_factor(int kind) { return kind == 0 ? 0.0 : u_bounce; }

void main() {
    ivec2 p = pixel_id();
    if (!inside(p)) return;
    if (imageLoad(u_color, p).a == 0u) {
        imageStore(u_state_out, p, encode(SVEC4(0)));
        imageStore(u_intent, p, uvec4(0u));   // empty: code 0
        return;
    }
    SVEC4 s = decode(imageLoad(u_state, p));
    SVEC2 v = s.xy + u_gravity;
    if (p.x == 0 && u_borders.x != OPEN && v.x < SCALAR(0)) v.x = reflect_speed(v.x, wall_factor(u_borders.x));
    if (p.x == u_size.x - 1 && u_borders.y != OPEN && v.x > SCALAR(0)) v.x = reflect_speed(v.x, wall_factor(u_borders.y));
    if (p.y == 0 && u_borders.z != OPEN && v.y < SCALAR(0)) v.y = reflect_speed(v.y, wall_factor(u_borders.z));
    if (p.y == u_size.y - 1 && u_borders.w != OPEN && v.y > SCALAR(0)) v.y = reflect_speed(v.y, wall_factor(u_borders.w));
    v = clamp_speed(v);

    SCALAR mx = s.z, my = s.w;
    ivec2 step = ivec2(accumulate(mx, v.x), accumulate(my, v.y));
    uint code = NONE;
    if (step != ivec2(0)) {
        ivec2 t = p + step;
        if (inside(t)) {
            code = MOVE_INDEX[(step.y + 1) * 3 + step.x + 1];
        } else {
            bool blocked = (t.x < 0 && u_borders.x != OPEN) || (t.x >= u_size.x && u_borders.y != OPEN)
                        || (t.y < 0 && u_borders.z != OPEN) || (t.y >= u_size.y && u_borders.w != OPEN);
            code = blocked ? NONE : LEAVE;
        }
    }
#ifdef SLIDING
    code = slide(p, step, code);
#endif
    imageStore(u_state_out, p, encode(SVEC4(v, mx, my)));
    imageStore(u_intent, p, uvec4(code + INTENT_BIAS));
}
