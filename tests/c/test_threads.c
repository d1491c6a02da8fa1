/* Many threads sharing one tree give the same answers as one thread, and
 * the last-error message is per thread. Prints "N passed, N failed". */
#define _POSIX_C_SOURCE 200809L
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fragtex.h"
#include "check.h"

enum { LOOKUPS = 3000, THREADS = 4, SIDE = 256 };

static FragtexTree *shared_tree;
static double quads[LOOKUPS][8];
static float expected[LOOKUPS][4];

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

static void *worker(void *arg) {
    Job *job = (Job *)arg;
    int n, i, k;
    /* each thread walks the lookups in its own order */
    for (n = 0; n < LOOKUPS; n++) {
        float rgba[4];
        i = (n * (2 * job->id + 1) + 17 * job->id) % LOOKUPS;
        if (fragtex_filter_footprint(shared_tree, quads[i], 0.05f, NULL, rgba, NULL) != FRAGTEX_OK) {
            job->failures++;
            continue;
        }
        for (k = 0; k < 4; k++)
            if (memcmp(&rgba[k], &expected[i][k], sizeof(float)) != 0) job->mismatches++;
    }
    /* an error on this thread is seen here only */
    {
        float rgba[4];
        FragtexStatus s = fragtex_filter_footprint(NULL, quads[0], 0.05f, NULL, rgba, NULL);
        job->error_isolated = s == FRAGTEX_ERR_NULL_POINTER && strstr(fragtex_last_error(), "tree") != NULL;
    }
    return NULL;
}

int main(void) {
    uint8_t *px = malloc(SIDE * SIDE * 3);
    uint64_t seed = 12345;
    pthread_t th[THREADS];
    Job jobs[THREADS];
    int i, k, x, y;
    for (y = 0; y < SIDE; y++)
        for (x = 0; x < SIDE; x++) {
            px[(y * SIDE + x) * 3 + 0] = (uint8_t)(((x >> 4) + (y >> 4)) % 2 ? 0 : 255);
            px[(y * SIDE + x) * 3 + 1] = (uint8_t)(x ^ y);
            px[(y * SIDE + x) * 3 + 2] = (uint8_t)(x * y);
        }
    CHECK_STATUS(fragtex_tree_from_u8(px, SIDE, SIDE, 3, 0, FRAGTEX_COLOUR_SPACE_SRGB, NULL, &shared_tree),
                 FRAGTEX_OK);
    free(px);
    /* random quads: a centre, two random edge vectors (some anisotropic, some tiny) */
    for (i = 0; i < LOOKUPS; i++) {
        double cs = uniform(&seed) * 4 - 2, ct = uniform(&seed) * 4 - 2;
        double scale = 0.0005 + uniform(&seed) * 0.3;
        double ax = (uniform(&seed) - 0.5) * scale, ay = (uniform(&seed) - 0.5) * scale;
        double bx = (uniform(&seed) - 0.5) * scale * 0.2, by = (uniform(&seed) - 0.5) * scale;
        quads[i][0] = cs - ax - bx; quads[i][1] = ct - ay - by;
        quads[i][2] = cs + ax - bx; quads[i][3] = ct + ay - by;
        quads[i][4] = cs + ax + bx; quads[i][5] = ct + ay + by;
        quads[i][6] = cs - ax + bx; quads[i][7] = ct - ay + by;
        CHECK_STATUS(fragtex_filter_footprint(shared_tree, quads[i], 0.05f, NULL, expected[i], NULL),
                     FRAGTEX_OK);
    }
    /* main thread's own error message, set before the workers run */
    {
        float rgba[4];
        CHECK_STATUS(fragtex_filter_footprint(shared_tree, quads[0], -1.0f, NULL, rgba, NULL),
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
    fragtex_tree_free(shared_tree);
    return check_report();
}
