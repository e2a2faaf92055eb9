// Vortices (forces/vortex.py), an add phase, in configuration order: within its
// radius of its centre a particle gains swirl·(1 - d/radius) at right angles to
// the line from the centre, and inward·(1 - d/radius) toward it.
uniform vec4 u_vortex[VORTEX_COUNT];          // centre x, y (px), radius (px), swirl gain this step (px/s)
uniform float u_vortex_inward[VORTEX_COUNT];  // inward gain this step (px/s)
uniform ivec4 u_vortex_region[VORTEX_COUNT];  // x0, y0, x1, y1 in px, end exclusive; empty when it does not act

SVEC2 vortex_add(ivec2 p, uvec4 c, SVEC2 v) {
    for (int i = 0; i < VORTEX_COUNT; ++i) {
        vec4 q = u_vortex[i];
        if (!in_region(p, u_vortex_region[i])) continue;
        precise vec2 d = (vec2(p) + 0.5) - q.xy;
        precise float dist = sqrt(d.x * d.x + d.y * d.y);
        if (!(dist < q.z && dist > 0.0)) continue;
        precise float fall = 1.0 - dist / q.z;
        precise vec2 u = vec2(d.x / dist, d.y / dist);
        float inward = u_vortex_inward[i];
        precise vec2 a = vec2((u.y * q.w - u.x * inward) * fall, (-u.x * q.w - u.y * inward) * fall);
        precise SVEC2 with_vortex = v + as_speed(a);
        v = with_vortex;
    }
    return v;
}
