// Pin forces (forces/pin.py), the hold phase: particles held still after every other force.
uniform ivec4 u_pin_color[PIN_COUNT];    // (r, g, b, 1): that colour only; (0, 0, 0, 0): any
uniform ivec4 u_pin_region[PIN_COUNT];

bool pin_hold(ivec2 p, uvec4 c) {
    bool held = false;
    for (int i = 0; i < PIN_COUNT; ++i) {
        ivec4 key = u_pin_color[i];
        held = held || (in_region(p, u_pin_region[i]) && (key.w == 0 || all(equal(ivec3(c.rgb), key.rgb))));
    }
    return held;
}
