// Phases 1-3 for one particle: uniform acceleration, walls, clamp; move
// accumulation; the intent (a ring index, NONE, or LEAVE through an open
// side). The move accumulator gives up the pixel whether or not the move will
// succeed. Used by intent.glsl and, folded into the previous step, by
// resolve.glsl with FUSED. The includer defines PREV_CODES: the intent codes
// of the previous step (0: empty at its start; REST_BIT: rested in it).

uniform SVEC2 u_gravity;     // speed increment of this step
uniform ivec4 u_borders;     // left, right, top, bottom: CLOSED, OPEN or BOUNCE
uniform float u_bounce;

float wall_factor(int kind) { return kind == CLOSED ? 0.0 : u_bounce; }

// a speed component c that points (`into`) a side of kind `kind`: a closed
// side zeroes it (and marks it `pushed`), a bounce side reflects it, an open
// one lets it be
SCALAR wall(SCALAR c, bool into, int kind, inout bool pushed) {
    if (!into || kind == OPEN) return c;
    pushed = pushed || kind == CLOSED;
    return reflect_speed(c, wall_factor(kind));
}

// for the force families (shaders/forces/*.glsl): a region test and a float px/s speed as stored
bool in_region(ivec2 p, ivec4 r) { return all(greaterThanEqual(p, r.xy)) && all(lessThan(p, r.zw)); }

#ifdef PRECISION_RGBA8
uniform float u_code_scale;      // speed codes per px/s
SVEC2 as_speed(vec2 v) { precise vec2 codes = v * u_code_scale; return ivec2(round_half_away(codes)); }
#else
SVEC2 as_speed(vec2 v) { return v; }
#endif

#ifdef PIXEL_COIN    // sliding, or a force family that reads it (Family.uses_coin)
uniform uint u_salt;

// one pseudo-random bit per pixel and step (model.pixel_coin)
int pixel_coin(ivec2 p) {
    uint h = uint(p.x) * COIN_X + uint(p.y) * COIN_Y + u_salt;
    h ^= h >> COIN_SHIFT_0;
    h *= COIN_MIX;
    h ^= h >> COIN_SHIFT_1;
    return int((h >> COIN_SHIFT_2) & 1u);
}
#endif

#include_forces

#ifdef WALLS    // wall cells (SimConfig.walls): 0 off the canvas, as imageLoad gives there
layout(binding = B_WALLS, r8ui) readonly uniform uimage2D u_walls;
bool wall_at(ivec2 q) { return imageLoad(u_walls, q).r != 0u; }
// a diagonal move d from p that would pass between two wall cells (the reference's _squeezed)
bool squeezed(ivec2 p, ivec2 d) { return d.x != 0 && d.y != 0 && wall_at(p + ivec2(d.x, 0)) && wall_at(p + ivec2(0, d.y)); }
#endif

#ifdef SLIDING

// whether pixel q is on the canvas, empty at the start of the previous step (the reference's _slide
// says why) and no wall (the reference's _free)
bool free_at(ivec2 q) {
#ifdef WALLS
    if (wall_at(q)) return false;
#endif
    return inside(q) && imageLoad(PREV_CODES, q).r == 0u;
}

// whether the move d from p finds its pixel free and does not pass between two walls (the reference's _open)
bool open_step(ivec2 p, ivec2 d) {
#ifdef WALLS
    if (squeezed(p, d)) return false;
#endif
    return free_at(p + d);
}

#ifdef REPOSE    // the angle of repose (model.repose_depths): REPOSE_DEPTHS (REPOSE_COUNT a material,
// REPOSE_MATERIALS rows: materials.depth_table) come as defines
const int REPOSE_DEPTH[REPOSE_MATERIALS * REPOSE_COUNT] = REPOSE_DEPTHS;
// gravity off the grid's axes, this step's (materials.leaning): the sign it leans with (0: along an
// axis, where none of this applies), its major direction's ring index, that axis (0: x, 1: y); the
// tilted depths of a move that way, toward the side it leans to (table 0) and the other (1), j from 2,
// and for j = 1 (the 45° turn's)
uniform ivec3 u_lean;
uniform int u_tilted[2 * REPOSE_MATERIALS * REPOSE_COUNT];
uniform int u_first[2 * REPOSE_MATERIALS];

// the depth for j = i + 2 of material m in `table` (-1: the plain one, REPOSE_DEPTH)
int repose_depth(int table, int m, int i) {
    return table < 0 ? REPOSE_DEPTH[m * REPOSE_COUNT + i] : u_tilted[(table * REPOSE_MATERIALS + m) * REPOSE_COUNT + i];
}

// whether a particle of material m at p whose move along the axis RING[k] is blocked steps sideways
// to RING[k + 2 side]: that pixel and the row beyond it free up to some j, and the pixel
// repose_depth(table, m, j - 2) deeper along the move free too (the reference's _sheds_now)
bool sheds_by(ivec2 p, uint k, int side, int m, int table) {
    ivec2 down = RING[k], across = RING[uint(int(k) + 2 * side) & 7u];
    if (!free_at(p + across)) return false;
    for (int i = 0; i < REPOSE_COUNT; ++i) {
        ivec2 q = p + (i + 2) * across;
        if (!free_at(q)) return false;
        if (free_at(q + repose_depth(table, m, i) * down)) return true;
    }
    return false;
}

// whether a blocked move RING[k] goes with gravity and its turn RING[t] against it, where gravity
// leans (then not taken: the reference's _against)
bool against(uint k, uint t) {
    if (u_lean.x == 0) return false;
    SCALAR along = u_gravity.x * SCALAR(RING[k].x) + u_gravity.y * SCALAR(RING[k].y);
    SCALAR turned = u_gravity.x * SCALAR(RING[t].x) + u_gravity.y * SCALAR(RING[t].y);
    return along > SCALAR(0) && turned < SCALAR(0);
}

// which tilted table the side RING[c] of the major move takes: 0 toward where gravity leans
int tilted_side(uint c) { return (u_lean.z == 0 ? RING[c].y : RING[c].x) == u_lean.x ? 0 : 1; }

// sheds_by as the angle of repose has it this step (the reference's _sheds)
bool sheds(ivec2 p, uint k, int side, int m) {
    if (u_lean.x == 0) return sheds_by(p, k, side, m, -1);
    uint c = uint(int(k) + 2 * side) & 7u;
    if (int(k) == u_lean.y) return sheds_by(p, k, side, m, tilted_side(c));
    return !against(k, c) && sheds_by(p, k, side, m, -1);
}

// whether, where gravity leans past the angle of material m (its tilted threshold toward RING[k + 2 side]
// below the grid's axis: d_2 <= 0), a particle at p whose major move RING[k] is blocked climbs the grid's
// step to RING[k + 3 side]: that pixel open, and the pixel above d_j free up to some j whose d_j lies above
// the row (d_j < 0) and is free too (the reference's _climbs)
bool climbs(ivec2 p, uint k, int side, int m) {
    if (u_lean.x == 0 || int(k) != u_lean.y) return false;
    uint c = uint(int(k) + 2 * side) & 7u;
    int table = tilted_side(c);
    if (repose_depth(table, m, 0) > 0) return false;
    ivec2 down = RING[k], across = RING[c];
    if (!open_step(p, across - down)) return false;
    for (int i = 0; i < REPOSE_COUNT; ++i) {
        int depth = repose_depth(table, m, i);
        ivec2 q = p + (i + 2) * across;
        if (!free_at(q + (depth - 1) * down)) return false;
        if (depth < 0 && free_at(q + depth * down)) return true;
    }
    return false;
}

// whether this step's gravity points exactly along the diagonal RING[k] (the reference's _diagonal_major)
bool along_diagonal(uint k) {
    return u_lean.x != 0 && abs(u_gravity.x) == abs(u_gravity.y)
        && SCALAR(RING[k].x) * u_gravity.x > SCALAR(0) && SCALAR(RING[k].y) * u_gravity.y > SCALAR(0);
}

// whether the blocked move RING[k] of a particle of material m at p may turn 45° to RING[t] (its pixel
// free) as the angle of repose has it this step (the reference's _turn)
bool turns(ivec2 p, uint k, uint t, int m) {
    if (u_lean.x == 0) return true;
    if (against(k, t)) return false;
    if (int(k) != u_lean.y) return true;
    ivec2 d = RING[k], side = RING[t] - d;
    int first = u_first[tilted_side(MOVE_INDEX[(side.y + 1) * 3 + side.x + 1]) * REPOSE_MATERIALS + m];
    return first <= 1 || free_at(p + side + first * d);
}
#endif

// granular sliding: a unit move in ring direction k blocked by a particle turns by 45° to a free
// neighbouring direction, k + SLIDE_TURN first where the coin is 1, k - SLIDE_TURN first where it is 0
uint slide(ivec2 p, ivec2 step, uint code, int m) {
    if (code >= 8u || open_step(p, step)) return code;
    int turn = pixel_coin(p) == 1 ? SLIDE_TURN : -SLIDE_TURN;
    for (int i = 0; i < 2; ++i) {
        uint k = uint(int(code) + (i == 0 ? turn : -turn)) & 7u;
#ifdef REPOSE
        if (open_step(p, RING[k]) && turns(p, code, k, m)) return k;
#else
        if (open_step(p, RING[k])) return k;
#endif
    }
#ifdef REPOSE
    // a diagonal move along gravity itself (|gx| = |gy|) takes the rules of gravity's major move
    uint move = (code & 1u) == 0u ? code : along_diagonal(code) ? uint(u_lean.y) : 8u;
    if (move < 8u) {    // neither: sideways, in the same order
        for (int i = 0; i < 2; ++i) {
            int side = i == 0 ? turn : -turn;
            if (sheds(p, move, side, m)) return uint(int(move) + 2 * side) & 7u;
        }
        for (int i = 0; i < 2; ++i) {    // neither: up the grid's step (gravity leaning past the angle)
            int side = i == 0 ? turn : -turn;
            if (climbs(p, move, side, m)) return uint(int(move) + 3 * side) & 7u;
        }
    }
#endif
    return code;
}
#endif

#ifdef REPOSE
// whether the pixel of the move d from p would not hold a particle: on the canvas, no wall, not
// between two, and no particle that rested in the previous step there (the reference's _unheld;
// the angle of repose needs the rest rule, so rested_before is there)
bool rested_before(ivec2 q);
bool unheld(ivec2 p, ivec2 d) {
    ivec2 q = p + d;
#ifdef WALLS
    if (wall_at(q) || squeezed(p, d)) return false;
#endif
    return inside(q) && !rested_before(q);
}
#endif

#ifdef SLIDING
// whether a particle moving along the unit axis step d from p would slide if p + d blocked it (a
// move 45° off it is open, with the angle of repose one that would not hold it, or it sheds
// sideways): then a wall or a resting particle at p + d leaves the speed component into it, and the
// move is blocked and slides (the reference's _slides_off)
bool slides_off(ivec2 p, ivec2 d, int m) {
    ivec2 across = ivec2(d.y, d.x);
#ifdef REPOSE
    uint k = MOVE_INDEX[(d.y + 1) * 3 + d.x + 1];
    ivec2 a = d + across, b = d - across;
    if ((unheld(p, a) && turns(p, k, MOVE_INDEX[(a.y + 1) * 3 + a.x + 1], m))
            || (unheld(p, b) && turns(p, k, MOVE_INDEX[(b.y + 1) * 3 + b.x + 1], m))) return true;
    return sheds(p, k, 1, m) || sheds(p, k, -1, m) || climbs(p, k, 1, m) || climbs(p, k, -1, m);
#else
    return open_step(p, d + across) || open_step(p, d - across);
#endif
}
#else
bool slides_off(ivec2 p, ivec2 d, int m) { return false; }
#endif

#ifdef WALLS
// whether a wall cell at p + d (d a unit axis step) takes the speed component into it, as a closed
// border does (with sliding, not where the move slides off it)
bool wall_takes(ivec2 p, ivec2 d, int m) { return wall_at(p + d) && !slides_off(p, d, m); }
#endif

#ifdef REST
// The rest rule (SimConfig.resting): a speed component into a particle that
// rested in the previous step is taken away, where sliding would find neither
// direction 45° off it free either (closed walls take theirs in the wall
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

// whether the particle that rested last step at p + d (d a unit axis step) takes the speed
// component into it: with sliding, only where the move does not slide off it
bool supported(ivec2 p, ivec2 d, int m) { return rested_before(p + d) && !slides_off(p, d, m); }
#endif

// a particle's material from its alpha (materials.indices): 0, the base sand, without materials
int material(uvec4 c) {
#ifdef REPOSE
    int m = 255 - int(c.a);
    return m < REPOSE_MATERIALS ? m : 0;
#else
    return 0;
#endif
}

// Applies phases 1-3 to particle p of colour c with state s (speed, move);
// returns its intent code as the intent texture stores it (code +
// INTENT_BIAS, with REST_BIT when it rests).
uint next_intent(ivec2 p, uvec4 c, inout SVEC4 s) {
    SVEC2 v = s.xy, v0 = s.xy;    // (v0: before the forces, for the move's integrator)
    FORCES_SET          // the force families in use: set, then multiply, then add (the original's order)
    FORCES_MULTIPLY
    v = v + u_gravity;
    FORCES_ADD
    int m = material(c);     // (the angle of repose's row)
    SVEC2 forced = v;        // (what a support along gravity's major axis takes: landed)
    bool pushed = false;     // a closed border, a wall cell or (REST) a resting particle took a speed component
    v.x = wall(v.x, p.x == 0 && v.x < SCALAR(0), u_borders.x, pushed);
    v.x = wall(v.x, p.x == u_size.x - 1 && v.x > SCALAR(0), u_borders.y, pushed);
    v.y = wall(v.y, p.y == 0 && v.y < SCALAR(0), u_borders.z, pushed);
    v.y = wall(v.y, p.y == u_size.y - 1 && v.y > SCALAR(0), u_borders.w, pushed);
#ifdef WALLS
    bool wall_x = v.x != SCALAR(0) && wall_takes(p, ivec2(v.x > SCALAR(0) ? 1 : -1, 0), m);
    bool wall_y = v.y != SCALAR(0) && wall_takes(p, ivec2(0, v.y > SCALAR(0) ? 1 : -1), m);
    if (wall_x) { v.x = reflect_speed(v.x, 0.0); pushed = true; }    // as a closed border (the same signed zero)
    if (wall_y) { v.y = reflect_speed(v.y, 0.0); pushed = true; }
#endif
#ifdef REST
    bool sup_y = v.y != SCALAR(0) && supported(p, ivec2(0, v.y > SCALAR(0) ? 1 : -1), m);
    bool sup_x = v.x != SCALAR(0) && supported(p, ivec2(v.x > SCALAR(0) ? 1 : -1, 0), m);
    if (sup_y) { v.y = SCALAR(0); pushed = true; }
    if (sup_x) { v.x = SCALAR(0); pushed = true; }
#endif
    bool landed = false;
#ifdef REPOSE
    if (u_lean.x != 0) {    // gravity off the axes: only a support along its major axis rests a grain, and one
        // that takes the grain's speed that way lands it (its lateral speed is gravity's own)
        SCALAR was = u_lean.z == 1 ? forced.y : forced.x, now = u_lean.z == 1 ? v.y : v.x;
        landed = was != now && now == SCALAR(0);
        pushed = false;
    }
#endif
    v = clamp_speed(v);

    SCALAR mx = s.z, my = s.w;
    bool held = false;
    FORCES_HOLD
    if (held) {                  // after every force; with the move zeroed it never steps
        v = SVEC2(0);
        mx = SCALAR(0);
        my = SCALAR(0);
    }
    bool rests = held;
#ifdef REST
    rests = rests || landed || (pushed && slow(v)) || (rested_before(p) && v == SVEC2(0));
    if (rests) v = SVEC2(0);
#endif
    ivec2 step = ivec2(0);
    if (!rests) step = ivec2(accumulate(mx, v0.x, v.x), accumulate(my, v0.y, v.y));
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
    code = slide(p, step, code, m);
#endif
#ifdef WALLS
    if (code < 8u && (wall_at(p + RING[code]) || squeezed(p, RING[code]))) code = NONE;    // (it did not slide)
#endif
    s = SVEC4(v, mx, my);
#ifdef REST
    return code + INTENT_BIAS + (rests ? REST_BIT : 0u);
#else
    return code + INTENT_BIAS;
#endif
}
