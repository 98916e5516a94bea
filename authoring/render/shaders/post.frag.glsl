// (#version and the SAMPLES / USE_MAP / BACKGROUND defines are prepended by authoring.render.gl)
// Both eyes side by side in the output: each pixel takes its eye's drawing (the average of its samples,
// squared back to linear light; or, with lens distortion, the resolved undistorted drawing sampled
// where the map says), lays it over the background in linear light and writes sRGB. Output row 0 is
// the image's top row.
#if USE_MAP
uniform sampler2D drawing;
uniform sampler2D distortion_map;  // (2W, H) RG32F: drawing pixel (u, v) of each output pixel, top-left origin
#elif SAMPLES > 1
uniform sampler2DMS drawing;
#else
uniform sampler2D drawing;
#endif
uniform ivec2 eye_size;
uniform ivec2 region_origin[2];  // each eye's drawing in the drawing texture (x, y of its bottom-left)
uniform int region_height[2];
#if BACKGROUND
uniform sampler2D background;  // (2W, H) sRGB texture, row 0 the image's top row
#else
uniform vec3 background_linear;
#endif

out vec4 color;

void main() {
    ivec2 q = ivec2(gl_FragCoord.xy);
    int eye = q.x >= eye_size.x ? 1 : 0;
    int u = q.x - eye * eye_size.x;
    int v = q.y;
#if USE_MAP
    vec2 m = texelFetch(distortion_map, q, 0).xy;
    vec2 p = vec2(float(region_origin[eye].x) + m.x + 0.5, float(region_origin[eye].y + region_height[eye] - 1) - m.y + 0.5);
    vec4 c = texture(drawing, p / vec2(textureSize(drawing, 0)));
#else
    ivec2 p = ivec2(region_origin[eye].x + u, region_origin[eye].y + region_height[eye] - 1 - v);
    vec4 c = vec4(0.0);
    for (int i = 0; i < SAMPLES; ++i) {
        vec4 s = texelFetch(drawing, p, i);
        c += vec4(s.rgb * s.rgb, s.a);
    }
    c /= float(SAMPLES);
#endif
#if BACKGROUND
    vec3 behind = texelFetch(background, q, 0).rgb;
#else
    vec3 behind = background_linear;
#endif
    color = vec4(clamp(c.rgb + (1.0 - c.a) * behind, 0.0, 1.0), 1.0);
}
