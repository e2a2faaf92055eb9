// Forces, explosions: every filled pixel within radius r of a centre gains
// (1 - d/r)·strength px/s away from it, then its speed is clamped (so 8-bit
// codes stay in range). Up to MAX_EXPLOSIONS per dispatch;
// the simulation dispatches again for more. In place on the state.

layout(binding = B_OCCUPANCY, r8ui) readonly uniform uimage2D u_occupancy;   // intent codes, 0: empty
layout(binding = B_STATE, STATE_FMT) uniform STATE_IMG u_state;

#ifdef REST
// the previous step's codes: a particle the blast pushes loses its rest
// flag, so it neither rests on nor supports its neighbours (intent_rule.glsl)
layout(binding = B_CODES_PREV, r8ui) uniform uimage2D u_codes_prev;
#endif

uniform int u_count;
uniform vec4 u_explosions[MAX_EXPLOSIONS];   // x, y, strength, radius

#ifdef PRECISION_RGBA8
uniform float u_code_scale;   // codes per px/s
uniform float u_push_cap;     // 2·max_speed
SVEC2 push(float f, float ux, float uy) {
    precise float c = clamp(f, -u_push_cap, u_push_cap);
    precise float px = c * ux * u_code_scale;
    precise float py = c * uy * u_code_scale;
    return ivec2(int(round_half_away(px)), int(round_half_away(py)));
}
#else
SVEC2 push(float f, float ux, float uy) {
    precise vec2 p = vec2(f * ux, f * uy);
    return p;
}
#endif

void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    if (!inside(p) || imageLoad(u_occupancy, p).r == 0u) return;
    SVEC4 s = decode(imageLoad(u_state, p));
    SVEC2 v = s.xy;
    precise vec2 c = vec2(p) + 0.5;
    bool hit = false;
    for (int i = 0; i < u_count; ++i) {
        vec4 e = u_explosions[i];
        precise float dx = c.x - e.x;
        precise float dy = c.y - e.y;
        precise float d = sqrt(dx * dx + dy * dy);
        if (d < e.w && d > 0.0) {
            precise float f = (1.0 - d / e.w) * e.z;
            precise float ux = dx / d;
            precise float uy = dy / d;
            precise SVEC2 pushed = v + push(f, ux, uy);
            v = clamp_speed(pushed);
            hit = true;
        }
    }
    imageStore(u_state, p, encode(SVEC4(v, s.zw)));
#ifdef REST
    if (hit) imageStore(u_codes_prev, p, uvec4(imageLoad(u_codes_prev, p).r & ~REST_BIT));
#endif
}
