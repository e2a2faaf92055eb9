// Which tiles (one workgroup of LOCAL_X × LOCAL_Y pixels each) the next
// step runs: those with a particle in their 3×3 tile neighbourhood now, or
// at the start of the previous step. Nothing can happen in any other tile,
// and the extra step of hysteresis leaves every buffer of a tile that stops
// running clean (zero state in both ping-pong textures, no intent; stale
// colours are masked by the occupancy), so skipping never changes the result. Writes the indirect
// dispatch arguments and the list; the count is zeroed before this pass.
// A tile is occupied when the last resolve pass stamped it (resolve.glsl).
// The two intent buffers alternate with the fused passes irregularly, so a
// tile that stops running has its intent codes zeroed in both here: whatever
// pass reads them when it runs again finds it empty.
// (Compiled with LOCAL_X = 64, LOCAL_Y = 1: one invocation per tile.)

uniform ivec2 u_tiles;       // tiles across, down
uniform uint u_generation;   // the stamp the last resolve pass gave occupied tiles

layout(std430, binding = 1) readonly buffer Occupied { uint occupied_tiles[]; };
// bit 0: neighbourhood occupied at the previous step; bit 1: ran at the previous step
layout(std430, binding = 2) buffer Recent { uint recent[]; };
layout(binding = 0, r8ui) writeonly uniform uimage2D u_intent0;
layout(binding = 1, r8ui) writeonly uniform uimage2D u_intent1;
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
    uint before = recent[i];
    bool run = near != 0u || (before & 1u) != 0u;
    recent[i] = near | (run ? 2u : 0u);
    if (run) list[atomicAdd(groups[0], 1u)] = uint(i);
    // a tile that just stopped: clear its codes. The trip count is per lane, so
    // (llvmpipe running every path under a mask) the loop costs nothing unless
    // some tile of the batch needs it.
    int rows = (!run && (before & 2u) != 0u) ? TILE_Y : 0;
    ivec2 origin = t * ivec2(TILE_X, TILE_Y);
    for (int y = 0; y < rows; ++y) {
        for (int x = 0; x < TILE_X; ++x) {
            imageStore(u_intent0, origin + ivec2(x, y), uvec4(0u));
            imageStore(u_intent1, origin + ivec2(x, y), uvec4(0u));
        }
    }
}
