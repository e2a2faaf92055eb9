// Which tiles (one workgroup of LOCAL_X × LOCAL_Y pixels each) the next
// step runs: those with a particle in their 3×3 tile neighbourhood now, or
// at the start of the previous step. Nothing can happen in any other tile,
// and the extra step of hysteresis leaves every buffer of a tile that stops
// running clean (empty colour in both ping-pong textures, zero state, no
// intent), so skipping never changes the result. Writes the indirect
// dispatch arguments and the list; the count is zeroed before this pass.
// A tile is occupied when the last resolve pass stamped it (resolve.glsl).
// (Compiled with LOCAL_X = 64, LOCAL_Y = 1: one invocation per tile.)

uniform ivec2 u_tiles;       // tiles across, down
uniform uint u_generation;   // the stamp the last resolve pass gave occupied tiles

layout(std430, binding = 1) readonly buffer Occupied { uint occupied_tiles[]; };
layout(std430, binding = 2) buffer Recent { uint recent[]; };  // neighbourhood occupied last step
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
                near |= uint(occupied_tiles[q.y * u_tiles.x + q.x] == u_generation);
        }
    }
    bool run = near != 0u || recent[i] != 0u;
    recent[i] = near;
    if (run) list[atomicAdd(groups[0], 1u)] = uint(i);
}
