// Which tiles (one workgroup of LOCAL_X × LOCAL_Y pixels each) the next
// step runs. Nothing can change in a tile unless a particle that is not
// resting is in it or within a pixel of it (a particle moves at most one
// pixel a step, and only one that is not resting moves, pushes or takes
// away a support). So a tile runs when the last pass stamped it busy (see
// resolve.glsl), or when a busy neighbour tile has such a particle on the
// ring of pixels around this tile, in the codes of the last step or of the
// next: the ring is read only for tiles next to a busy one. A tile also runs
// for one pass after it last did for either reason, which leaves both
// ping-pong buffers holding the same settled (or empty) content, so skipping
// never changes the result. And a pass whose forces hold a nonzero uniform
// force runs every tile that ran since the last such pass: in a step with a
// zero increment (8-bit steps between carried codes) sand rests that no
// support holds, which only a uniform force shows (cpu/cells.py's
// held_still). Writes the indirect dispatch arguments and the list (each tile
// as x | y << 16); the count is zeroed before this pass.
// (Compiled with LOCAL_X = 64, LOCAL_Y = 1: one invocation per tile.)

uniform ivec2 u_tiles;       // tiles across, down
uniform uint u_generation;   // the stamp the last resolve pass gave busy tiles

layout(std430, binding = B_BUSY) readonly buffer Busy { uint busy_tiles[]; };
// 1 where the tile ran for a reason at the previous listing
layout(std430, binding = B_RECENT) buffer Recent { uint recent[]; };
layout(std430, binding = B_TILE_ARGS) buffer TileArgs { uint groups[3]; uint list[]; };
// 1 where the tile ran since the last pass with a nonzero uniform force
layout(std430, binding = B_HELD) buffer Held { uint held[]; };
uniform bool u_uniform;      // this pass applies a nonzero uniform force
layout(binding = B_CODES, r8ui) readonly uniform uimage2D u_codes;        // for the next step
layout(binding = B_CODES_LAST, r8ui) readonly uniform uimage2D u_codes_last;   // of the last step

bool busy_tile(ivec2 q) {
    return all(greaterThanEqual(q, ivec2(0))) && all(lessThan(q, u_tiles))
        && busy_tiles[q.y * u_tiles.x + q.x] == u_generation;
}

// a particle that is not resting (off the canvas: code 0, nothing)
bool unsettled(uint code) { return code != 0u && (code & REST_BIT) == 0u; }
bool unsettled_at(ivec2 q) { return unsettled(imageLoad(u_codes, q).r) || unsettled(imageLoad(u_codes_last, q).r); }

#ifdef REACH_TILES
// A step that reads farther than a pixel (settling.reach: the angle of repose) runs a tile when any
// tile within u_reach_tiles (across, down) was stamped busy by either of the last two resolve passes:
// a particle unsettled in the codes of the last step or of the next within the reach, as the ring
// finds it below. (A uniform: under gravity off the grid's axes a step may read farther,
// settling.reach_along.)
uniform ivec2 u_reach_tiles;

bool busy_lately(ivec2 q) {
    return all(greaterThanEqual(q, ivec2(0))) && all(lessThan(q, u_tiles))
        && u_generation - busy_tiles[q.y * u_tiles.x + q.x] <= 1u;
}

bool near_busy(ivec2 t) {
    bool near = false;
    for (int dy = -u_reach_tiles.y; dy <= u_reach_tiles.y; ++dy)
        for (int dx = -u_reach_tiles.x; dx <= u_reach_tiles.x; ++dx) near = near || busy_lately(t + ivec2(dx, dy));
    return near;
}
#endif

void main() {
    int i = int(gl_GlobalInvocationID.x);
    if (i >= u_tiles.x * u_tiles.y) return;
    ivec2 t = ivec2(i % u_tiles.x, i / u_tiles.x);
#ifdef REACH_TILES
    bool reason = near_busy(t);
#else
    bool busy = busy_tile(t);
    bool near = false;
    for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) near = near || busy_tile(t + ivec2(dx, dy));
    // the ring around the tile, clockwise from its top-left corner; the trip
    // count is per lane, so (llvmpipe running every path under a mask) it
    // costs nothing unless some tile of the batch needs it
    ivec2 lo = t * ivec2(TILE_X, TILE_Y) - 1;
    ivec2 size = ivec2(TILE_X, TILE_Y) + 1;
    int ring = (!busy && near) ? 2 * (size.x + size.y) : 0;
    bool edge = false;
    for (int k = 0; k < ring; ++k) {
        ivec2 q = k < size.x ? lo + ivec2(k, 0)
                : k < size.x + size.y ? lo + ivec2(size.x, k - size.x)
                : k < 2 * size.x + size.y ? lo + ivec2(2 * size.x + size.y - k, size.y)
                : lo + ivec2(0, 2 * (size.x + size.y) - k);
        edge = edge || unsettled_at(q);
    }
    bool reason = busy || edge;
#endif
    bool run = reason || recent[i] != 0u || (u_uniform && held[i] != 0u);
    recent[i] = uint(reason);
    held[i] = u_uniform ? 0u : uint(held[i] != 0u || run);
    if (run) list[atomicAdd(groups[0], 1u)] = uint(t.x) | uint(t.y) << 16;
}
