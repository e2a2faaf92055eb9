// Phases 1-3 for one particle: uniform acceleration, walls, clamp; move
// accumulation; the intent (a ring index, NONE, or LEAVE through an open
// side). The move accumulator gives up the pixel whether or not the move will
// succeed. Used by intent.glsl and, folded into the previous step, by
// resolve.glsl with FUSED. The includer defines PREV_CODES: the intent codes
// of the previous step (0: empty at its start; REST_BIT: rested in it).

uniform SVEC2 u_gravity;     // speed increment of this step
uniform ivec4 u_borders;     // left, right, top, bottom: 0 closed, 1 open, 2 bounce
uniform float u_bounce;

float wall_factor(int kind) { return kind == 0 ? 0.0 : u_bounce; }

// a speed component c that points (`into`) a side of kind `kind`: a closed
// side zeroes it (and marks it `pushed`), a bounce side reflects it, an open
// one lets it be
SCALAR wall(SCALAR c, bool into, int kind, inout bool pushed) {
    if (!into || kind == OPEN) return c;
    pushed = pushed || kind == 0;
    return reflect_speed(c, wall_factor(kind));
}

#if defined(COLOR_SORT) || defined(FIELD_COUNT) || defined(ACCEL_COUNT) || defined(PIN_COUNT)
bool in_region(ivec2 p, ivec4 r) { return all(greaterThanEqual(p, r.xy)) && all(lessThan(p, r.zw)); }

#ifdef PRECISION_RGBA8
uniform float u_code_scale;      // speed codes per px/s
SVEC2 as_speed(vec2 v) { precise vec2 codes = v * u_code_scale; return ivec2(round_half_away(codes)); }
#else
SVEC2 as_speed(vec2 v) { return v; }
#endif
#endif

#if defined(SLIDING) || defined(SORT_JITTER)
uniform uint u_salt;

// one pseudo-random bit per pixel and step (model.pixel_coin)
int pixel_coin(ivec2 p) {
    uint h = uint(p.x) * 0x9E3779B1u + uint(p.y) * 0x85EBCA77u + u_salt;
    h ^= h >> 15;
    h *= 0x2C1B3C6Du;
    h ^= h >> 12;
    return int((h >> 16) & 1u);
}
#endif

#ifdef COLOR_SORT
uniform float u_sort_strength;   // px/s
uniform ivec4 u_sort_region;     // x0, y0, x1, y1 in px, end exclusive; empty when it does not act
uniform float u_sort_jitter;     // sideways share of the pull

// colour sort, a set force: speed min(strength, distance) toward ((1 - r)·W, (1 - g)·H)
SVEC2 color_sort(ivec2 p, uvec4 c, SVEC2 v) {
    if (!in_region(p, u_sort_region)) return v;
    precise vec2 target = (vec2(1.0) - vec2(c.rg) / 255.0) * vec2(u_size);
    precise vec2 d = target - (vec2(p) + 0.5);
    precise float dist = sqrt(d.x * d.x + d.y * d.y);
    if (dist == 0.0) return SVEC2(0);
    precise float pull = min(u_sort_strength, dist);
    precise vec2 toward = vec2(d.x / dist * pull, d.y / dist * pull);
#ifdef SORT_JITTER
    // a sideways component, to one side or the other by a coin (numpy_backend._color_sort)
    precise float side = float(pixel_coin(p) * 2 - 1) * u_sort_jitter;
    precise vec2 turned = vec2(toward.x + -toward.y * side, toward.y + toward.x * side);
    toward = turned;
#endif
    return as_speed(toward);
}
#endif

#ifdef SLIDING

// occupancy at the start of the previous step (numpy_backend._slide says why)
bool empty_before(ivec2 q) { return inside(q) && imageLoad(PREV_CODES, q).r == 0u; }

// granular sliding: a vertical move blocked by a particle takes a free diagonal
uint slide(ivec2 p, ivec2 step, uint code) {
    if (step.x != 0 || step.y == 0 || code >= 8u || empty_before(p + step)) return code;
    int first = pixel_coin(p) == 1 ? 1 : -1;
    for (int i = 0; i < 2; ++i) {
        ivec2 d = ivec2(i == 0 ? first : -first, step.y);
        if (empty_before(p + d)) return MOVE_INDEX[(d.y + 1) * 3 + d.x + 1];
    }
    return code;
}
#endif

#ifdef REST
// The rest rule (SimConfig.resting): a speed component into a particle that
// rested in the previous step is taken away, vertically only where sliding
// would find no free diagonal either (closed walls take theirs in the wall
// rule). A particle rests (its speed zeroed, no move) when it was pressed
// into a support and is left with at most one 8-bit speed code of speed, or
// when it rested before and is left with none: whatever a support does not
// take wakes it. Resting ones are solid, so a settled pile is a fixed point
// that tile skipping leaves out.
uniform bool u_fresh;    // right after a load or an edit: nothing has rested yet
#ifdef PRECISION_RGBA8
bool slow(SVEC2 v) { return max(abs(v.x), abs(v.y)) <= 1; }    // one speed code
#else
uniform float u_rest2;   // model.rest_speed2
bool slow(SVEC2 v) { precise float m2 = v.x * v.x + v.y * v.y; return m2 <= u_rest2; }
#endif
bool rested_before(ivec2 q) { return !u_fresh && (imageLoad(PREV_CODES, q).r & REST_BIT) != 0u; }

bool supported(ivec2 p, int dy) {
    if (!rested_before(p + ivec2(0, dy))) return false;
#ifdef SLIDING
    if (empty_before(p + ivec2(1, dy)) || empty_before(p + ivec2(-1, dy))) return false;
#endif
    return true;
}
#endif

#ifdef FIELD_COUNT
// static fields (noise winds, collects), one layer each in configuration order, read as
// float32 by both backends: pull x, y in px/s², and a brake mask (collect's target)
layout(binding = FIELD_BINDING, rgba32f) readonly uniform image2DArray u_field;
uniform float u_field_dt[FIELD_COUNT];        // how long each acts this step (8-bit: several steps at once)
uniform ivec4 u_field_region[FIELD_COUNT];    // x0, y0, x1, y1 in px, end exclusive; empty when it does not act
uniform float u_field_brake[FIELD_COUNT];     // the multiply inside the brake mask

SVEC2 field_push(ivec2 p, int i) {
    if (!in_region(p, u_field_region[i])) return SVEC2(0);
    precise vec2 dv = imageLoad(u_field, ivec3(p, i)).xy * u_field_dt[i];
    return as_speed(dv);
}

SVEC2 field_brake(ivec2 p, SVEC2 v, int i) {
    if (!in_region(p, u_field_region[i]) || imageLoad(u_field, ivec3(p, i)).z <= 0.5) return v;
#ifdef PRECISION_RGBA8
    precise vec2 braked = vec2(v) * u_field_brake[i];
    return ivec2(round_half_away(braked));
#else
    precise vec2 braked = v * u_field_brake[i];
    return braked;
#endif
}
#endif

#ifdef ACCEL_COUNT
// accelerate forces, in configuration order: this step's speed increment and region
uniform SVEC2 u_accel[ACCEL_COUNT];
uniform ivec4 u_accel_region[ACCEL_COUNT];
#endif

#ifdef PIN_COUNT
uniform ivec4 u_pin_color[PIN_COUNT];    // (r, g, b, 1): that colour only; (0, 0, 0, 0): any
uniform ivec4 u_pin_region[PIN_COUNT];

bool pinned(ivec2 p, uvec4 c) {
    bool held = false;
    for (int i = 0; i < PIN_COUNT; ++i) {
        ivec4 key = u_pin_color[i];
        held = held || (in_region(p, u_pin_region[i]) && (key.w == 0 || all(equal(ivec3(c.rgb), key.rgb))));
    }
    return held;
}
#endif

// Applies phases 1-3 to particle p of colour c with state s (speed, move);
// returns its intent code as the intent texture stores it (code +
// INTENT_BIAS, with REST_BIT when it rests).
uint next_intent(ivec2 p, uvec4 c, inout SVEC4 s) {
    SVEC2 v = s.xy;
#ifdef COLOR_SORT
    v = color_sort(p, c, v);     // set, then multiply, then add (the original's order)
#endif
#ifdef FIELD_COUNT
    for (int i = 0; i < FIELD_COUNT; ++i) v = field_brake(p, v, i);    // multiply, in configuration order
#endif
    v = v + u_gravity;
#ifdef ACCEL_COUNT
    for (int i = 0; i < ACCEL_COUNT; ++i) {
        if (in_region(p, u_accel_region[i])) v = v + u_accel[i];
    }
#endif
#ifdef FIELD_COUNT
    for (int i = 0; i < FIELD_COUNT; ++i) {     // add, in configuration order
        precise SVEC2 with_field = v + field_push(p, i);
        v = with_field;
    }
#endif
    bool pushed = false;     // a closed wall or (REST) a resting particle took a speed component
    v.x = wall(v.x, p.x == 0 && v.x < SCALAR(0), u_borders.x, pushed);
    v.x = wall(v.x, p.x == u_size.x - 1 && v.x > SCALAR(0), u_borders.y, pushed);
    v.y = wall(v.y, p.y == 0 && v.y < SCALAR(0), u_borders.z, pushed);
    v.y = wall(v.y, p.y == u_size.y - 1 && v.y > SCALAR(0), u_borders.w, pushed);
#ifdef REST
    if (v.y != SCALAR(0) && supported(p, v.y > SCALAR(0) ? 1 : -1)) { v.y = SCALAR(0); pushed = true; }
    if (v.x != SCALAR(0) && rested_before(p + ivec2(v.x > SCALAR(0) ? 1 : -1, 0))) { v.x = SCALAR(0); pushed = true; }
#endif
    v = clamp_speed(v);

    SCALAR mx = s.z, my = s.w;
    bool held = false;
#ifdef PIN_COUNT
    held = pinned(p, c);
    if (held) {                  // after every force; with the move zeroed it never steps
        v = SVEC2(0);
        mx = SCALAR(0);
        my = SCALAR(0);
    }
#endif
    bool rests = held;
#ifdef REST
    rests = rests || (pushed && slow(v)) || (rested_before(p) && v == SVEC2(0));
    if (rests) v = SVEC2(0);
#endif
    ivec2 step = ivec2(0);
    if (!rests) step = ivec2(accumulate(mx, v.x), accumulate(my, v.y));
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
    s = SVEC4(v, mx, my);
#ifdef REST
    return code + INTENT_BIAS + (rests ? REST_BIT : 0u);
#else
    return code + INTENT_BIAS;
#endif
}
