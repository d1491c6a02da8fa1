/* C tests of the fragtex ABI through include/fragtex.h.
 * Usage: test_fragtex FIXTURE_DIR   (holds grey4.png and junk.png, written
 * by ffi/tests/c_tests.rs). Prints "N passed, N failed". */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fragtex.h"
#include "check.h"

static const char *fixtures = ".";

/* An axis-aligned rectangle as a quad, corners in order around. */
static void rect_quad(double s0, double t0, double s1, double t1, double q[8]) {
    q[0] = s0; q[1] = t0;
    q[2] = s1; q[3] = t0;
    q[4] = s1; q[5] = t1;
    q[6] = s0; q[7] = t1;
}

/* Grey float tree, packed rows, from f(x, y). */
static FragtexTree *grey_tree(uint32_t w, uint32_t h, float (*f)(uint32_t, uint32_t)) {
    float *px = malloc(sizeof(float) * w * h);
    FragtexTree *tree = NULL;
    uint32_t x, y;
    for (y = 0; y < h; y++)
        for (x = 0; x < w; x++) px[y * w + x] = f(x, y);
    CHECK_STATUS(fragtex_tree_from_f32(px, w, h, 1, 0, NULL, &tree), FRAGTEX_OK);
    free(px);
    return tree;
}

static float checker2(uint32_t x, uint32_t y) { return ((x + y) % 2 == 0) ? 1.0f : 0.0f; }
static float ramp16(uint32_t x, uint32_t y) { return (float)(x + 4 * y) / 15.0f; }

/* The mean over a quad (first channel), default options. */
static float mean_of(const FragtexTree *tree, const double q[8], const FragtexFilterOptions *o) {
    float rgba[4] = {-1, -1, -1, -1};
    CHECK_STATUS(fragtex_filter_footprint(tree, q, 0.05f, o, rgba, NULL), FRAGTEX_OK);
    return rgba[0];
}

static void test_version(void) {
    CHECK(fragtex_version() != NULL && strlen(fragtex_version()) > 0);
    CHECK(fragtex_abi_version() == FRAGTEX_ABI_VERSION);
    CHECK(strcmp(fragtex_status_name(FRAGTEX_OK), "FRAGTEX_OK") == 0);
    CHECK(strcmp(fragtex_status_name(FRAGTEX_ERR_IO), "FRAGTEX_ERR_IO") == 0);
    CHECK(FRAGTEX_OK == 0);
    CHECK(fragtex_last_error() != NULL);
}

static void test_constant(void) {
    /* RGBA constant, straight alpha in, premultiplied out */
    float px[4 * 5 * 3];
    FragtexTree *tree = NULL;
    float rgba[4];
    double q[8];
    int i;
    FragtexFilterStats st;
    for (i = 0; i < 5 * 3; i++) {
        px[4 * i + 0] = 0.2f; px[4 * i + 1] = 0.4f;
        px[4 * i + 2] = 0.6f; px[4 * i + 3] = 0.5f;
    }
    CHECK_STATUS(fragtex_tree_from_f32(px, 5, 3, 4, 0, NULL, &tree), FRAGTEX_OK);
    rect_quad(0.13, -2.7, 3.9, 0.4, q); /* crosses many tiles */
    memset(&st, 0, sizeof st);
    st.struct_size = sizeof st;
    CHECK_STATUS(fragtex_filter_footprint(tree, q, 0.05f, NULL, rgba, &st), FRAGTEX_OK);
    CHECK_NEAR(rgba[0], 0.1, 1e-6);
    CHECK_NEAR(rgba[1], 0.2, 1e-6);
    CHECK_NEAR(rgba[2], 0.3, 1e-6);
    CHECK_NEAR(rgba[3], 0.5, 1e-6);
    CHECK(st.struct_size == sizeof st);
    CHECK(st.kind == FRAGTEX_KIND_AREA);
    CHECK_NEAR(st.area, (3.9 - 0.13) * 3.1, 1e-9);
    fragtex_tree_free(tree);

    /* grey: exactly (g, g, g, 1) */
    {
        float g = 0.25f;
        tree = NULL;
        CHECK_STATUS(fragtex_tree_from_f32(&g, 1, 1, 1, 0, NULL, &tree), FRAGTEX_OK);
        rect_quad(0.3, 0.3, 0.7, 0.9, q);
        CHECK_STATUS(fragtex_filter_footprint(tree, q, 0.05f, NULL, rgba, NULL), FRAGTEX_OK);
        CHECK(rgba[0] == 0.25f && rgba[1] == 0.25f && rgba[2] == 0.25f && rgba[3] == 1.0f);
        fragtex_tree_free(tree);
    }
    /* grey + alpha: (g a, g a, g a, a) */
    {
        float ga[2] = {1.0f, 0.5f};
        tree = NULL;
        CHECK_STATUS(fragtex_tree_from_f32(ga, 1, 1, 2, 0, NULL, &tree), FRAGTEX_OK);
        CHECK_STATUS(fragtex_filter_footprint(tree, q, 0.05f, NULL, rgba, NULL), FRAGTEX_OK);
        CHECK(rgba[0] == 0.5f && rgba[1] == 0.5f && rgba[2] == 0.5f && rgba[3] == 0.5f);
        fragtex_tree_free(tree);
    }
    /* 8-bit sRGB code 128 decodes to 0.2158605 linear; linear is 128/255 */
    {
        uint8_t c[3 * 4];
        memset(c, 128, sizeof c);
        tree = NULL;
        CHECK_STATUS(fragtex_tree_from_u8(c, 2, 2, 3, 0, FRAGTEX_COLOUR_SPACE_SRGB, NULL, &tree),
                     FRAGTEX_OK);
        CHECK_STATUS(fragtex_filter_footprint(tree, q, 0.05f, NULL, rgba, NULL), FRAGTEX_OK);
        CHECK_NEAR(rgba[0], 0.2158605, 1e-5);
        CHECK_NEAR(rgba[2], 0.2158605, 1e-5);
        CHECK(rgba[3] == 1.0f);
        fragtex_tree_free(tree);
        tree = NULL;
        CHECK_STATUS(fragtex_tree_from_u8(c, 2, 2, 3, 0, FRAGTEX_COLOUR_SPACE_LINEAR, NULL, &tree),
                     FRAGTEX_OK);
        CHECK_STATUS(fragtex_filter_footprint(tree, q, 0.05f, NULL, rgba, NULL), FRAGTEX_OK);
        CHECK_NEAR(rgba[1], 128.0 / 255.0, 1e-6);
        fragtex_tree_free(tree);
    }
    /* 16-bit linear */
    {
        uint16_t c[4] = {32768, 32768, 32768, 32768};
        tree = NULL;
        CHECK_STATUS(fragtex_tree_from_u16(c, 2, 2, 1, 0, FRAGTEX_COLOUR_SPACE_LINEAR, NULL, &tree),
                     FRAGTEX_OK);
        CHECK_STATUS(fragtex_filter_footprint(tree, q, 0.05f, NULL, rgba, NULL), FRAGTEX_OK);
        CHECK_NEAR(rgba[0], 32768.0 / 65535.0, 1e-6);
        fragtex_tree_free(tree);
    }
}

static void test_stride(void) {
    /* 3 x 2 RGB floats, rows padded by 2 floats of NaN that must be skipped */
    float px[2 * 11];
    FragtexTree *tree = NULL;
    double q[8];
    float rgba[4];
    int x, y, c;
    for (y = 0; y < 2; y++) {
        for (x = 0; x < 3; x++)
            for (c = 0; c < 3; c++) px[y * 11 + x * 3 + c] = (float)(x + 3 * y) / 8.0f + 0.1f * (float)c;
        px[y * 11 + 9] = px[y * 11 + 10] = (float)NAN;
    }
    CHECK_STATUS(fragtex_tree_from_f32(px, 3, 2, 3, 11 * sizeof(float), NULL, &tree), FRAGTEX_OK);
    /* texel (2, 1) covers s in [2/3, 1), t in [1/2, 1) */
    rect_quad(0.7, 0.6, 0.9, 0.9, q);
    CHECK_STATUS(fragtex_filter_footprint(tree, q, 0.05f, NULL, rgba, NULL), FRAGTEX_OK);
    CHECK_NEAR(rgba[0], 5.0 / 8.0, 1e-6);
    CHECK_NEAR(rgba[1], 5.0 / 8.0 + 0.1, 1e-6);
    CHECK_NEAR(rgba[2], 5.0 / 8.0 + 0.2, 1e-6);
    CHECK(rgba[3] == 1.0f);
    {
        uint32_t v = 0;
        uint64_t b = 0;
        CHECK_STATUS(fragtex_tree_width(tree, &v), FRAGTEX_OK);
        CHECK(v == 3);
        CHECK_STATUS(fragtex_tree_height(tree, &v), FRAGTEX_OK);
        CHECK(v == 2);
        CHECK_STATUS(fragtex_tree_channels(tree, &v), FRAGTEX_OK);
        CHECK(v == 3);
        CHECK_STATUS(fragtex_tree_depth(tree, &v), FRAGTEX_OK);
        CHECK(v == 2);
        CHECK_STATUS(fragtex_tree_bytes(tree, &b), FRAGTEX_OK);
        CHECK(b > 0);
        CHECK_STATUS(fragtex_tree_node_count(tree, &b), FRAGTEX_OK);
        CHECK(b > 1);
    }
    fragtex_tree_free(tree);
}

static void test_checker(void) {
    FragtexTree *tree = grey_tree(2, 2, checker2); /* white (0,0) and (1,1) */
    double q[8];
    FragtexFilterStats st;
    float rgba[4];
    /* rectangle, 0.4 of 0.5 in the white texel */
    rect_quad(0.1, 0.2, 0.6, 0.45, q);
    CHECK_NEAR(mean_of(tree, q, NULL), 0.8, 1e-6);
    /* parallelogram with sloped sides: white area 0.105 of 0.18 */
    {
        double p[8] = {0.0, 0.0, 0.6, 0.0, 0.9, 0.3, 0.3, 0.3};
        CHECK_NEAR(mean_of(tree, p, NULL), 0.105 / 0.18, 1e-6);
    }
    /* triangle (repeated corner): 0.045 of 0.06 */
    {
        double p[8] = {0.3, 0.1, 0.7, 0.1, 0.3, 0.4, 0.3, 0.4};
        CHECK_NEAR(mean_of(tree, p, NULL), 0.75, 1e-6);
    }
    /* the same triangle, clockwise */
    {
        double p[8] = {0.3, 0.4, 0.7, 0.1, 0.3, 0.1, 0.3, 0.1};
        CHECK_NEAR(mean_of(tree, p, NULL), 0.75, 1e-6);
    }
    /* a whole tile shifted by many tiles: 0.5 */
    rect_quad(-7.0, 12.0, -6.0, 13.0, q);
    CHECK_NEAR(mean_of(tree, q, NULL), 0.5, 1e-6);
    /* a point footprint is the texel value */
    {
        double p[8] = {0.75, 0.75, 0.75, 0.75, 0.75, 0.75, 0.75, 0.75};
        memset(&st, 0, sizeof st);
        st.struct_size = sizeof st;
        CHECK_STATUS(fragtex_filter_footprint(tree, p, 0.05f, NULL, rgba, &st), FRAGTEX_OK);
        CHECK(rgba[0] == 1.0f);
        CHECK(st.kind == FRAGTEX_KIND_POINT);
    }
    /* stats in adaptive and strips mode */
    rect_quad(0.1, 0.2, 0.6, 0.45, q);
    memset(&st, 0, sizeof st);
    st.struct_size = sizeof st;
    CHECK_STATUS(fragtex_filter_footprint(tree, q, 0.05f, NULL, rgba, &st), FRAGTEX_OK);
    CHECK_NEAR(st.area, 0.125, 1e-12);
    CHECK(st.area_ratio == 1.0);
    CHECK(st.fragments > 0);
    /* exact strips along the outline: rows (GZ), as the quad is wider than tall */
    CHECK(st.family == FRAGTEX_FAMILY_GZ);
    CHECK(st.coarsened == 0);
    {
        FragtexFilterOptions o;
        CHECK_STATUS(fragtex_filter_options_default(&o), FRAGTEX_OK);
        CHECK(o.struct_size == sizeof o);
        o.mode = FRAGTEX_MODE_STRIPS;
        CHECK_STATUS(fragtex_filter_footprint(tree, q, 0.05f, &o, rgba, &st), FRAGTEX_OK);
        CHECK(st.family == FRAGTEX_FAMILY_GX || st.family == FRAGTEX_FAMILY_GZ);
        CHECK(st.area_ratio >= 1.0 && st.area_ratio < 1.2);
        CHECK_NEAR(rgba[0], 0.8, 0.05);
        CHECK(st.level >= 0);
    }
    {
        /* adaptive integrates along the outline (prefix tables come with the
           tree); descent cuts squares: the same integral */
        FragtexFilterOptions o;
        float a[4], d[4];
        CHECK_STATUS(fragtex_filter_options_default(&o), FRAGTEX_OK);
        CHECK_STATUS(fragtex_filter_footprint(tree, q, 0.05f, &o, a, &st), FRAGTEX_OK);
        CHECK(st.outline_steps > 0);
        o.mode = FRAGTEX_MODE_DESCENT;
        CHECK_STATUS(fragtex_filter_footprint(tree, q, 0.05f, &o, d, &st), FRAGTEX_OK);
        CHECK(st.outline_steps == 0 && st.nodes_visited > 0);
        CHECK(st.family == FRAGTEX_FAMILY_NONE);
        CHECK_NEAR(a[0], d[0], 1e-6);
        o.mode = 3;
        CHECK_STATUS(fragtex_filter_footprint(tree, q, 0.05f, &o, d, &st), FRAGTEX_ERR_INVALID_ARGUMENT);
    }
    fragtex_tree_free(tree);

    /* the benchmark checker (1024^2, 128-texel squares), u8 linear */
    {
        uint8_t *c = malloc(1024 * 1024);
        int s, t;
        for (t = 0; t < 1024; t++)
            for (s = 0; s < 1024; s++) c[t * 1024 + s] = (((s >> 7) + (t >> 7)) % 2 == 0) ? 255 : 0;
        tree = NULL;
        CHECK_STATUS(fragtex_tree_from_u8(c, 1024, 1024, 1, 1024, FRAGTEX_COLOUR_SPACE_LINEAR, NULL,
                                          &tree), FRAGTEX_OK);
        free(c);
        /* white [1/16, 1/8) and [1/4, 3/8): 0.1875 of 0.3125 */
        rect_quad(0.0625, 0.0, 0.375, 0.125, q);
        CHECK_NEAR(mean_of(tree, q, NULL), 0.6, 1e-6);
        /* triangle of the 2x2 test scaled into one 2x2 block of squares */
        {
            double p[8] = {0.3 / 4, 0.1 / 4, 0.7 / 4, 0.1 / 4, 0.3 / 4, 0.4 / 4, 0.3 / 4, 0.4 / 4};
            CHECK_NEAR(mean_of(tree, p, NULL), 0.75, 1e-6);
        }
        fragtex_tree_free(tree);
    }
}

static void test_wrap(void) {
    /* 4 x 4 ramp, texel (x, y) = (x + 4 y) / 15, all distinct */
    FragtexTree *tree = grey_tree(4, 4, ramp16);
    FragtexFilterOptions o;
    double q[8];
    const uint32_t modes[4] = {FRAGTEX_WRAP_REPEAT, FRAGTEX_WRAP_CLAMP, FRAGTEX_WRAP_MIRROR,
                               FRAGTEX_WRAP_BLACK};
    /* one texel left of the tile, row 1: repeat (2,1), clamp (0,1),
     * mirror (1,1), black 0 */
    const double want_s[4] = {6.0 / 15, 4.0 / 15, 5.0 / 15, 0.0};
    /* one texel above the tile, column 1: repeat (1,2), clamp (1,0),
     * mirror (1,1), black 0 */
    const double want_t[4] = {9.0 / 15, 1.0 / 15, 5.0 / 15, 0.0};
    int m;
    CHECK_STATUS(fragtex_filter_options_default(&o), FRAGTEX_OK);
    for (m = 0; m < 4; m++) {
        o.wrap_s = modes[m];
        o.wrap_t = FRAGTEX_WRAP_REPEAT;
        rect_quad(-0.5, 0.25, -0.25, 0.5, q);
        CHECK_NEAR(mean_of(tree, q, &o), want_s[m], 1e-6);
        o.wrap_s = FRAGTEX_WRAP_REPEAT;
        o.wrap_t = modes[m];
        rect_quad(0.25, -0.5, 0.5, -0.25, q);
        CHECK_NEAR(mean_of(tree, q, &o), want_t[m], 1e-6);
    }
    /* half inside, half outside on s under black: mean of (0,1) and 0 over
     * the whole area */
    o.wrap_s = FRAGTEX_WRAP_BLACK;
    o.wrap_t = FRAGTEX_WRAP_REPEAT;
    rect_quad(-0.25, 0.25, 0.25, 0.5, q);
    CHECK_NEAR(mean_of(tree, q, &o), 0.5 * 4.0 / 15, 1e-6);
    /* NULL options are repeat */
    rect_quad(-0.5, 0.25, -0.25, 0.5, q);
    CHECK_NEAR(mean_of(tree, q, NULL), 6.0 / 15, 1e-6);
    fragtex_tree_free(tree);
}

static void test_derivatives(void) {
    FragtexTree *tree = grey_tree(4, 4, ramp16);
    const double s = 0.37, t = 1.61, dsdx = 0.21, dtdx = -0.05, dsdy = 0.08, dtdy = 0.33;
    double q[8], q2[8];
    float a[4], b[4];
    FragtexFilterStats sa, sb;
    int i;
    /* the documented corner formula */
    q[0] = s - 0.5 * dsdx - 0.5 * dsdy; q[1] = t - 0.5 * dtdx - 0.5 * dtdy;
    q[2] = s + 0.5 * dsdx - 0.5 * dsdy; q[3] = t + 0.5 * dtdx - 0.5 * dtdy;
    q[4] = s + 0.5 * dsdx + 0.5 * dsdy; q[5] = t + 0.5 * dtdx + 0.5 * dtdy;
    q[6] = s - 0.5 * dsdx + 0.5 * dsdy; q[7] = t - 0.5 * dtdx + 0.5 * dtdy;
    CHECK_STATUS(fragtex_derivatives_quad(s, t, dsdx, dtdx, dsdy, dtdy, q2), FRAGTEX_OK);
    for (i = 0; i < 8; i++) CHECK_NEAR(q[i], q2[i], 1e-15);
    memset(&sa, 0, sizeof sa);
    memset(&sb, 0, sizeof sb);
    sa.struct_size = sb.struct_size = sizeof sa;
    CHECK_STATUS(fragtex_filter_footprint(tree, q2, 0.05f, NULL, a, &sa), FRAGTEX_OK);
    CHECK_STATUS(fragtex_filter_derivatives(tree, s, t, dsdx, dtdx, dsdy, dtdy, 0.05f, NULL, b, &sb),
                 FRAGTEX_OK);
    for (i = 0; i < 4; i++) CHECK(a[i] == b[i]);
    CHECK(sa.fragments == sb.fragments && sa.area == sb.area && sa.level == sb.level);
    CHECK_NEAR(sa.area, fabs(dsdx * dtdy - dtdx * dsdy), 1e-12);
    /* and the value is the explicit-quad integral, not a centre sample */
    CHECK(a[0] > 0.0f && a[0] < 1.0f);
    fragtex_tree_free(tree);
}

static void test_batch(void) {
    FragtexTree *tree = grey_tree(4, 4, ramp16);
    enum { N = 5 };
    double qs[8 * N];
    float out[4 * N];
    FragtexFilterStats st[N];
    int i, k;
    for (i = 0; i < N; i++) rect_quad(0.1 * i, 0.05 * i, 0.1 * i + 0.3, 0.05 * i + 0.45, qs + 8 * i);
    memset(st, 0, sizeof st);
    st[0].struct_size = sizeof st[0];
    CHECK_STATUS(fragtex_filter_batch(tree, N, qs, 0.05f, NULL, out, st), FRAGTEX_OK);
    for (i = 0; i < N; i++) {
        float one[4];
        CHECK_STATUS(fragtex_filter_footprint(tree, qs + 8 * i, 0.05f, NULL, one, NULL), FRAGTEX_OK);
        for (k = 0; k < 4; k++) CHECK(one[k] == out[4 * i + k]);
        CHECK_NEAR(st[i].area, 0.3 * 0.45, 1e-12);
    }
    /* one bad quad: the others still filtered, its colour 0, first failure reported */
    qs[8 * 2 + 3] = (double)NAN;
    CHECK_STATUS(fragtex_filter_batch(tree, N, qs, 0.05f, NULL, out, NULL), FRAGTEX_ERR_NON_FINITE);
    CHECK(strstr(fragtex_last_error(), "quad 2") != NULL);
    CHECK(out[8] == 0.0f && out[11] == 0.0f);
    CHECK(out[12] > 0.0f);
    CHECK_STATUS(fragtex_filter_batch(tree, 0, NULL, 0.05f, NULL, NULL, NULL), FRAGTEX_OK);
    fragtex_tree_free(tree);
}

/* A row of pixels from its corners: a perspective grid (rows of corners
 * at growing depth), each pixel's colour what fragtex_filter_footprint
 * gives for its quad, for fewer outline steps (the shared sides); bad
 * arguments refused, a bad corner failing only its two pixels. */
static float zone64(uint32_t x, uint32_t y) {
    return 0.5f + 0.5f * (float)cos(0.05 * (double)(x * x + y * y));
}

static void test_row(void) {
    FragtexTree *tree = grey_tree(64, 64, zone64);
    enum { N = 24 };
    double top[2 * (N + 1)], bottom[2 * (N + 1)], q[8];
    float out[4 * N];
    FragtexFilterStats st[N];
    FragtexFilterOptions o;
    unsigned long steps_row = 0, steps_alone = 0;
    int i, k, w;
    for (w = 0; w < 2; w++) {
        CHECK_STATUS(fragtex_filter_options_default(&o), FRAGTEX_OK);
        o.weighting = w ? FRAGTEX_WEIGHTING_PROJECTIVE : FRAGTEX_WEIGHTING_UNIFORM;
        for (i = 0; i <= N; i++) {
            /* screen x = i - N/2 on rows y = 3 and 4 below the horizon, the
             * plane's (u, v) rotated by 0.5 rad in the texture (the long
             * sides then cross many texel rows and columns) */
            double x = (double)i - N / 2.0, c = cos(0.5), sn = sin(0.5);
            double u0 = 0.004 * x * 40.0 / 3.0, v0 = 0.004 * 1600.0 / 9.0;
            double u1 = 0.004 * x * 40.0 / 4.0, v1 = 0.004 * 1600.0 / 16.0;
            top[2 * i] = 0.31 + c * u0 - sn * v0;
            top[2 * i + 1] = 0.17 + sn * u0 + c * v0;
            bottom[2 * i] = 0.31 + c * u1 - sn * v1;
            bottom[2 * i + 1] = 0.17 + sn * u1 + c * v1;
        }
        memset(st, 0, sizeof st);
        st[0].struct_size = sizeof st[0];
        CHECK_STATUS(fragtex_filter_row(tree, N, top, bottom, 0.05f, &o, out, st), FRAGTEX_OK);
        for (i = 0; i < N; i++) {
            float one[4];
            FragtexFilterStats s1;
            memset(&s1, 0, sizeof s1);
            s1.struct_size = sizeof s1;
            q[0] = top[2 * i]; q[1] = top[2 * i + 1];
            q[2] = top[2 * i + 2]; q[3] = top[2 * i + 3];
            q[4] = bottom[2 * i + 2]; q[5] = bottom[2 * i + 3];
            q[6] = bottom[2 * i]; q[7] = bottom[2 * i + 1];
            CHECK_STATUS(fragtex_filter_footprint(tree, q, 0.05f, &o, one, &s1), FRAGTEX_OK);
            for (k = 0; k < 4; k++) CHECK_NEAR(out[4 * i + k], one[k], 4e-7 * fabs(one[k]) + 1e-9);
            steps_row += st[i].outline_steps;
            steps_alone += s1.outline_steps;
        }
    }
    CHECK(steps_alone > 0);
    CHECK(steps_row * 10 < steps_alone * 8); /* the shared sides saved steps */
    if (steps_row * 10 >= steps_alone * 8)
        fprintf(stderr, "outline steps: %lu in rows, %lu alone\n", steps_row, steps_alone);
    /* a bad corner: its two pixels fail (colour 0), the others are filtered */
    top[2 * 5] = (double)NAN;
    CHECK_STATUS(fragtex_filter_row(tree, N, top, bottom, 0.05f, NULL, out, NULL), FRAGTEX_ERR_NON_FINITE);
    CHECK(strstr(fragtex_last_error(), "quad 4") != NULL);
    CHECK(out[4 * 4] == 0.0f && out[4 * 5] == 0.0f);
    CHECK(out[4 * 3] > 0.0f && out[4 * 6] > 0.0f);
    CHECK_STATUS(fragtex_filter_row(tree, N, NULL, bottom, 0.05f, NULL, out, NULL), FRAGTEX_ERR_NULL_POINTER);
    CHECK_STATUS(fragtex_filter_row(tree, N, top, NULL, 0.05f, NULL, out, NULL), FRAGTEX_ERR_NULL_POINTER);
    CHECK_STATUS(fragtex_filter_row(tree, N, top, bottom, 0.05f, NULL, NULL, NULL), FRAGTEX_ERR_NULL_POINTER);
    CHECK_STATUS(fragtex_filter_row(NULL, N, top, bottom, 0.05f, NULL, out, NULL), FRAGTEX_ERR_NULL_POINTER);
    CHECK_STATUS(fragtex_filter_row(tree, 0, NULL, NULL, 0.05f, NULL, NULL, NULL), FRAGTEX_OK);
    CHECK_STATUS(fragtex_filter_row(tree, (size_t)-1, top, bottom, 0.05f, NULL, out, NULL), FRAGTEX_ERR_BAD_SIZE);
    fragtex_tree_free(tree);
}

static void test_files(void) {
    char path[4096];
    FragtexTree *tree = (FragtexTree *)1;
    FragtexTreeOptions o;
    double q[8];
    CHECK_STATUS(fragtex_tree_options_default(&o), FRAGTEX_OK);
    o.colour_space = FRAGTEX_COLOUR_SPACE_LINEAR;
    /* grey4.png: 4 x 4, code 17 (x + 4 y) */
    snprintf(path, sizeof path, "%s/grey4.png", fixtures);
    CHECK_STATUS(fragtex_tree_from_file(path, &o, &tree), FRAGTEX_OK);
    rect_quad(0.5, 0.25, 0.75, 0.5, q); /* texel (2, 1) */
    CHECK_NEAR(mean_of(tree, q, NULL), 17.0 * 6 / 255, 1e-6);
    fragtex_tree_free(tree);

    tree = (FragtexTree *)1;
    snprintf(path, sizeof path, "%s/does-not-exist.png", fixtures);
    CHECK_STATUS(fragtex_tree_from_file(path, NULL, &tree), FRAGTEX_ERR_IO);
    CHECK(tree == NULL);
    CHECK(strstr(fragtex_last_error(), "does-not-exist") != NULL);
    snprintf(path, sizeof path, "%s/junk.png", fixtures);
    CHECK_STATUS(fragtex_tree_from_file(path, NULL, &tree), FRAGTEX_ERR_DECODE);
    CHECK_STATUS(fragtex_tree_from_file(NULL, NULL, &tree), FRAGTEX_ERR_NULL_POINTER);
}

static int cancel_build(double fraction, void *user) {
    int *calls = (int *)user;
    (*calls)++;
    return fraction < 0.5;
}

static void test_errors(void) {
    FragtexTree *tree = grey_tree(4, 4, ramp16);
    FragtexTree *out = NULL;
    double q[8];
    float rgba[4] = {7, 7, 7, 7};
    float px[16];
    FragtexFilterOptions o;
    FragtexFilterStats st;
    int i;
    for (i = 0; i < 16; i++) px[i] = 0.5f;
    rect_quad(0.1, 0.1, 0.4, 0.4, q);

    /* NULL pointers */
    CHECK_STATUS(fragtex_filter_footprint(NULL, q, 0.05f, NULL, rgba, NULL), FRAGTEX_ERR_NULL_POINTER);
    CHECK(strlen(fragtex_last_error()) > 0);
    CHECK(rgba[0] == 0.0f && rgba[3] == 0.0f); /* defined output on failure */
    CHECK_STATUS(fragtex_filter_footprint(tree, NULL, 0.05f, NULL, rgba, NULL), FRAGTEX_ERR_NULL_POINTER);
    CHECK_STATUS(fragtex_filter_footprint(tree, q, 0.05f, NULL, NULL, NULL), FRAGTEX_ERR_NULL_POINTER);
    CHECK_STATUS(fragtex_tree_from_f32(NULL, 4, 4, 1, 0, NULL, &out), FRAGTEX_ERR_NULL_POINTER);
    CHECK_STATUS(fragtex_tree_from_f32(px, 4, 4, 1, 0, NULL, NULL), FRAGTEX_ERR_NULL_POINTER);
    CHECK_STATUS(fragtex_tree_depth(NULL, NULL), FRAGTEX_ERR_NULL_POINTER);
    CHECK_STATUS(fragtex_filter_options_default(NULL), FRAGTEX_ERR_NULL_POINTER);
    fragtex_tree_free(NULL); /* no-op */

    /* non-finite numbers */
    q[5] = (double)NAN;
    CHECK_STATUS(fragtex_filter_footprint(tree, q, 0.05f, NULL, rgba, NULL), FRAGTEX_ERR_NON_FINITE);
    q[5] = (double)INFINITY;
    CHECK_STATUS(fragtex_filter_footprint(tree, q, 0.05f, NULL, rgba, NULL), FRAGTEX_ERR_NON_FINITE);
    rect_quad(0.1, 0.1, 0.4, 0.4, q);
    CHECK_STATUS(fragtex_filter_footprint(tree, q, (float)NAN, NULL, rgba, NULL), FRAGTEX_ERR_NON_FINITE);
    CHECK_STATUS(fragtex_filter_derivatives(tree, 0.5, 0.5, (double)INFINITY, 0, 0, 0.1, 0.05f, NULL,
                                            rgba, NULL), FRAGTEX_ERR_NON_FINITE);
    px[5] = (float)NAN;
    out = (FragtexTree *)1;
    CHECK_STATUS(fragtex_tree_from_f32(px, 4, 4, 1, 0, NULL, &out), FRAGTEX_ERR_NON_FINITE);
    CHECK(out == NULL);
    CHECK(strstr(fragtex_last_error(), "(1, 1)") != NULL);
    px[5] = 0.5f;

    /* invalid arguments */
    CHECK_STATUS(fragtex_filter_footprint(tree, q, 0.0f, NULL, rgba, NULL), FRAGTEX_ERR_INVALID_ARGUMENT);
    CHECK_STATUS(fragtex_filter_footprint(tree, q, -1.0f, NULL, rgba, NULL), FRAGTEX_ERR_INVALID_ARGUMENT);
    CHECK_STATUS(fragtex_filter_options_default(&o), FRAGTEX_OK);
    o.wrap_s = 17;
    CHECK_STATUS(fragtex_filter_footprint(tree, q, 0.05f, &o, rgba, NULL), FRAGTEX_ERR_INVALID_ARGUMENT);
    o.wrap_s = 0;
    o.magnification = 2;
    CHECK_STATUS(fragtex_filter_footprint(tree, q, 0.05f, &o, rgba, NULL), FRAGTEX_ERR_INVALID_ARGUMENT);
    CHECK_STATUS(fragtex_tree_from_u8((const uint8_t *)px, 4, 4, 1, 0, 5, NULL, &out),
                 FRAGTEX_ERR_INVALID_ARGUMENT);

    /* bad sizes and strides */
    CHECK_STATUS(fragtex_tree_from_f32(px, 4, 4, 1, 12, NULL, &out), FRAGTEX_ERR_BAD_SIZE); /* < row */
    CHECK_STATUS(fragtex_tree_from_f32(px, 2, 2, 1, 10, NULL, &out), FRAGTEX_ERR_BAD_SIZE); /* not x4 */
    CHECK(strstr(fragtex_last_error(), "multiple") != NULL);
    CHECK_STATUS(fragtex_tree_from_f32(px, 0, 4, 1, 0, NULL, &out), FRAGTEX_ERR_BAD_SIZE);
    CHECK_STATUS(fragtex_tree_from_f32(px, 4, 0, 1, 0, NULL, &out), FRAGTEX_ERR_BAD_SIZE);
    CHECK_STATUS(fragtex_tree_from_f32(px, 2, 2, 5, 0, NULL, &out), FRAGTEX_ERR_BAD_SIZE);
    CHECK_STATUS(fragtex_tree_from_f32(px, 2, 2, 0, 0, NULL, &out), FRAGTEX_ERR_BAD_SIZE);
    CHECK_STATUS(fragtex_tree_from_u16((const uint16_t *)px, 2, 2, 1, 5, 1, NULL, &out),
                 FRAGTEX_ERR_BAD_SIZE);
    CHECK_STATUS(fragtex_tree_from_u8((const uint8_t *)px, 0x7fffffffu, 2, 4, 0, 1, NULL, &out),
                 FRAGTEX_ERR_BAD_SIZE);

    /* versioned structs */
    o.magnification = 0;
    o.struct_size = 4;
    CHECK_STATUS(fragtex_filter_footprint(tree, q, 0.05f, &o, rgba, NULL), FRAGTEX_ERR_STRUCT_SIZE);
    o.struct_size = 0;
    CHECK_STATUS(fragtex_filter_footprint(tree, q, 0.05f, &o, rgba, NULL), FRAGTEX_ERR_STRUCT_SIZE);
    memset(&st, 0, sizeof st);
    CHECK_STATUS(fragtex_filter_footprint(tree, q, 0.05f, NULL, rgba, &st), FRAGTEX_ERR_STRUCT_SIZE);
    {
        /* zeroed options with only struct_size set are the defaults */
        FragtexFilterOptions z;
        memset(&z, 0, sizeof z);
        z.struct_size = sizeof z;
        CHECK_STATUS(fragtex_filter_footprint(tree, q, 0.05f, &z, rgba, NULL), FRAGTEX_OK);
    }

    /* progress callback cancels a large build */
    {
        uint8_t *big = calloc(1100 * 1000, 1);
        FragtexTreeOptions to;
        int calls = 0;
        for (i = 0; i < 1100 * 1000; i++) big[i] = (uint8_t)((i * 7) & 255);
        CHECK_STATUS(fragtex_tree_options_default(&to), FRAGTEX_OK);
        to.progress = cancel_build;
        to.progress_user_data = &calls;
        out = (FragtexTree *)1;
        CHECK_STATUS(fragtex_tree_from_u8(big, 1100, 1000, 1, 0, 1, &to, &out), FRAGTEX_ERR_CANCELLED);
        CHECK(out == NULL);
        CHECK(calls >= 1);
        free(big);
    }
    fragtex_tree_free(tree);
}

/* Version-1 structs: options without `weighting` (24 bytes) and stats
 * ending at `outline_steps` (72 bytes), as a caller compiled against the
 * first header lays them out. */
typedef struct {
    uint32_t struct_size, wrap_s, wrap_t, mode, magnification, budget;
} OptionsV1;

static float ramp_t(uint32_t x, uint32_t y) { (void)x; return (float)y / 63.0f; }

static void test_weighting(void) {
    FragtexTree *tree = grey_tree(64, 64, ramp_t);
    FragtexFilterOptions o;
    FragtexFilterStats st;
    float uni[4], proj[4], rgba[4], uni_trap;
    /* a trapezoid: the pixel's far edge (t = 0) is 1.25x wider than its
     * near edge, so under perspective the pixel spends more of itself on
     * the near rows than the quad's area says */
    double trap[8] = {0.0, 0.0, 0.8, 0.0, 0.72, 0.5, 0.08, 0.5};
    double bow[8] = {0.0, 0.0, 0.5, 0.5, 0.5, 0.0, 0.0, 0.5};
    double para[8];
    CHECK_STATUS(fragtex_filter_options_default(&o), FRAGTEX_OK);
    CHECK(o.weighting == FRAGTEX_WEIGHTING_DEFAULT);
    memset(&st, 0, sizeof st);
    st.struct_size = sizeof st;
    CHECK_STATUS(fragtex_filter_footprint(tree, trap, 0.05f, &o, uni, &st), FRAGTEX_OK);
    CHECK(st.weighting == FRAGTEX_WEIGHTING_UNIFORM && st.weight_cells == 1 && st.weight_error == 0.0);
    o.weighting = FRAGTEX_WEIGHTING_PROJECTIVE;
    CHECK_STATUS(fragtex_filter_footprint(tree, trap, 0.05f, &o, proj, &st), FRAGTEX_OK);
    CHECK(st.weighting == FRAGTEX_WEIGHTING_PROJECTIVE && st.weight_cells > 1);
    CHECK(st.weight_error > 0.0 && st.weight_error <= 0.025);
    /* t grows towards the near edge: the pixel's mean is the larger */
    CHECK(proj[0] > uni[0] + 0.01f);
    uni_trap = uni[0];
    /* a bow-tie has no projective measure: uniform, flagged */
    CHECK_STATUS(fragtex_filter_footprint(tree, bow, 0.05f, &o, rgba, &st), FRAGTEX_OK);
    CHECK(st.weighting == FRAGTEX_WEIGHTING_UNIFORM);
    /* parallelograms are affine: the same result either way */
    CHECK_STATUS(fragtex_derivatives_quad(0.3, 0.4, 0.1, 0.02, -0.03, 0.2, para), FRAGTEX_OK);
    CHECK_STATUS(fragtex_filter_footprint(tree, para, 0.05f, &o, proj, NULL), FRAGTEX_OK);
    o.weighting = FRAGTEX_WEIGHTING_UNIFORM;
    CHECK_STATUS(fragtex_filter_footprint(tree, para, 0.05f, &o, uni, NULL), FRAGTEX_OK);
    CHECK(proj[0] == uni[0]);
    o.weighting = 3;
    CHECK_STATUS(fragtex_filter_footprint(tree, trap, 0.05f, &o, rgba, NULL), FRAGTEX_ERR_INVALID_ARGUMENT);
    CHECK(strstr(fragtex_last_error(), "weighting") != NULL);
    {
        /* a version-1 caller: its options are uniform, its stats end at
         * outline_steps and nothing past them is written */
        OptionsV1 o1;
        unsigned char buf[sizeof(FragtexFilterStats)];
        FragtexFilterStats *s1 = (FragtexFilterStats *)buf;
        CHECK(sizeof o1 == 24);
        memset(&o1, 0, sizeof o1);
        o1.struct_size = sizeof o1;
        memset(buf, 0xAB, sizeof buf);
        s1->struct_size = 72;
        CHECK_STATUS(fragtex_filter_footprint(tree, trap, 0.05f, (const FragtexFilterOptions *)&o1,
                                              rgba, s1),
                     FRAGTEX_OK);
        CHECK(rgba[0] == uni_trap);
        CHECK(s1->struct_size == 72 && s1->fragments > 0);
        CHECK(buf[72] == 0xAB && buf[sizeof buf - 1] == 0xAB);
        o1.struct_size = 20;
        CHECK_STATUS(fragtex_filter_footprint(tree, trap, 0.05f, (const FragtexFilterOptions *)&o1,
                                              rgba, NULL),
                     FRAGTEX_ERR_STRUCT_SIZE);
    }
    fragtex_tree_free(tree);
}

int main(int argc, char **argv) {
    if (argc > 1) fixtures = argv[1];
    test_weighting();
    test_version();
    test_constant();
    test_stride();
    test_checker();
    test_wrap();
    test_derivatives();
    test_batch();
    test_row();
    test_files();
    test_errors();
    return check_report();
}
