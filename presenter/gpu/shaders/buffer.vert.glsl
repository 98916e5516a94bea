#version 330
// A quad covering the viewport, which is the rectangle `rect_px` of the buffer (x, y from the bottom,
// width, height; whole pixels), drawn as a 4-vertex strip without vertex buffers. Per slot it hands
// on the image's coordinate (buffer.frag.glsl's `rect_uv` of `image_px`, mirrored) and the fixation
// spot's (of `fixation_px`), interpolated: where the viewport is that rectangle, exactly as a quad
// over the rectangle's own viewport interpolated them when each was drawn by itself. Slot 1's are
// at the same place of its own region (buffer.frag.glsl's OTHER_EYE; the same pixel where both
// regions are the whole buffer). With a homography (buffer.frag.glsl's SLOTn_CORNERS) it also hands on
// `warped_q`, `warp` applied to that coordinate: affine in the pixel, so interpolated exactly, and the
// fragment divides it (the identity gives the coordinate itself).
uniform vec4 rect_px;
uniform vec4 region_px[2];
uniform vec4 image_px[2];
uniform vec2 mirror[2];
uniform vec4 fixation_px[2];
uniform mat3 warp[2];
out vec2 image_uv[2];
out vec3 warped_q[2];
out vec2 spot_uv[2];

vec2 rect_uv(vec2 at, vec4 rect, vec2 flip) {
    vec2 uv = (at - rect.xy) / max(rect.zw, vec2(1.0));
    uv.y = 1.0 - uv.y;
    return mix(uv, 1.0 - uv, flip);
}

void main() {
    vec2 corner = vec2(float(gl_VertexID & 1), float((gl_VertexID >> 1) & 1));
    gl_Position = vec4(corner * 2.0 - 1.0, 0.0, 1.0);
    vec2 pixel = rect_px.xy + corner * rect_px.zw;
    for (int slot = 0; slot < 2; slot++) {
        vec2 there = pixel - region_px[0].xy + region_px[slot].xy;
        image_uv[slot] = rect_uv(there, image_px[slot], mirror[slot]);
        warped_q[slot] = warp[slot] * vec3(image_uv[slot], 1.0);
        spot_uv[slot] = rect_uv(there, fixation_px[slot], vec2(0.0));
    }
}
