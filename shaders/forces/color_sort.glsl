// Colour sort (forces/color_sort.py), a set force: speed min(strength, distance)
// toward ((1 - r)·W, (1 - g)·H), with an optional sideways jitter.
uniform float u_sort_strength;   // px/s
uniform ivec4 u_sort_region;     // x0, y0, x1, y1 in px, end exclusive; empty when it does not act
uniform float u_sort_jitter;     // sideways share of the pull

SVEC2 color_sort_set(ivec2 p, uvec4 c, SVEC2 v) {
    if (!in_region(p, u_sort_region)) return v;
    precise vec2 target = (vec2(1.0) - vec2(c.rg) / 255.0) * vec2(u_size);
    precise vec2 d = target - (vec2(p) + 0.5);
    precise float dist = sqrt(d.x * d.x + d.y * d.y);
    if (dist == 0.0) return SVEC2(0);
    precise float pull = min(u_sort_strength, dist);
    precise vec2 toward = vec2(d.x / dist * pull, d.y / dist * pull);
#ifdef SORT_JITTER
    // a sideways component, to one side or the other by a coin
    precise float side = float(pixel_coin(p) * 2 - 1) * u_sort_jitter;
    precise vec2 turned = vec2(toward.x + -toward.y * side, toward.y + toward.x * side);
    toward = turned;
#endif
    return as_speed(toward);
}
