// Shifting the canvas: the whole state moves by u_offset pixels, and what
// leaves one side re-enters on the other (as in the original). Runs between
// steps on the finished state; reads colour, state and occupancy, writes
// their other buffers (colour: a fresh texture that replaces the old one).

layout(binding = B_COLOR, rgba8ui) readonly uniform uimage2D u_color;
layout(binding = B_STATE, STATE_FMT) readonly uniform STATE_IMG u_state;
layout(binding = B_OCCUPANCY, r8ui) readonly uniform uimage2D u_occupancy;
layout(binding = B_COLOR_OUT, rgba8ui) writeonly uniform uimage2D u_color_out;
layout(binding = B_STATE_OUT, STATE_FMT) writeonly uniform STATE_IMG u_state_out;
layout(binding = B_OCCUPANCY_OUT, r8ui) writeonly uniform uimage2D u_occupancy_out;

uniform ivec2 u_offset;   // in [0, size): the shift, wrapped

void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    if (!inside(p)) return;
    ivec2 from = (p - u_offset + u_size) % u_size;
    imageStore(u_color_out, p, imageLoad(u_color, from));
    imageStore(u_state_out, p, imageLoad(u_state, from));
    imageStore(u_occupancy_out, p, imageLoad(u_occupancy, from));
}
