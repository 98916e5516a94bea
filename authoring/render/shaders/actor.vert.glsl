// (#version and the SKINNING define are prepended by authoring.render.gl: 0 rigid, 1 linear blend,
// 2 dual-quaternion blend.)
// An actor's vertices placed by rows of node_matrices (one texel per column; see
// authoring.render.meshes.node_matrices). A rigid vertex is in its node's frame and takes its node's
// row (in_joints.x): columns 0-3 the world matrix, 4-6 the normal matrix. A skinned vertex is in bind
// space and blends up to four skin-joint rows: columns 0-3 the skin matrix (world_from_joint @
// inverse_bind), 4 and 5 its dual quaternion's real and dual parts (x, y, z, w), 6.x its scale.
// in_color is the vertex's colour in linear light (white where the mesh has none).
in vec3 in_position;
in vec3 in_normal;
in vec2 in_uv;
in vec4 in_joints;
in vec4 in_color;
#if SKINNING > 0
in vec4 in_weights;
#endif

uniform sampler2D node_matrices;
uniform mat4 view;
uniform mat4 projection;

out vec3 v_world;
out vec3 v_normal;
out vec2 v_uv;
out vec3 v_local;
out vec3 v_local_normal;
out vec3 v_color;

mat4 row_matrix(int row) {
    return mat4(texelFetch(node_matrices, ivec2(0, row), 0), texelFetch(node_matrices, ivec2(1, row), 0),
                texelFetch(node_matrices, ivec2(2, row), 0), texelFetch(node_matrices, ivec2(3, row), 0));
}

void main() {
    ivec4 rows = ivec4(in_joints + 0.5);
    vec4 world;
#if SKINNING == 0
    world = row_matrix(rows.x) * vec4(in_position, 1.0);
    mat3 normal_matrix = mat3(
        texelFetch(node_matrices, ivec2(4, rows.x), 0).xyz, texelFetch(node_matrices, ivec2(5, rows.x), 0).xyz,
        texelFetch(node_matrices, ivec2(6, rows.x), 0).xyz);
    v_normal = normal_matrix * in_normal;
#elif SKINNING == 1
    mat4 m = in_weights.x * row_matrix(rows.x) + in_weights.y * row_matrix(rows.y)
           + in_weights.z * row_matrix(rows.z) + in_weights.w * row_matrix(rows.w);
    world = m * vec4(in_position, 1.0);
    // the cofactor matrix transforms normals of any blended (not necessarily rigid) matrix
    mat3 a = mat3(m);
    v_normal = mat3(cross(a[1], a[2]), cross(a[2], a[0]), cross(a[0], a[1])) * in_normal;
#else
    vec4 r0 = texelFetch(node_matrices, ivec2(4, rows.x), 0);
    vec4 real = vec4(0.0);
    vec4 dual = vec4(0.0);
    float scale = 0.0;
    for (int k = 0; k < 4; ++k) {
        float w = in_weights[k];
        vec4 r = texelFetch(node_matrices, ivec2(4, rows[k]), 0);
        w = dot(r, r0) < 0.0 ? -w : w;  // blend on the first joint's hemisphere
        real += w * r;
        dual += w * texelFetch(node_matrices, ivec2(5, rows[k]), 0);
        scale += in_weights[k] * texelFetch(node_matrices, ivec2(6, rows[k]), 0).x;
    }
    float len = length(real);
    real /= len;
    dual /= len;
    vec3 p = scale * in_position;
    p += 2.0 * cross(real.xyz, cross(real.xyz, p) + real.w * p);
    p += 2.0 * (real.w * dual.xyz - dual.w * real.xyz + cross(real.xyz, dual.xyz));
    world = vec4(p, 1.0);
    v_normal = in_normal + 2.0 * cross(real.xyz, cross(real.xyz, in_normal) + real.w * in_normal);
#endif
    v_world = world.xyz;
    v_uv = in_uv;
    v_color = in_color.rgb;
    v_local = in_position;
    v_local_normal = in_normal;
    gl_Position = projection * (view * world);
}
