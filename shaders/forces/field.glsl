// Static fields (forces/field.py): noise winds and collects, one layer each in
// configuration order, read as float32 by both backends: pull x, y in px/s²,
// and a brake mask (collect's target).
layout(binding = B_FIELD, rgba32f) readonly uniform image2DArray u_field;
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
