/* C tests of the renderer through include/fragtex.h (fragtex_scene_*,
 * fragtex_render*, fragtex_image_write).
 * Usage: test_render FIXTURE_DIR SCENES_DIR
 *   FIXTURE_DIR holds junk.png (written by ffi/tests/c_tests.rs) and takes
 *   the images written here; SCENES_DIR is examples/scenes.
 * Prints "N passed, N failed". */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <stddef.h>
#include <string.h>

#include "fragtex.h"
#include "check.h"

static const char *fixtures = ".";
static const char *scenes = "examples/scenes";
static char path_buf[4096];

static const char *in_dir(const char *dir, const char *name) {
    snprintf(path_buf, sizeof path_buf, "%s/%s", dir, name);
    return path_buf;
}

static FragtexScene *load(const char *name) {
    FragtexScene *s = NULL;
    CHECK_STATUS(fragtex_scene_from_file(in_dir(scenes, name), &s), FRAGTEX_OK);
    CHECK(s != NULL);
    return s;
}

static void stats_init(FragtexRenderStats *st) {
    memset(st, 0xAB, sizeof *st); /* garbage the library must overwrite */
    st->struct_size = sizeof *st;
}

/* A render of `o` (a 16 x 9 corner grid) into stats of an older version,
 * `size` bytes long: that prefix is filled, the memory past it untouched. */
static void older_stats(FragtexScene *s, const FragtexRenderOptions *o, float *px, size_t n,
                        size_t size) {
    FragtexRenderStats st;
    const unsigned char *tail = (const unsigned char *)&st + size;
    size_t k, untouched = 1;
    memset(&st, 0xAB, sizeof st);
    st.struct_size = (uint32_t)size;
    CHECK_STATUS(fragtex_render(s, o, px, n, &st), FRAGTEX_OK);
    CHECK(st.struct_size == size && st.rays_corner == 17 * 9 && st.triangles == 0);
    for (k = 0; k < sizeof st - size; k++)
        if (tail[k] != 0xAB) untouched = 0;
    CHECK(untouched);
}

/* Every float finite and in [0, 1] (unlit scenes: filtered texture values). */
static int all_in_unit(const float *px, size_t n) {
    size_t i;
    for (i = 0; i < n; i++)
        if (!isfinite(px[i]) || px[i] < 0.0f || px[i] > 1.0f) return 0;
    return 1;
}

static void test_load_errors(void) {
    FragtexScene *s = (FragtexScene *)&s; /* must be reset to NULL */
    CHECK(fragtex_has_render() == 1);
    CHECK_STATUS(fragtex_scene_from_file(NULL, &s), FRAGTEX_ERR_NULL_POINTER);
    CHECK(s == NULL);
    CHECK_STATUS(fragtex_scene_from_file(in_dir(scenes, "horizon.usda"), NULL),
                 FRAGTEX_ERR_NULL_POINTER);
    s = (FragtexScene *)&s;
    CHECK_STATUS(fragtex_scene_from_file(in_dir(fixtures, "no-such-scene.usda"), &s), FRAGTEX_ERR_IO);
    CHECK(s == NULL);
    CHECK(strstr(fragtex_last_error(), "no-such-scene.usda") != NULL);
    CHECK_STATUS(fragtex_scene_from_file(in_dir(fixtures, "junk.png"), &s), FRAGTEX_ERR_DECODE);
    CHECK(s == NULL);
    CHECK(strlen(fragtex_last_error()) > 0);
    fragtex_scene_free(NULL); /* no-op */
}

static void test_options(void) {
    FragtexRenderOptions o;
    uint32_t w = 0, h = 0, n = 99;
    const char *msg = "x";
    FragtexScene *s = load("horizon.usda");
    CHECK_STATUS(fragtex_render_options_default(NULL), FRAGTEX_ERR_NULL_POINTER);
    CHECK_STATUS(fragtex_render_options_default(&o), FRAGTEX_OK);
    CHECK(o.struct_size == sizeof o);
    CHECK(o.width == 0 && o.height == 0 && o.filter == FRAGTEX_RENDER_FILTER_FRAGMENT);
    /* the horizon scene asks for 512 x 384 (shared/docs/horizon.md) */
    CHECK_STATUS(fragtex_scene_image_size(s, &w, &h), FRAGTEX_OK);
    CHECK(w == 512 && h == 384);
    CHECK_STATUS(fragtex_scene_image_size(NULL, &w, &h), FRAGTEX_ERR_NULL_POINTER);
    CHECK_STATUS(fragtex_scene_image_size(s, &w, NULL), FRAGTEX_ERR_NULL_POINTER);
    CHECK_STATUS(fragtex_render_output_size(s, NULL, &w, &h), FRAGTEX_OK);
    CHECK(w == 512 && h == 384);
    o.width = 100; /* height from the scene's aspect */
    CHECK_STATUS(fragtex_render_output_size(s, &o, &w, &h), FRAGTEX_OK);
    CHECK(w == 100 && h == 75);
    o.region_x0 = 10; o.region_y0 = 20; o.region_x1 = 30; o.region_y1 = 25;
    CHECK_STATUS(fragtex_render_output_size(s, &o, &w, &h), FRAGTEX_OK);
    CHECK(w == 20 && h == 5);
    o.region_x1 = 101; /* outside the 100-wide image */
    CHECK_STATUS(fragtex_render_output_size(s, &o, &w, &h), FRAGTEX_ERR_BAD_SIZE);
    fragtex_render_options_default(&o);
    o.filter = 9;
    CHECK_STATUS(fragtex_render_output_size(s, &o, &w, &h), FRAGTEX_ERR_INVALID_ARGUMENT);
    o.filter = FRAGTEX_RENDER_FILTER_FRAGMENT;
    o.supersample = 4; /* only with the supersample filter */
    CHECK_STATUS(fragtex_render_output_size(s, &o, &w, &h), FRAGTEX_ERR_INVALID_ARGUMENT);
    o.supersample = 0;
    o.delta = -1.0f;
    CHECK_STATUS(fragtex_render_output_size(s, &o, &w, &h), FRAGTEX_ERR_INVALID_ARGUMENT);
    o.delta = NAN;
    CHECK_STATUS(fragtex_render_output_size(s, &o, &w, &h), FRAGTEX_ERR_NON_FINITE);
    o.delta = 0.0f;
    o.weighting = 3;
    CHECK_STATUS(fragtex_render_output_size(s, &o, &w, &h), FRAGTEX_ERR_INVALID_ARGUMENT);
    CHECK(strstr(fragtex_last_error(), "weighting") != NULL);
    o.weighting = 0;
    o.no_curvature_split = 2;
    CHECK_STATUS(fragtex_render_output_size(s, &o, &w, &h), FRAGTEX_ERR_INVALID_ARGUMENT);
    CHECK(strstr(fragtex_last_error(), "no_curvature_split") != NULL);
    o.no_curvature_split = 0;
    /* a caller compiled against version 1 (no no_curvature_split) is read
     * that far; whatever lies past its struct is not looked at */
    o.no_curvature_split = 7;
    o.struct_size = (uint32_t)offsetof(FragtexRenderOptions, no_curvature_split);
    CHECK_STATUS(fragtex_render_output_size(s, &o, &w, &h), FRAGTEX_OK);
    o.no_curvature_split = 0;
    o.struct_size = sizeof o;
    o.no_shared_sides = 2;
    CHECK_STATUS(fragtex_render_output_size(s, &o, &w, &h), FRAGTEX_ERR_INVALID_ARGUMENT);
    CHECK(strstr(fragtex_last_error(), "no_shared_sides") != NULL);
    /* version 2 (no no_shared_sides): read that far */
    o.struct_size = (uint32_t)offsetof(FragtexRenderOptions, no_shared_sides);
    CHECK_STATUS(fragtex_render_output_size(s, &o, &w, &h), FRAGTEX_OK);
    o.no_shared_sides = 0;
    o.struct_size = (uint32_t)offsetof(FragtexRenderOptions, no_curvature_split) - 4;
    CHECK_STATUS(fragtex_render_output_size(s, &o, &w, &h), FRAGTEX_ERR_STRUCT_SIZE);
    o.struct_size = 8;
    CHECK_STATUS(fragtex_render_output_size(s, &o, &w, &h), FRAGTEX_ERR_STRUCT_SIZE);
    CHECK_STATUS(fragtex_scene_warning_count(s, &n), FRAGTEX_OK);
    CHECK(n == 0); /* the horizon scene is fully understood */
    CHECK_STATUS(fragtex_scene_warning(s, n, &msg), FRAGTEX_ERR_INVALID_ARGUMENT);
    CHECK(msg == NULL);
    fragtex_scene_free(s);
}

/* The horizon scene at 64 x 48: no lights, so no shading and no shadow
 * rays; rows above the horizon (y_h = 24 (1 - 0.25 / tan 30deg) = 13.6)
 * miss; below it the checker's mean is 1/2. */
static void test_horizon(void) {
    enum { W = 64, H = 48 };
    FragtexScene *s = load("horizon.usda");
    FragtexRenderOptions o;
    FragtexRenderStats st;
    float *px = malloc(sizeof(float) * 4 * W * H);
    float *crop = malloc(sizeof(float) * 4 * 16 * 8);
    double bottom = 0.0;
    int x, y, same = 1, sky = 1, ground = 1;
    fragtex_render_options_default(&o);
    o.width = W;
    o.height = H;
    o.threads = 2;
    stats_init(&st);
    CHECK_STATUS(fragtex_render(s, &o, px, 4 * W * H, &st), FRAGTEX_OK);
    CHECK(st.struct_size == sizeof st);
    CHECK(st.width == W && st.height == H && st.pixels == W * H);
    CHECK(st.threads == 2);
    CHECK(st.lights == 0 && st.shading == 0 && st.shadows == 0);
    CHECK(st.rays_shadow == 0);
    CHECK(st.rays_corner == (W + 1) * (H + 1));
    CHECK(st.rays_sample == 0);
    CHECK(st.lookups > 0 && st.fragments >= st.lookups);
    CHECK_NEAR(st.mean_fragments, (double)st.fragments / (double)st.lookups, 1e-9);
    /* the horizon row's pixels straddle hits and misses */
    CHECK(st.pixels_subdivided >= W && st.rays_subdivision > 0);
    CHECK(st.warnings == 0 && st.lookup_fallbacks == 0 && st.triangles == 0);
    CHECK(st.time_total > 0.0 && st.time_total >= st.time_pixels);
    CHECK(all_in_unit(px, 4 * W * H));
    for (y = 0; y < H; y++)
        for (x = 0; x < W; x++) {
            const float *p = px + 4 * (y * W + x);
            if (y <= 12 && p[3] != 0.0f) sky = 0;
            if (y >= 15 && p[3] != 1.0f) ground = 0;
            if (y == H - 1) bottom += p[0] / W;
        }
    CHECK(sky);
    CHECK(ground);
    /* the bottom row resolves the checker's squares: mean near 1/2 */
    CHECK(bottom > 0.3 && bottom < 0.7);
    {
        /* the default weighting is projective; uniform differs near the
         * horizon (where the pixel's perspective is strongest) and agrees
         * far below it, where the quads are close to parallelograms */
        float *uni = malloc(sizeof(float) * 4 * W * H);
        double near_diff = 0.0, far_diff = 0.0;
        o.weighting = FRAGTEX_WEIGHTING_UNIFORM;
        CHECK_STATUS(fragtex_render(s, &o, uni, 4 * W * H, NULL), FRAGTEX_OK);
        o.weighting = FRAGTEX_WEIGHTING_DEFAULT;
        for (x = 0; x < W; x++) {
            near_diff += fabs(px[4 * (15 * W + x)] - uni[4 * (15 * W + x)]) / W;
            far_diff += fabs(px[4 * ((H - 1) * W + x)] - uni[4 * ((H - 1) * W + x)]) / W;
        }
        CHECK(near_diff > 1e-3);
        CHECK(far_diff < near_diff / 10.0);
        free(uni);
    }

    /* a region is exactly that window of the full frame */
    o.region_x0 = 24; o.region_y0 = 30; o.region_x1 = 40; o.region_y1 = 38;
    stats_init(&st);
    CHECK_STATUS(fragtex_render(s, &o, crop, 4 * 16 * 8, &st), FRAGTEX_OK);
    CHECK(st.width == 16 && st.height == 8 && st.rays_corner == 17 * 9);
    for (y = 0; y < 8; y++)
        for (x = 0; x < 16; x++)
            if (memcmp(crop + 4 * (y * 16 + x), px + 4 * ((y + 30) * W + x + 24),
                       4 * sizeof(float)) != 0)
                same = 0;
    CHECK(same);

    /* buffer checks: too short is refused before rendering, NULL too */
    CHECK_STATUS(fragtex_render(s, &o, crop, 4 * 16 * 8 - 1, NULL), FRAGTEX_ERR_BAD_SIZE);
    CHECK(strstr(fragtex_last_error(), "512") != NULL);
    CHECK_STATUS(fragtex_render(s, &o, NULL, 4 * 16 * 8, NULL), FRAGTEX_ERR_NULL_POINTER);
    CHECK_STATUS(fragtex_render(NULL, &o, crop, 4 * 16 * 8, NULL), FRAGTEX_ERR_NULL_POINTER);
    st.struct_size = 4;
    CHECK_STATUS(fragtex_render(s, &o, crop, 4 * 16 * 8, &st), FRAGTEX_ERR_STRUCT_SIZE);
    /* version 2 fields: the horizon calls for none of the new effects */
    stats_init(&st);
    CHECK_STATUS(fragtex_render(s, &o, crop, 4 * 16 * 8, &st), FRAGTEX_OK);
    CHECK(st.rays_continuation == 0 && st.rays_ambient == 0 && st.instances == 0);
    CHECK(st.dome == 0 && st.cutouts == 0 && st.transparency == 0 && st.emission == 0);
    CHECK(st.normal_maps == 0 && st.area_lights == 0 && st.light_samples == 0);
    CHECK(st.default_camera == 0 && st.prototypes == 0 && st.reserved == 0);
    /* version 3: a plane needs no curvature probes */
    CHECK(st.rays_probe == 0 && st.pixels_split_for_curvature == 0);
    /* version 4: the region (x0 = 24) traced the column of corners left of
     * it, 9 rays at least, counted apart from its 17 x 9 corner grid */
    CHECK(st.rays_region_edge >= 9 && st.rays_corner == 17 * 9);
    /* callers compiled against versions 1 (up to `triangles`) and 2 (up to
     * `reserved`): the library fills that much and leaves the rest of their
     * memory alone */
    older_stats(s, &o, crop, 4 * 16 * 8, offsetof(FragtexRenderStats, rays_continuation));
    older_stats(s, &o, crop, 4 * 16 * 8, offsetof(FragtexRenderStats, rays_probe));
    older_stats(s, &o, crop, 4 * 16 * 8, offsetof(FragtexRenderStats, rays_region_edge));
    st.struct_size = (uint32_t)offsetof(FragtexRenderStats, rays_continuation) - 8;
    CHECK_STATUS(fragtex_render(s, &o, crop, 4 * 16 * 8, &st), FRAGTEX_ERR_STRUCT_SIZE);

    /* supersampling: N x N sample rays per pixel, no corner grid */
    fragtex_render_options_default(&o);
    o.width = 16; o.height = 12;
    o.filter = FRAGTEX_RENDER_FILTER_SUPERSAMPLE;
    o.supersample = 3;
    stats_init(&st);
    CHECK_STATUS(fragtex_render(s, &o, crop, 4 * 16 * 8, &st), FRAGTEX_ERR_BAD_SIZE);
    CHECK_STATUS(fragtex_render(s, &o, px, 4 * W * H, &st), FRAGTEX_OK);
    CHECK(st.rays_corner == 0 && st.rays_sample == 16 * 12 * 9 && st.rays_shadow == 0);
    CHECK(all_in_unit(px, 4 * 16 * 12));

    free(px);
    free(crop);
    fragtex_scene_free(s);
}

/* lit.usda: a DistantLight with inputs:shadow:enable = 1, so shading runs
 * and shadow rays are traced. */
static void test_lit(void) {
    enum { W = 48, H = 32 };
    FragtexScene *s = load("lit.usda");
    FragtexRenderOptions o;
    FragtexRenderStats st;
    float *px = malloc(sizeof(float) * 4 * W * H);
    int i, finite = 1, lit = 0;
    uint32_t w = 0, h = 0;
    CHECK_STATUS(fragtex_scene_image_size(s, &w, &h), FRAGTEX_OK);
    CHECK(w == 480 && h == 320);
    fragtex_render_options_default(&o);
    o.width = W;
    o.height = H;
    stats_init(&st);
    CHECK_STATUS(fragtex_render(s, &o, px, 4 * W * H, &st), FRAGTEX_OK);
    CHECK(st.lights == 1 && st.shading == 1 && st.shadows == 1);
    CHECK(st.rays_shadow > 0);
    /* at most one shadow ray per light per traced hit */
    CHECK(st.rays_shadow <= st.rays_corner + st.rays_subdivision);
    for (i = 0; i < W * H; i++) {
        const float *p = px + 4 * i;
        if (!isfinite(p[0]) || !isfinite(p[1]) || !isfinite(p[2]) || p[0] < 0.0f ||
            p[3] < 0.0f || p[3] > 1.0f)
            finite = 0;
        if (p[0] > 0.05f) lit++;
    }
    CHECK(finite);
    CHECK(lit > W * H / 4);
    free(px);
    fragtex_scene_free(s);
}

/* The curved objects scene: the curvature split (the default) probes the
 * parts on curved surfaces and splits those whose quad misplaces them;
 * `no_curvature_split` renders one quad a pixel with no probes. */
static void test_curvature_split(void) {
    enum { W = 48, H = 32 };
    FragtexScene *s = load("objects.usda");
    FragtexRenderOptions o;
    FragtexRenderStats st;
    float *split = malloc(sizeof(float) * 4 * W * H);
    float *one = malloc(sizeof(float) * 4 * W * H);
    fragtex_render_options_default(&o);
    o.width = W;
    o.height = H;
    o.threads = 1;
    stats_init(&st);
    CHECK_STATUS(fragtex_render(s, &o, split, 4 * W * H, &st), FRAGTEX_OK);
    CHECK(st.rays_probe > 0);
    CHECK(st.pixels_split_for_curvature > 0);
    CHECK(st.pixels_split_for_curvature <= st.pixels_subdivided);
    o.no_curvature_split = 1;
    stats_init(&st);
    CHECK_STATUS(fragtex_render(s, &o, one, 4 * W * H, &st), FRAGTEX_OK);
    CHECK(st.rays_probe == 0 && st.pixels_split_for_curvature == 0);
    CHECK(memcmp(split, one, sizeof(float) * 4 * W * H) != 0);
    CHECK(all_in_unit(one, 4 * W * H));
    free(split);
    free(one);
    fragtex_scene_free(s);
}

/* Shared sides: on the zone-plate horizon a row's pixels take the side
 * between them from the left neighbour's lookup (`shared_side_pieces`);
 * `no_shared_sides` integrates every side and gives the same colours to f32
 * rounding. A region right of x = 0 first traces the column left of it
 * (`rays_region_edge`) and is then the whole frame's window bit for bit. */
static void test_shared_sides(void) {
    enum { W = 64, H = 48 };
    FragtexScene *s = load("horizon_zoneplate.usda");
    FragtexRenderOptions o;
    FragtexRenderStats st;
    float *shared = malloc(sizeof(float) * 4 * W * H);
    float *alone = malloc(sizeof(float) * 4 * W * H);
    float *crop = malloc(sizeof(float) * 4 * 20 * 10);
    double worst = 0.0;
    size_t i;
    int x, y, same = 1;
    fragtex_render_options_default(&o);
    o.width = W;
    o.height = H;
    o.threads = 2;
    stats_init(&st);
    CHECK_STATUS(fragtex_render(s, &o, shared, 4 * W * H, &st), FRAGTEX_OK);
    CHECK(st.shared_side_pieces > 0);
    CHECK(st.rays_region_edge == 0); /* a whole frame has no region edge */
    o.no_shared_sides = 1;
    stats_init(&st);
    CHECK_STATUS(fragtex_render(s, &o, alone, 4 * W * H, &st), FRAGTEX_OK);
    CHECK(st.shared_side_pieces == 0);
    for (i = 0; i < 4 * (size_t)W * H; i++) {
        double d = fabs((double)shared[i] - (double)alone[i]);
        if (d > worst) worst = d;
    }
    CHECK(worst <= 1e-6);
    o.no_shared_sides = 0;
    o.region_x0 = 30; o.region_y0 = 20; o.region_x1 = 50; o.region_y1 = 30;
    stats_init(&st);
    CHECK_STATUS(fragtex_render(s, &o, crop, 4 * 20 * 10, &st), FRAGTEX_OK);
    CHECK(st.rays_region_edge >= 11 && st.rays_corner == 21 * 11);
    CHECK(st.shared_side_pieces > 0);
    for (y = 0; y < 10; y++)
        for (x = 0; x < 20; x++)
            if (memcmp(crop + 4 * (y * 20 + x), shared + 4 * ((y + 20) * W + x + 30),
                       4 * sizeof(float)) != 0)
                same = 0;
    CHECK(same);
    o.no_shared_sides = 1;
    stats_init(&st);
    CHECK_STATUS(fragtex_render(s, &o, crop, 4 * 20 * 10, &st), FRAGTEX_OK);
    CHECK(st.rays_region_edge == 0 && st.shared_side_pieces == 0);
    free(shared);
    free(alone);
    free(crop);
    fragtex_scene_free(s);
}

static void test_files(void) {
    FragtexScene *s = load("horizon.usda");
    FragtexRenderOptions o;
    FragtexRenderStats st;
    float px[4 * 8 * 6];
    char png[4096], exr[4096];
    fragtex_render_options_default(&o);
    o.width = 8;
    o.height = 6;
    snprintf(png, sizeof png, "%s/render.png", fixtures);
    snprintf(exr, sizeof exr, "%s/buffer.exr", fixtures);
    stats_init(&st);
    CHECK_STATUS(fragtex_render_to_file(s, &o, png, &st), FRAGTEX_OK);
    CHECK(st.width == 8 && st.height == 6 && st.rays_shadow == 0);
    CHECK(check_file_size(png) > 8);
    CHECK_STATUS(fragtex_render_to_file(s, &o, in_dir(fixtures, "render.bmp"), NULL),
                 FRAGTEX_ERR_INVALID_ARGUMENT);
    CHECK_STATUS(fragtex_render_to_file(s, &o, in_dir(fixtures, "no/such/dir/x.png"), NULL),
                 FRAGTEX_ERR_IO);
    CHECK_STATUS(fragtex_render_to_file(s, &o, NULL, NULL), FRAGTEX_ERR_NULL_POINTER);

    CHECK_STATUS(fragtex_render(s, &o, px, 4 * 8 * 6, NULL), FRAGTEX_OK);
    CHECK_STATUS(fragtex_image_write(exr, px, 8, 6, 0), FRAGTEX_OK);
    CHECK(check_file_size(exr) > 8);
    CHECK_STATUS(fragtex_image_write(png, px, 8, 6, 16), FRAGTEX_OK);
    CHECK_STATUS(fragtex_image_write(png, px, 8, 6, 12), FRAGTEX_ERR_INVALID_ARGUMENT);
    CHECK_STATUS(fragtex_image_write(png, px, 0, 6, 8), FRAGTEX_ERR_BAD_SIZE);
    CHECK_STATUS(fragtex_image_write(png, NULL, 8, 6, 8), FRAGTEX_ERR_NULL_POINTER);
    fragtex_scene_free(s);
}

int main(int argc, char **argv) {
    if (argc > 1) fixtures = argv[1];
    if (argc > 2) scenes = argv[2];
    test_load_errors();
    test_options();
    test_horizon();
    test_lit();
    test_curvature_split();
    test_shared_sides();
    test_files();
    return check_report();
}
