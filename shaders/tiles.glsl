// Which tiles (one workgroup of LOCAL_X × LOCAL_Y pixels each) the next
// step runs: those with a busy tile (a particle that is not resting, see
// resolve.glsl) in their 3×3 tile neighbourhood in the last pass or the one
// before. Nothing can change in any other tile: a particle moves at most one
// pixel a step, and only a particle that is not resting moves or pushes. The
// second pass of hysteresis leaves both ping-pong buffers of a tile that
// stops running holding the same settled (or empty) content, so skipping
// never changes the result. Writes the indirect dispatch arguments and the
// list; the count is zeroed before this pass.
// (Compiled with LOCAL_X = 64, LOCAL_Y = 1: one invocation per tile.)

uniform ivec2 u_tiles;       // tiles across, down
uniform uint u_generation;   // the stamp the last resolve pass gave busy tiles

layout(std430, binding = 1) readonly buffer Busy { uint busy_tiles[]; };
// 1 where the tile's neighbourhood was busy at the previous listing
layout(std430, binding = 2) buffer Recent { uint recent[]; };
layout(std430, binding = 3) buffer TileArgs { uint groups[3]; uint list[]; };

void main() {
    int i = int(gl_GlobalInvocationID.x);
    if (i >= u_tiles.x * u_tiles.y) return;
    ivec2 t = ivec2(i % u_tiles.x, i / u_tiles.x);
    uint near = 0u;
    for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
            ivec2 q = t + ivec2(dx, dy);
            if (all(greaterThanEqual(q, ivec2(0))) && all(lessThan(q, u_tiles)))
                near |= uint(busy_tiles[q.y * u_tiles.x + q.x] == u_generation);
        }
    }
    bool run = near != 0u || recent[i] != 0u;
    recent[i] = near;
    if (run) list[atomicAdd(groups[0], 1u)] = uint(i);
}
