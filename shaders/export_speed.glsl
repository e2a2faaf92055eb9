// Export pass, run only when a speed map is read: speed in px/s as RG32F
// (SPEED_COLOR undefined) or in the original's colour encoding as RGBA8
// (SPEED_COLOR defined), so the readback is one copy of exactly what a
// message carries.

layout(binding = B_STATE, STATE_FMT) readonly uniform STATE_IMG u_state;
#ifdef SPEED_COLOR
layout(binding = B_OUT, rgba8ui) writeonly uniform uimage2D u_out;
#else
layout(binding = B_OUT, rg32f) writeonly uniform image2D u_out;
#endif

uniform float u_max_speed;

void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    if (!inside(p)) return;
#ifdef PRECISION_RGBA8
    vec2 v = vec2(decode(imageLoad(u_state, p)).xy) * (u_max_speed / float(SPEED_CODE_MAX));
#else
    vec2 v = decode(imageLoad(u_state, p)).xy;
#endif
#ifdef SPEED_COLOR
    vec2 rg = clamp(roundEven((0.5 + v / (2.0 * u_max_speed)) * 255.0), 0.0, 255.0);
    imageStore(u_out, p, uvec4(uvec2(rg), 0u, 255u));
#else
    imageStore(u_out, p, vec4(v, 0.0, 0.0));
#endif
}
