#version 330
// One physical buffer in one pass (presenter/gpu/compositor.py): every pixel gets the picture of the
// displayed eye(s) it shows, sampled from the resident planes, and nothing else is drawn but the
// buffer-space overlays (photodiode patch, sync mark) after it.
//
// Two eye slots, each one displayed eye's picture at a buffer pixel (`picture`): background, its
// image (YUV -> RGB or RGB, letterboxed, scaled, offset and mirrored: the rectangle `image_px` it is
// drawn in, `mirror` flipping it there), its tag (TAG) and, in the combined layouts, its fixation
// spot. The compositor draws only inside the eye's region; every test costs, as llvmpipe runs it for
// every pixel, so the split layouts draw only their eye's image (the background is the buffer's
// clear colour) and its spot after the pass, as a flat disc.
// Rectangles are GL window coordinates (x, y from the bottom, width, height), whole pixels.
//
// Layouts (one defined):
//   SPLIT         slot 0 is the eye whose image is drawn (side-by-side, top-bottom, one eye per buffer,
//                 mono), over no more than that image; slot 1 is the other displayed eye (sampled
//                 only where `calibrated` needs it).
//   ROWS, COLUMNS, CHECKERBOARD   slot 0 is the left eye, slot 1 the right; a pixel shows the left
//                 eye where its row (counted from the top) / column / row + column has `left_parity`.
//   ANAGLYPH      out = clamp(left_matrix * left + right_matrix * right).
// SLOT0_YUV / SLOT1_YUV: that slot's planes are Y, U, V (else plane 0 is RGB).
// SLOT0_CORNERS / SLOT1_CORNERS, SLOT0_MESH / SLOT1_MESH: that slot's eye has a geometry
// (presenter/gpu/warp.py): the image coordinate of a pixel is the homography `warp` of `image_uv`
// (buffer.vert.glsl's `warped_q`, divided per fragment: exact), or the slot's mesh map at the pixel
// (texelFetch); outside
// [0, 1]^2 the picture is background, and the tag (at the image's top-left, `tag_share` of it) is
// warped with the image. Filtering is the planes' sampler's: bilinear, so magnified images are
// smooth and images shrunk to less than half their size alias (no mipmaps).
//
// `calibrated(display_eye, own, other)` is the display calibration (presenter/gpu/calibration.py):
// it gets the eye's own picture and the other eye's at the same place of the other eye's view (its
// region; with a geometry, through the other eye's own warp). The combined layouts have both
// already; SPLIT samples slot 1 at that place only with OTHER_EYE.
//   CALIBRATED    colour per eye: linear light (target_gamma), colour_matrix (matrix · gain), then the
//                 display's transfer inverted (inverse_gamma, or with RESPONSE the measured table).
//                 The compositor clears to the corrected background and draws flat spots corrected.
//   CROSSTALK     (with CALIBRATED) the 2x2 leak inverted in linear light, black raised to the floor;
//                 SPLIT then draws where either eye's picture is not background, its spot included.
//   SEPARABLE     (with CALIBRATED, without CROSSTALK and RESPONSE, where every colour_matrix is diagonal)
//                 the same per channel in one power: min(1, code_scale * own^code_power), with
//                 code_scale = gain^(1/gamma) and code_power = target_gamma / gamma; SEPARABLE_LINEAR
//                 where every code_power is 1 (gains alone): min(1, code_scale * own).
//   RESPONSE      some eye's transfer is a measured table: every eye's inverse is read from
//                 `response` (a row per eye and channel, RESPONSE_ENTRIES - 1 cells: inverse_table.py).
// Without CALIBRATED `calibrated` returns `own`: the pass costs what it did before calibration.
// BACKGROUNDS (ROWS, COLUMNS, CHECKERBOARD): no pictures, each pixel the flat `backgrounds` colour of
// the eye it shows: the eyes' corrected backgrounds where they differ, drawn before the pass.
uniform sampler2DArray slot0_plane0;
uniform sampler2DArray slot0_plane1;
uniform sampler2DArray slot0_plane2;
uniform sampler2DArray slot1_plane0;
uniform sampler2DArray slot1_plane1;
uniform sampler2DArray slot1_plane2;
uniform sampler2DArray slot0_tag;
uniform sampler2DArray slot1_tag;
uniform sampler2D slot0_mesh;
uniform sampler2D slot1_mesh;

uniform vec4 region_px[2];       // the eye's region: its picture is background outside it
uniform vec4 image_px[2];        // where its image is drawn (empty: no image this refresh)
uniform vec2 mirror[2];          // 0 or 1 per axis: the image (and tag) flipped in `image_px`
uniform float layer[2];          // the frame's layer in the slot's texture arrays
uniform mat3 yuv_to_rgb[2];
uniform vec3 yuv_offset[2];
uniform vec4 tag_px[2];          // the tag box (TAG)
uniform vec2 tag_share[2];       // with a geometry: the tag's share of the image's width and height
uniform vec4 fixation_px[2];     // the fixation spot's bounding square (empty: none)
uniform float fixation_level[2];
uniform int display_eye[2];      // 0 left, 1 right
uniform vec3 background;
uniform int buffer_height;
uniform int left_parity;
uniform mat3 left_matrix;
uniform mat3 right_matrix;
uniform vec3 backgrounds[2];     // BACKGROUNDS: per display eye
#ifdef CALIBRATED
uniform float target_gamma[2];   // per display eye (0 left, 1 right)
uniform mat3 colour_matrix[2];
uniform vec3 inverse_gamma[2];
uniform vec3 crosstalk[2];
uniform vec3 crosstalk_floor[2];
uniform sampler2D response;
uniform vec3 code_scale[2];      // SEPARABLE, SEPARABLE_LINEAR
uniform vec3 code_power[2];      // SEPARABLE
#endif
in vec2 image_uv[2];         // rect_uv of image_px and of fixation_px, interpolated (buffer.vert.glsl)
in vec3 warped_q[2];         // SLOTn_CORNERS: `warp` (image_uv -> the image coordinate shown there) of image_uv
in vec2 spot_uv[2];
out vec4 frag;

#ifdef SLOT0_YUV
const bool slot0_yuv = true;
#else
const bool slot0_yuv = false;
#endif
#ifdef SLOT1_YUV
const bool slot1_yuv = true;
#else
const bool slot1_yuv = false;
#endif
// a slot's geometry: 0 none, 1 corners, 2 mesh
#if defined(SLOT0_CORNERS)
const int slot0_warp = 1;
#elif defined(SLOT0_MESH)
const int slot0_warp = 2;
#else
const int slot0_warp = 0;
#endif
#if defined(SLOT1_CORNERS)
const int slot1_warp = 1;
#elif defined(SLOT1_MESH)
const int slot1_warp = 2;
#else
const int slot1_warp = 0;
#endif

bool inside(vec2 at, vec4 rect) {
    return all(greaterThanEqual(at, rect.xy)) && all(lessThan(at, rect.xy + rect.zw));
}

// (0, 0) at the rectangle's top-left, (1, 1) at its bottom-right, flipped per axis by `flip`
vec2 rect_uv(vec2 at, vec4 rect, vec2 flip) {
    vec2 uv = (at - rect.xy) / max(rect.zw, vec2(1.0));
    uv.y = 1.0 - uv.y;
    return mix(uv, 1.0 - uv, flip);
}

// The image coordinate shown at `at` by a slot with geometry `kind` (see the top).
vec2 shown_uv(int slot, vec2 at, int kind, sampler2D mesh) {
    if (kind == 1) {
        return warped_q[slot].xy / warped_q[slot].z;
    }
    if (kind == 2) {
        return texelFetch(mesh, ivec2(at - region_px[slot].xy), 0).rg;
    }
    return image_uv[slot];
}

// `whole`: the rectangle drawn lies inside the slot's image (the split layouts' own eye, whose spot
// is drawn after the pass), so the image needs no test and the spot is not here; `kind`: its geometry.
vec3 picture(int slot, vec2 at, bool yuv, bool whole, int kind, sampler2DArray plane0, sampler2DArray plane1,
             sampler2DArray plane2, sampler2DArray tag, sampler2D mesh) {
    vec2 uv = shown_uv(slot, at, kind, mesh);
    bool on_image = all(bvec4(greaterThanEqual(uv, vec2(0.0)), lessThanEqual(uv, vec2(1.0))));
    vec3 where = vec3(uv, layer[slot]);
    vec3 colour;
    if (yuv) {  // constants, these: the compiler keeps one side (llvmpipe would run both of a real branch)
        vec3 code = vec3(texture(plane0, where).r, texture(plane1, where).r, texture(plane2, where).r);
        colour = clamp(yuv_to_rgb[slot] * code + yuv_offset[slot], 0.0, 1.0);
    } else {
        colour = texture(plane0, where).rgb;
    }
    if (kind != 0) {
        colour = on_image ? colour : background;
    } else if (!whole) {
        colour = inside(at, image_px[slot]) ? colour : background;
    }
#ifdef TAG
    if (kind != 0) {
        vec3 tagged = texture(tag, vec3(uv / max(tag_share[slot], vec2(1e-6)), 0.0)).rgb;
        colour = on_image && all(lessThan(uv, tag_share[slot])) ? tagged : colour;
    } else {
        vec3 tagged = texture(tag, vec3(rect_uv(at, tag_px[slot], mirror[slot]), 0.0)).rgb;
        colour = inside(at, tag_px[slot]) ? tagged : colour;
    }
#endif
    if (!whole) {
        // the disc inscribed in the spot's square (none where that is empty)
        bool on_spot = all(bvec2(fixation_px[slot].z > 0.0, length(spot_uv[slot] - vec2(0.5)) <= 0.5));
        colour = on_spot ? vec3(fixation_level[slot]) : colour;
    }
    return colour;
}

vec3 slot0(vec2 at, bool whole) {
    return picture(0, at, slot0_yuv, whole, slot0_warp, slot0_plane0, slot0_plane1, slot0_plane2, slot0_tag,
                   slot0_mesh);
}

vec3 slot1(vec2 at) {
    return picture(1, at, slot1_yuv, false, slot1_warp, slot1_plane0, slot1_plane1, slot1_plane2, slot1_tag,
                   slot1_mesh);
}

#ifdef CALIBRATED
vec3 linear_light(int eye, vec3 v) {
    return colour_matrix[eye] * pow(v, vec3(target_gamma[eye]));
}

#ifdef RESPONSE
// The code at u = sqrt(sqrt(x)) from row `row` (eye * 3 + channel) of `response`: its cell's texel is
// (code at the start, t of the bend, code at the bend, code at the end), linear on either side.
float table_code(int row, float u) {
    float position = u * float(RESPONSE_ENTRIES - 1);
    int i = min(int(position), RESPONSE_ENTRIES - 2);
    float t = position - float(i);
    vec4 cell = texelFetch(response, ivec2(i, row), 0);
    return t < cell.y ? mix(cell.x, cell.z, t / cell.y) : mix(cell.z, cell.w, (t - cell.y) / max(1.0 - cell.y, 1e-30));
}
#endif

// linear light -> the code the eye's display shows it with
vec3 display_code(int eye, vec3 light) {
    vec3 x = clamp(light, 0.0, 1.0);
#ifdef RESPONSE
    vec3 u = sqrt(sqrt(x));
    return vec3(table_code(3 * eye, u.r), table_code(3 * eye + 1, u.g), table_code(3 * eye + 2, u.b));
#else
    return pow(x, inverse_gamma[eye]);
#endif
}
#endif

// The display calibration (see the top): the code to show so that the eye sees `own` as authored.
vec3 calibrated(int eye, vec3 own, vec3 other) {
#if defined(SEPARABLE_LINEAR)
    return min(code_scale[eye] * own, 1.0);
#elif defined(SEPARABLE)
    return min(code_scale[eye] * pow(own, code_power[eye]), 1.0);
#elif defined(CALIBRATED)
    vec3 light = linear_light(eye, own);
#ifdef CROSSTALK
    int other_eye = 1 - eye;
    vec3 wanted = crosstalk_floor[eye] + (1.0 - crosstalk_floor[eye]) * light;
    vec3 leaking = crosstalk_floor[other_eye] + (1.0 - crosstalk_floor[other_eye]) * linear_light(other_eye, other);
    light = (wanted - crosstalk[eye] * leaking) / (1.0 - crosstalk[eye] * crosstalk[other_eye]);
#endif
    return display_code(eye, light);
#else
    return own;
#endif
}

void main() {
    vec2 at = gl_FragCoord.xy;
#ifdef SPLIT
#ifdef OTHER_EYE
    vec3 own = slot0(at, false);  // drawn where either eye's picture is not background: spot included
#else
    vec3 own = slot0(at, true);
#endif
#ifdef OTHER_EYE
    vec2 there = at - region_px[0].xy + region_px[1].xy;  // the same place of the other eye's view
    vec3 other = inside(there, region_px[1]) ? slot1(there) : background;
#else
    vec3 other = own;
#endif
    frag = vec4(calibrated(display_eye[0], own, other), 1.0);
#else
    ivec2 pixel = ivec2(at);
    int row_from_top = buffer_height - 1 - pixel.y;
#if defined(ROWS) || defined(COLUMNS) || defined(CHECKERBOARD)
#if defined(ROWS)
    bool shows_left = row_from_top % 2 == left_parity;
#elif defined(COLUMNS)
    bool shows_left = pixel.x % 2 == left_parity;
#else
    bool shows_left = (row_from_top + pixel.x) % 2 == left_parity;
#endif
#ifdef BACKGROUNDS
    frag = vec4(shows_left ? backgrounds[0] : backgrounds[1], 1.0);
#else
    vec3 left_picture = slot0(at, false);
    vec3 right_picture = slot1(at);
    // only the eye this pixel shows is calibrated
    vec3 own = shows_left ? left_picture : right_picture;
    vec3 other = shows_left ? right_picture : left_picture;
    frag = vec4(calibrated(shows_left ? 0 : 1, own, other), 1.0);
#endif
#else
    vec3 left_picture = slot0(at, false);
    vec3 right_picture = slot1(at);
    vec3 left = calibrated(0, left_picture, right_picture);
    vec3 right = calibrated(1, right_picture, left_picture);
    frag = vec4(clamp(left_matrix * left + right_matrix * right, 0.0, 1.0), 1.0);
#endif
#endif
}
