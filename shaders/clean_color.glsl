// Before a colour readback: zero the stale colour a particle left behind
// (resolve.glsl keeps one colour texture and the occupancy in the intent
// codes). In place; each pixel touches only itself.

layout(binding = 0, rgba8ui) uniform uimage2D u_color;
layout(binding = 1, r8ui) readonly uniform uimage2D u_occupancy;

void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    if (inside(p) && imageLoad(u_occupancy, p).r == 0u) imageStore(u_color, p, uvec4(0u));
}
