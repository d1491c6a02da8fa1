/* Eight host threads sharing four trees (8-bit RGB, float grey of an odd
 * size, 16-bit RGBA, and a memory-mapped packed file) give bit for bit the
 * single-threaded answers, through every lookup entry point (one quad,
 * derivatives, batches) and every mode, wrap, magnification and delta; the
 * last-error message is per thread. Run under AddressSanitizer by
 * ffi/tests/c_tests.rs. Usage: test_threads FIXTURE_DIR (the packed file is
 * written there). Prints "N passed, N failed". */
#define _POSIX_C_SOURCE 200809L
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fragtex.h"
#include "check.h"

enum { LOOKUPS = 4000, THREADS = 8, TREES = 4, BATCH = 16 };

static FragtexTree *trees[TREES];
static double quads[LOOKUPS][8];
static float deltas[LOOKUPS];
static FragtexFilterOptions options[LOOKUPS];
static float expected[LOOKUPS][4];
static uint32_t expected_fragments[LOOKUPS];
/* derivative lookups: (s, t, dsdx, dtdx, dsdy, dtdy) */
static double derivs[LOOKUPS][6];
static float expected_derivs[LOOKUPS][4];

typedef struct {
    int id;
    int mismatches;
    int failures;
    int error_isolated;
} Job;

static uint64_t lcg(uint64_t *s) {
    *s = *s * 6364136223846793005ULL + 1442695040888963407ULL;
    return *s >> 11;
}
static double uniform(uint64_t *s) { return (double)lcg(s) / 9007199254740992.0; }

static const FragtexTree *tree_of(int i) { return trees[i % TREES]; }

static int same4(const float *a, const float *b) { return memcmp(a, b, 4 * sizeof(float)) == 0; }

static void *worker(void *arg) {
    Job *job = (Job *)arg;
    int n, i, k;
    /* each thread walks the lookups in its own order; odd threads take
     * them in batches of consecutive quads of one tree and options */
    for (n = 0; n < LOOKUPS; n++) {
        float rgba[4];
        FragtexFilterStats st;
        i = (n * (2 * job->id + 1) + 17 * job->id) % LOOKUPS;
        memset(&st, 0, sizeof st);
        st.struct_size = sizeof st;
        if (fragtex_filter_footprint(tree_of(i), quads[i], deltas[i], &options[i], rgba, &st) !=
            FRAGTEX_OK) {
            job->failures++;
            continue;
        }
        if (!same4(rgba, expected[i]) || st.fragments != expected_fragments[i]) job->mismatches++;
        if (fragtex_filter_derivatives(tree_of(i), derivs[i][0], derivs[i][1], derivs[i][2],
                                       derivs[i][3], derivs[i][4], derivs[i][5], deltas[i],
                                       &options[i], rgba, NULL) != FRAGTEX_OK) {
            job->failures++;
            continue;
        }
        if (!same4(rgba, expected_derivs[i])) job->mismatches++;
    }
    if (job->id % 2 == 1) {
        /* batches: lookups i, i + TREES, ... share a tree; options differ
         * per lookup, so batch each lookup with copies of its own quad */
        double bq[BATCH * 8];
        float out[BATCH * 4];
        for (n = 0; n < LOOKUPS; n += 97) {
            i = (n + job->id) % LOOKUPS;
            for (k = 0; k < BATCH; k++) memcpy(&bq[8 * k], quads[i], sizeof quads[i]);
            if (fragtex_filter_batch(tree_of(i), BATCH, bq, deltas[i], &options[i], out, NULL) !=
                FRAGTEX_OK) {
                job->failures++;
                continue;
            }
            for (k = 0; k < BATCH; k++)
                if (!same4(&out[4 * k], expected[i])) job->mismatches++;
        }
    }
    /* an error on this thread is seen here only */
    {
        float rgba[4];
        FragtexStatus s = fragtex_filter_footprint(NULL, quads[0], 0.05f, NULL, rgba, NULL);
        job->error_isolated = s == FRAGTEX_ERR_NULL_POINTER && strstr(fragtex_last_error(), "tree") != NULL;
    }
    return NULL;
}

static void build_trees(const char *dir) {
    enum { SIDE = 256, GW = 97, GH = 61, RW = 64 };
    uint8_t *px = malloc(SIDE * SIDE * 3);
    float *grey = malloc(GW * GH * sizeof(float));
    uint16_t *rgba = malloc(RW * RW * 4 * sizeof(uint16_t));
    char packed[4096];
    uint32_t mapped = 0;
    int x, y;
    for (y = 0; y < SIDE; y++)
        for (x = 0; x < SIDE; x++) {
            px[(y * SIDE + x) * 3 + 0] = (uint8_t)(((x >> 4) + (y >> 4)) % 2 ? 0 : 255);
            px[(y * SIDE + x) * 3 + 1] = (uint8_t)(x ^ y);
            px[(y * SIDE + x) * 3 + 2] = (uint8_t)(x * y);
        }
    for (y = 0; y < GH; y++)
        for (x = 0; x < GW; x++) grey[y * GW + x] = (float)((x * 7 + y * 13) % 17) / 16.0f;
    for (y = 0; y < RW; y++)
        for (x = 0; x < RW; x++) {
            uint16_t *p = &rgba[(y * RW + x) * 4];
            p[0] = (uint16_t)(x * 1024);
            p[1] = (uint16_t)(y * 1024);
            p[2] = (uint16_t)((x + y) % 3 * 30000);
            p[3] = (uint16_t)(65535 - (x % 8) * 4000);
        }
    CHECK_STATUS(fragtex_tree_from_u8(px, SIDE, SIDE, 3, 0, FRAGTEX_COLOUR_SPACE_SRGB, NULL, &trees[0]),
                 FRAGTEX_OK);
    CHECK_STATUS(fragtex_tree_from_f32(grey, GW, GH, 1, 0, NULL, &trees[1]), FRAGTEX_OK);
    CHECK_STATUS(fragtex_tree_from_u16(rgba, RW, RW, 4, 0, FRAGTEX_COLOUR_SPACE_LINEAR, NULL, &trees[2]),
                 FRAGTEX_OK);
    /* the 8-bit tree again, packed and memory-mapped */
    snprintf(packed, sizeof packed, "%s/threads.ftree", dir);
    CHECK_STATUS(fragtex_tree_save_packed(trees[0], packed), FRAGTEX_OK);
    CHECK_STATUS(fragtex_tree_open_packed(packed, &trees[3]), FRAGTEX_OK);
    CHECK_STATUS(fragtex_tree_is_mapped(trees[3], &mapped), FRAGTEX_OK);
    CHECK(mapped == 1);
    free(px);
    free(grey);
    free(rgba);
}

int main(int argc, char **argv) {
    const char *dir = argc > 1 ? argv[1] : ".";
    uint64_t seed = 12345;
    pthread_t th[THREADS];
    Job jobs[THREADS];
    int i, k, n;
    build_trees(dir);
    /* random quads: a centre, two random edge vectors (some anisotropic,
     * some tiny, some many tiles long); options cycle through every mode,
     * wrap and magnification */
    for (i = 0; i < LOOKUPS; i++) {
        double cs = uniform(&seed) * 4 - 2, ct = uniform(&seed) * 4 - 2;
        double scale = (i % 9 == 0) ? 3.0 * uniform(&seed) : 0.0005 + uniform(&seed) * 0.3;
        double ax = (uniform(&seed) - 0.5) * scale, ay = (uniform(&seed) - 0.5) * scale;
        double bx = (uniform(&seed) - 0.5) * scale * 0.2, by = (uniform(&seed) - 0.5) * scale;
        FragtexFilterOptions *o = &options[i];
        FragtexFilterStats st;
        quads[i][0] = cs - ax - bx; quads[i][1] = ct - ay - by;
        quads[i][2] = cs + ax - bx; quads[i][3] = ct + ay - by;
        quads[i][4] = cs + ax + bx; quads[i][5] = ct + ay + by;
        quads[i][6] = cs - ax + bx; quads[i][7] = ct - ay + by;
        derivs[i][0] = cs; derivs[i][1] = ct;
        derivs[i][2] = 2 * ax; derivs[i][3] = 2 * ay;
        derivs[i][4] = 2 * bx; derivs[i][5] = 2 * by;
        deltas[i] = (i % 3 == 0) ? 0.05f : (i % 3 == 1) ? 0.01f : 0.2f;
        CHECK_STATUS(fragtex_filter_options_default(o), FRAGTEX_OK);
        o->wrap_s = (uint32_t)((i / TREES) % 4);
        o->wrap_t = (uint32_t)((i / (4 * TREES)) % 4);
        o->mode = (uint32_t)((i / 7) % 3);
        o->magnification = (uint32_t)((i / 5) % 2);
        memset(&st, 0, sizeof st);
        st.struct_size = sizeof st;
        CHECK_STATUS(fragtex_filter_footprint(tree_of(i), quads[i], deltas[i], o, expected[i], &st),
                     FRAGTEX_OK);
        expected_fragments[i] = st.fragments;
        CHECK_STATUS(fragtex_filter_derivatives(tree_of(i), derivs[i][0], derivs[i][1], derivs[i][2],
                                                derivs[i][3], derivs[i][4], derivs[i][5], deltas[i], o,
                                                expected_derivs[i], NULL),
                     FRAGTEX_OK);
    }
    /* the derivative footprint is the quad's: same answers */
    for (i = 0, k = 0; i < LOOKUPS; i++) k += same4(expected[i], expected_derivs[i]);
    CHECK(k == LOOKUPS);
    /* the mapped tree is the in-memory one: the packed file carries its
     * tree and prefix tables as they are in memory, so every mode reads
     * the same values and gives the same bits */
    for (i = 3, k = 0, n = 0; i < LOOKUPS; i += TREES) {
        float rgba[4];
        n++;
        CHECK_STATUS(fragtex_filter_footprint(trees[0], quads[i], deltas[i], &options[i], rgba, NULL),
                     FRAGTEX_OK);
        k += !same4(rgba, expected[i]);
    }
    CHECK(k == 0 && n > 0);
    /* main thread's own error message, set before the workers run */
    {
        float rgba[4];
        CHECK_STATUS(fragtex_filter_footprint(trees[0], quads[0], -1.0f, NULL, rgba, NULL),
                     FRAGTEX_ERR_INVALID_ARGUMENT);
    }
    for (k = 0; k < THREADS; k++) {
        jobs[k].id = k;
        jobs[k].mismatches = jobs[k].failures = jobs[k].error_isolated = 0;
        CHECK(pthread_create(&th[k], NULL, worker, &jobs[k]) == 0);
    }
    for (k = 0; k < THREADS; k++) {
        CHECK(pthread_join(th[k], NULL) == 0);
        CHECK(jobs[k].mismatches == 0);
        CHECK(jobs[k].failures == 0);
        CHECK(jobs[k].error_isolated);
    }
    /* the workers' NULL-tree errors did not touch this thread's message */
    CHECK(strstr(fragtex_last_error(), "delta") != NULL);
    for (k = 0; k < TREES; k++) fragtex_tree_free(trees[k]);
    return check_report();
}
