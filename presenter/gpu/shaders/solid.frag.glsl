#version 330
// A flat colour over the viewport: the photodiode patch and the sync mark.
uniform vec3 colour;
out vec4 frag;

void main() {
    frag = vec4(colour, 1.0);
}
