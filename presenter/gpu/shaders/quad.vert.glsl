#version 330
// A quad covering the viewport, drawn as a 4-vertex triangle strip without vertex buffers.
// uv = (0, 0) at the viewport's top-left.
out vec2 uv;

void main() {
    vec2 corner = vec2(float(gl_VertexID & 1), float((gl_VertexID >> 1) & 1));
    gl_Position = vec4(corner * 2.0 - 1.0, 0.0, 1.0);
    uv = vec2(corner.x, 1.0 - corner.y);
}
