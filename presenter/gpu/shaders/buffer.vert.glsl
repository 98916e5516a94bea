#version 330
// A quad covering the viewport, which is the rectangle `rect_px` of the buffer (x, y from the bottom,
// width, height; whole pixels), drawn as a 4-vertex strip without vertex buffers. `image_uv` is
// each slot's image coordinate (buffer.frag.glsl's rect_uv of its `image_px`), made here and
// interpolated: where the viewport is the image's rectangle, exactly as a quad over the image's own
// viewport interpolates it.
uniform vec4 rect_px;
uniform vec4 image_px[2];
uniform vec2 mirror[2];
out vec2 image_uv[2];

void main() {
    vec2 corner = vec2(float(gl_VertexID & 1), float((gl_VertexID >> 1) & 1));
    gl_Position = vec4(corner * 2.0 - 1.0, 0.0, 1.0);
    vec2 pixel = rect_px.xy + corner * rect_px.zw;
    for (int slot = 0; slot < 2; slot++) {
        vec2 uv = (pixel - image_px[slot].xy) / max(image_px[slot].zw, vec2(1.0));
        uv.y = 1.0 - uv.y;
        image_uv[slot] = mix(uv, 1.0 - uv, mirror[slot]);
    }
}
