// Static fields (forces/field.py), a multiply and an add phase: noise winds and
// collects, one layer each of the image unit field_layers in configuration order,
// read as float32 by every backend: pull x, y in px/s², and a brake mask
// (collect's target).
layout(binding = B_FIELD_LAYERS, rgba32f) readonly uniform image2DArray u_field;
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

SVEC2 field_multiply(ivec2 p, uvec4 c, SVEC2 v) {
    for (int i = 0; i < FIELD_COUNT; ++i) v = field_brake(p, v, i);
    return v;
}

SVEC2 field_add(ivec2 p, uvec4 c, SVEC2 v) {
    for (int i = 0; i < FIELD_COUNT; ++i) {
        precise SVEC2 with_field = v + field_push(p, i);
        v = with_field;
    }
    return v;
}
