// Accelerate forces (forces/accelerate.py), an add phase, in configuration order:
// this step's speed increment (as gravity's) and region.
uniform SVEC2 u_accel[ACCEL_COUNT];
uniform ivec4 u_accel_region[ACCEL_COUNT];

SVEC2 accelerate_add(ivec2 p, uvec4 c, SVEC2 v) {
    for (int i = 0; i < ACCEL_COUNT; ++i) {
        if (in_region(p, u_accel_region[i])) v = v + u_accel[i];
    }
    return v;
}
