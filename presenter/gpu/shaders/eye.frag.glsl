#version 330
// One eye image from a layer of its texture arrays. Row 0 of every uploaded frame is the image's top
// row and sits at v = 0. With YUV defined the three planes are R8 arrays (chroma maybe subsampled:
// normalised coordinates make any subsampling work) converted with the stream's matrix and range.
uniform sampler2DArray plane0;
uniform sampler2DArray plane1;
uniform sampler2DArray plane2;
uniform float layer;
uniform mat3 yuv_to_rgb;
uniform vec3 yuv_offset;
in vec2 uv;
out vec4 colour;

void main() {
    vec3 at = vec3(uv, layer);
#ifdef YUV
    vec3 yuv = vec3(texture(plane0, at).r, texture(plane1, at).r, texture(plane2, at).r);
    colour = vec4(clamp(yuv_to_rgb * yuv + yuv_offset, 0.0, 1.0), 1.0);
#else
    colour = vec4(texture(plane0, at).rgb, 1.0);
#endif
}
