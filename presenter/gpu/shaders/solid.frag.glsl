#version 330
// A flat colour over the viewport: photodiode patch, sync mark, or (disc = 1) the fixation spot of a
// split layout's eye, the disc inscribed in the viewport.
uniform vec3 colour;
uniform int disc;
in vec2 uv;
out vec4 frag;

void main() {
    if (disc == 1 && length(uv - vec2(0.5)) > 0.5) {
        discard;
    }
    frag = vec4(colour, 1.0);
}
