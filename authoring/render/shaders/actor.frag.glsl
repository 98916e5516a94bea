// (#version and the UNLIT / TEXTURE_MODE defines are prepended by authoring.render.gl: one program per
// combination a scene uses, so no fragment pays for branches it never takes.)
// Lit shading in linear light: Lambert diffuse and a GGX specular lobe (Schlick Fresnel, Smith-Schlick
// geometry) from one directional light, plus an ambient term; "unlit" shows the base colour as it is.
// The target is 8-bit: it stores the square root of linear light (the post pass squares each sample
// before averaging, so edges blend in linear light, and the darks keep their precision).
in vec3 v_world;
in vec3 v_normal;
in vec2 v_uv;
in vec3 v_local;
in vec3 v_local_normal;
in vec3 v_color;  // the vertex colours, linear

uniform vec3 base_linear;
uniform float roughness;
uniform float metallic;
#if TEXTURE_MODE > 0  // 1: the mesh's texture coordinates, 2: triplanar in the node's frame
uniform sampler2D albedo;  // sRGB texture: samples come back linear
uniform float texture_repeat_per_m;
#endif
uniform vec3 camera_position;
uniform vec3 light_direction;  // unit, world, towards the light
uniform float light_intensity;
uniform float ambient;

out vec4 color;

const float PI = 3.14159265358979;

vec3 base_colour() {
    vec3 base = base_linear * v_color;
#if TEXTURE_MODE == 1
    // v counts up from the image's bottom row, which is the texture's first (t = 0)
    return base * texture(albedo, v_uv).rgb;
#elif TEXTURE_MODE == 2
    vec3 w = abs(normalize(v_local_normal));
    w *= w;
    w *= w;
    w /= (w.x + w.y + w.z);
    vec3 p = v_local * texture_repeat_per_m;
    vec3 t = texture(albedo, p.yz).rgb * w.x + texture(albedo, p.xz).rgb * w.y + texture(albedo, p.xy).rgb * w.z;
    return base * t;
#else
    return base;
#endif
}

void main() {
    vec3 base = base_colour();
#if UNLIT
    color = vec4(sqrt(base), 1.0);
#else
    vec3 n = normalize(v_normal);
    if (!gl_FrontFacing) {
        n = -n;
    }
    vec3 v = normalize(camera_position - v_world);
    vec3 l = light_direction;
    vec3 h = normalize(l + v);
    float ndl = max(dot(n, l), 0.0);
    float ndv = max(dot(n, v), 1e-4);
    float ndh = max(dot(n, h), 0.0);
    float vdh = max(dot(v, h), 0.0);
    float a = max(roughness * roughness, 1e-3);
    float a2 = a * a;
    float denom = ndh * ndh * (a2 - 1.0) + 1.0;
    float distribution = a2 / (PI * denom * denom);
    float k = (roughness + 1.0) * (roughness + 1.0) / 8.0;
    float geometry = ndv / (ndv * (1.0 - k) + k) * ndl / (ndl * (1.0 - k) + k);
    vec3 f0 = mix(vec3(0.04), base, metallic);
    float edge = 1.0 - vdh;
    float edge2 = edge * edge;
    vec3 fresnel = f0 + (1.0 - f0) * (edge2 * edge2 * edge);
    vec3 specular = distribution * geometry * fresnel / max(4.0 * ndv * ndl, 1e-4);
    vec3 diffuse = (1.0 - fresnel) * (1.0 - metallic) * base / PI;
    // radiance PI * intensity: a white Lambertian surface facing the light shows `light_intensity`
    vec3 lit = (diffuse + specular) * (PI * light_intensity) * ndl;
    color = vec4(sqrt(lit + ambient * base), 1.0);
#endif
}
