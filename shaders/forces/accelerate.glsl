// Accelerate forces (forces/accelerate.py), in configuration order: this step's
// speed increment (as gravity's) and region.
uniform SVEC2 u_accel[ACCEL_COUNT];
uniform ivec4 u_accel_region[ACCEL_COUNT];
