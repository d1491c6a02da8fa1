/* The texture system by file name through fragtex.h: names, the search
 * path, handles, channels and fill, the quad form, gradients, a UDIM set
 * with a missing tile, missing and unreadable files (missing colour, one
 * error-log line per file), invalidation after rewriting a file, 8 threads
 * on shared names against a single-threaded run, stats, and bad arguments.
 *
 * argv[1]: the directory ffi/tests/support writes the fixtures into:
 *   ts/red.png      8x8 RGB (255, 51, 0)
 *   ts/udim.1001.png, ts/udim.1002.png, ts/udim.1011.png: 4x4 RGB red,
 *                   green, blue (no 1012)
 *   ts/v.png, ts/v_next.png: 4x4 grey 51 and 204
 *   ts/ramp.png     128x4 grey, code 2 x
 *   ts/n0.png .. ts/n3.png: 64x64 grey patterns
 *   junk.png        not a PNG
 * Prints "N passed, N failed". */
#define _POSIX_C_SOURCE 200809L
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fragtex.h"
#include "check.h"

static char dir[4096];

static const char *path(const char *name) {
    static char buf[8][4200];
    static int k = 0;
    k = (k + 1) % 8;
    snprintf(buf[k], sizeof buf[k], "%s/%s", dir, name);
    return buf[k];
}

static int copy_file(const char *from, const char *to) {
    char data[65536];
    size_t n;
    FILE *in = fopen(from, "rb"), *out;
    if (!in) return 0;
    n = fread(data, 1, sizeof data, in);
    fclose(in);
    out = fopen(to, "wb");
    if (!out) return 0;
    if (fwrite(data, 1, n, out) != n) {
        fclose(out);
        return 0;
    }
    return fclose(out) == 0;
}

/* lines in the system's error log (without clearing it) */
static int error_lines(const FragtexTextureSystem *ts) {
    char buf[8192];
    size_t len = 0, i;
    int lines = 0;
    if (fragtex_texture_system_errors(ts, buf, sizeof buf, &len, 0) != FRAGTEX_OK) return -1;
    if (len == 0) return 0;
    for (i = 0; i < len && buf[i]; i++) lines += buf[i] == '\n';
    return lines + 1;
}

/* ------------------------------------------------------------ threads */
enum { QUERIES = 600, THREADS = 8, NAMES = 5 };
static FragtexTextureSystem *shared_ts;
static char names[NAMES][4200];
static float query[QUERIES][6];
static float expected[QUERIES][2];
static FragtexStatus expected_status[QUERIES];

typedef struct {
    int id, mismatches;
} Job;

static void *worker(void *arg) {
    Job *job = (Job *)arg;
    FragtexTextureOpt o;
    int n;
    fragtex_texture_opt_default(&o);
    o.wrap_s = FRAGTEX_TEXTURE_WRAP_PERIODIC;
    o.wrap_t = FRAGTEX_TEXTURE_WRAP_CLAMP;
    for (n = 0; n < QUERIES; n++) {
        int i = (n * (2 * job->id + 1) + 31 * job->id) % QUERIES;
        float out[2];
        FragtexStatus s = fragtex_texture(shared_ts, names[i % NAMES], &o, query[i][0], query[i][1], query[i][2],
                                          query[i][3], query[i][4], query[i][5], 2, out, NULL, NULL);
        if (s != expected_status[i] || memcmp(out, expected[i], sizeof out) != 0) job->mismatches++;
    }
    return NULL;
}

static void threads_test(void) {
    FragtexTextureSystem *single = NULL;
    FragtexTextureOpt o;
    pthread_t th[THREADS];
    Job jobs[THREADS];
    FragtexTextureSystemStats st;
    uint64_t seed = 99;
    int i, k;
    for (k = 0; k < 4; k++) snprintf(names[k], sizeof names[k], "%s/ts/n%d.png", dir, k);
    snprintf(names[4], sizeof names[4], "%s/ts/no_such_file.png", dir);
    for (i = 0; i < QUERIES; i++)
        for (k = 0; k < 6; k++) {
            seed = seed * 6364136223846793005ULL + 1442695040888963407ULL;
            double u = (double)(seed >> 11) / 9007199254740992.0;
            query[i][k] = (float)(k < 2 ? 3.0 * u - 1.0 : (k == 3 || k == 4 ? 0.02 * u - 0.01 : 0.001 + 0.1 * u));
        }
    fragtex_texture_opt_default(&o);
    o.wrap_s = FRAGTEX_TEXTURE_WRAP_PERIODIC;
    o.wrap_t = FRAGTEX_TEXTURE_WRAP_CLAMP;
    CHECK_STATUS(fragtex_texture_system_new(NULL, &single), FRAGTEX_OK);
    for (i = 0; i < QUERIES; i++)
        expected_status[i] = fragtex_texture(single, names[i % NAMES], &o, query[i][0], query[i][1], query[i][2],
                                             query[i][3], query[i][4], query[i][5], 2, expected[i], NULL, NULL);
    CHECK(expected_status[0] == FRAGTEX_OK && expected_status[4] == FRAGTEX_ERR_IO);
    fragtex_texture_system_free(single);

    CHECK_STATUS(fragtex_texture_system_new(NULL, &shared_ts), FRAGTEX_OK);
    for (k = 0; k < THREADS; k++) {
        jobs[k].id = k;
        jobs[k].mismatches = 0;
        CHECK(pthread_create(&th[k], NULL, worker, &jobs[k]) == 0);
    }
    for (k = 0; k < THREADS; k++) {
        pthread_join(th[k], NULL);
        CHECK(jobs[k].mismatches == 0);
    }
    memset(&st, 0, sizeof st);
    st.struct_size = sizeof st;
    CHECK_STATUS(fragtex_texture_system_stats(shared_ts, &st), FRAGTEX_OK);
    CHECK(st.lookups == (uint64_t)THREADS * QUERIES);
    CHECK(st.opens == NAMES); /* each file opened once though 8 threads raced */
    CHECK(st.files_failed == 1);
    CHECK(error_lines(shared_ts) == 1);
    fragtex_texture_system_free(shared_ts);
}

int main(int argc, char **argv) {
    FragtexTextureSystemOptions so;
    FragtexTextureSystem *ts = NULL, *other = NULL;
    FragtexTextureHandle *h = NULL, *h2 = NULL, *hu = NULL;
    FragtexTextureOpt o;
    float out[4], ds[4], dt[4];
    char sp[8400];
    int i;

    if (argc < 2) {
        fprintf(stderr, "usage: %s FIXTURE_DIR\n", argv[0]);
        return 2;
    }
    snprintf(dir, sizeof dir, "%s", argv[1]);

    /* ---- creation, defaults, bad options */
    CHECK_STATUS(fragtex_texture_system_options_default(&so), FRAGTEX_OK);
    CHECK(so.struct_size == sizeof so && so.colour_rule == FRAGTEX_COLOUR_AS_STORED && so.delta == 0.0f);
    CHECK_STATUS(fragtex_texture_system_new(&so, NULL), FRAGTEX_ERR_NULL_POINTER);
    so.delta = -1.0f;
    ts = (FragtexTextureSystem *)1;
    CHECK_STATUS(fragtex_texture_system_new(&so, &ts), FRAGTEX_ERR_INVALID_ARGUMENT);
    CHECK(ts == NULL);
    so.delta = 0.0f;
    so.struct_size = 8;
    CHECK_STATUS(fragtex_texture_system_new(&so, &ts), FRAGTEX_ERR_STRUCT_SIZE);
    fragtex_texture_system_options_default(&so);
    so.colour_rule = 7;
    CHECK_STATUS(fragtex_texture_system_new(&so, &ts), FRAGTEX_ERR_INVALID_ARGUMENT);
    fragtex_texture_system_options_default(&so);
    snprintf(sp, sizeof sp, "%s/nowhere:%s/ts", dir, dir);
    so.search_path = sp;
    so.has_missing_colour = 1;
    so.missing_colour[0] = 0.25f;
    so.missing_colour[1] = 0.5f;
    so.missing_colour[2] = 0.75f;
    so.missing_colour[3] = 1.0f;
    so.max_memory_mb = 64;
    CHECK_STATUS(fragtex_texture_system_new(&so, &ts), FRAGTEX_OK);
    fragtex_texture_system_free(NULL); /* no-op */

    /* ---- names: relative through the search path, values as stored */
    CHECK_STATUS(fragtex_texture_opt_default(&o), FRAGTEX_OK);
    CHECK_STATUS(fragtex_texture(ts, "red.png", &o, 0.5f, 0.5f, 0.1f, 0, 0, 0.1f, 4, out, NULL, NULL), FRAGTEX_OK);
    CHECK(out[0] == 1.0f && out[1] == 0.2f && out[2] == 0.0f);
    CHECK(out[3] == 0.0f); /* past the file's channels: the fill */
    o.fill = 0.7f;
    o.first_channel = 1;
    CHECK_STATUS(fragtex_texture(ts, "red.png", &o, 0.5f, 0.5f, 0.1f, 0, 0, 0.1f, 3, out, NULL, NULL), FRAGTEX_OK);
    CHECK(out[0] == 0.2f && out[1] == 0.0f && out[2] == 0.7f);
    fragtex_texture_opt_default(&o);
    /* NULL options are the defaults */
    CHECK_STATUS(fragtex_texture(ts, path("ts/red.png"), NULL, 0.5f, 0.5f, 0.1f, 0, 0, 0.1f, 3, out, NULL, NULL),
                 FRAGTEX_OK);
    CHECK(out[0] == 1.0f && out[1] == 0.2f);

    /* ---- handles: one per name, the same answers */
    CHECK_STATUS(fragtex_texture_system_handle(ts, "red.png", &h), FRAGTEX_OK);
    CHECK_STATUS(fragtex_texture_system_handle(ts, "red.png", &h2), FRAGTEX_OK);
    CHECK(h != NULL && h == h2);
    CHECK(fragtex_texture_handle_is_udim(h) == 0);
    {
        float a[3], b[3];
        CHECK_STATUS(fragtex_texture(ts, "red.png", &o, 0.3f, 0.6f, 0.05f, 0.01f, -0.02f, 0.07f, 3, a, NULL, NULL),
                     FRAGTEX_OK);
        CHECK_STATUS(fragtex_texture_by_handle(ts, h, &o, 0.3f, 0.6f, 0.05f, 0.01f, -0.02f, 0.07f, 3, b, NULL, NULL),
                     FRAGTEX_OK);
        CHECK(memcmp(a, b, sizeof a) == 0);
    }
    /* a handle of another system is refused */
    CHECK_STATUS(fragtex_texture_system_new(NULL, &other), FRAGTEX_OK);
    CHECK_STATUS(fragtex_texture_by_handle(other, h, &o, 0.5f, 0.5f, 0, 0, 0, 0, 3, out, NULL, NULL),
                 FRAGTEX_ERR_INVALID_ARGUMENT);
    fragtex_texture_system_free(other);

    /* ---- the quad form: the derivative parallelogram as a quad */
    {
        double q[8];
        float a[1], b[1];
        CHECK_STATUS(fragtex_derivatives_quad(0.5, 0.5, 0.3, 0.05, 0.02, 0.2, q), FRAGTEX_OK);
        CHECK_STATUS(fragtex_texture(ts, path("ts/ramp.png"), &o, 0.5f, 0.5f, 0.3f, 0.05f, 0.02f, 0.2f, 1, a, NULL,
                                     NULL),
                     FRAGTEX_OK);
        CHECK_STATUS(fragtex_texture_quad(ts, path("ts/ramp.png"), &o, q, 1, b), FRAGTEX_OK);
        CHECK_NEAR(a[0], b[0], 1e-6);
        CHECK_STATUS(fragtex_texture_quad(ts, path("ts/ramp.png"), &o, NULL, 1, b), FRAGTEX_ERR_NULL_POINTER);
    }

    /* ---- gradients: the ramp's slope in s is 256/255 per tile unit */
    CHECK_STATUS(fragtex_texture(ts, path("ts/ramp.png"), &o, 0.5f, 0.5f, 0.1f, 0, 0, 0.1f, 2, out, ds, dt),
                 FRAGTEX_OK);
    CHECK_NEAR(ds[0], 256.0 / 255.0, 0.02);
    CHECK_NEAR(dt[0], 0.0, 1e-4);
    CHECK(ds[1] == 0.0f && dt[1] == 0.0f); /* a fill channel */
    CHECK_STATUS(fragtex_texture(ts, path("ts/ramp.png"), &o, 0.5f, 0.5f, 0.1f, 0, 0, 0.1f, 2, out, ds, NULL),
                 FRAGTEX_ERR_INVALID_ARGUMENT);

    /* ---- a UDIM set with a missing tile */
    CHECK_STATUS(fragtex_texture_system_handle(ts, "udim.<UDIM>.png", &hu), FRAGTEX_OK);
    CHECK(fragtex_texture_handle_is_udim(hu) == 1);
    CHECK_STATUS(fragtex_texture_by_handle(ts, hu, &o, 0.5f, 0.5f, 0.1f, 0, 0, 0.1f, 3, out, NULL, NULL),
                 FRAGTEX_OK);
    CHECK(out[0] == 1.0f && out[1] == 0.0f && out[2] == 0.0f);
    CHECK_STATUS(fragtex_texture_by_handle(ts, hu, &o, 1.5f, 0.5f, 0.1f, 0, 0, 0.1f, 3, out, NULL, NULL),
                 FRAGTEX_OK);
    CHECK(out[0] == 0.0f && out[1] == 1.0f && out[2] == 0.0f);
    CHECK_STATUS(fragtex_texture(ts, "udim.<UDIM>.png", &o, 0.5f, 1.5f, 0.1f, 0, 0, 0.1f, 3, out, NULL, NULL),
                 FRAGTEX_OK);
    CHECK(out[0] == 0.0f && out[1] == 0.0f && out[2] == 1.0f);
    CHECK(error_lines(ts) == 0);
    for (i = 0; i < 3; i++) {
        CHECK_STATUS(fragtex_texture_by_handle(ts, hu, &o, 1.5f, 1.5f, 0.1f, 0, 0, 0.1f, 3, out, NULL, NULL),
                     FRAGTEX_ERR_IO);
        CHECK(out[0] == 0.25f && out[1] == 0.5f && out[2] == 0.75f); /* the system's missing colour */
        CHECK(strstr(fragtex_last_error(), "udim.1012.png") != NULL);
    }
    CHECK(error_lines(ts) == 1); /* once per file */
    {
        const float mine[3] = {9.0f, 8.0f, 7.0f};
        o.missing_colour = mine;
        CHECK_STATUS(fragtex_texture_by_handle(ts, hu, &o, 1.5f, 1.5f, 0.1f, 0, 0, 0.1f, 3, out, NULL, NULL),
                     FRAGTEX_ERR_IO);
        CHECK(out[0] == 9.0f && out[2] == 7.0f);
        o.missing_colour = NULL;
    }

    /* ---- missing and unreadable files */
    for (i = 0; i < 2; i++) {
        CHECK_STATUS(fragtex_texture(ts, path("ts/none.png"), &o, 0.5f, 0.5f, 0, 0, 0, 0, 4, out, NULL, NULL),
                     FRAGTEX_ERR_IO);
        CHECK(out[0] == 0.25f && out[3] == 1.0f);
        CHECK_STATUS(fragtex_texture(ts, path("junk.png"), &o, 0.5f, 0.5f, 0, 0, 0, 0, 1, out, NULL, NULL),
                     FRAGTEX_ERR_DECODE);
    }
    CHECK(error_lines(ts) == 3);
    {
        char small[8];
        size_t len = 0;
        /* cut to the buffer: not cleared */
        CHECK_STATUS(fragtex_texture_system_errors(ts, small, sizeof small, &len, 1), FRAGTEX_OK);
        CHECK(len > sizeof small && strlen(small) == sizeof small - 1);
        CHECK(error_lines(ts) == 3);
        CHECK_STATUS(fragtex_texture_system_errors(ts, NULL, 4, &len, 0), FRAGTEX_ERR_NULL_POINTER);
    }
    {
        char buf[8192];
        size_t len = 0;
        CHECK_STATUS(fragtex_texture_system_errors(ts, buf, sizeof buf, &len, 1), FRAGTEX_OK);
        CHECK(strstr(buf, "none.png") != NULL && strstr(buf, "junk.png") != NULL);
        CHECK(error_lines(ts) == 0);
    }

    /* ---- invalidation after rewriting a file */
    CHECK(copy_file(path("ts/v.png"), path("ts/v_live.png")));
    CHECK_STATUS(fragtex_texture(ts, path("ts/v_live.png"), &o, 0.5f, 0.5f, 0.2f, 0, 0, 0.2f, 1, out, NULL, NULL),
                 FRAGTEX_OK);
    CHECK(out[0] == 0.2f);
    CHECK(copy_file(path("ts/v_next.png"), path("ts/v_live.png")));
    CHECK_STATUS(fragtex_texture(ts, path("ts/v_live.png"), &o, 0.5f, 0.5f, 0.2f, 0, 0, 0.2f, 1, out, NULL, NULL),
                 FRAGTEX_OK);
    CHECK(out[0] == 0.2f); /* still the texture read before */
    {
        uint64_t n = 99;
        CHECK_STATUS(fragtex_texture_system_invalidate(ts, path("ts/v_live.png"), &n), FRAGTEX_OK);
        CHECK(n == 1);
        CHECK_STATUS(fragtex_texture_system_invalidate(ts, NULL, &n), FRAGTEX_ERR_NULL_POINTER);
    }
    CHECK_STATUS(fragtex_texture(ts, path("ts/v_live.png"), &o, 0.5f, 0.5f, 0.2f, 0, 0, 0.2f, 1, out, NULL, NULL),
                 FRAGTEX_OK);
    CHECK(out[0] == 0.8f);

    /* ---- stats */
    {
        FragtexTextureSystemStats st;
        FragtexTextureFileStats f;
        uint64_t k;
        int found_red = 0;
        memset(&st, 0, sizeof st);
        st.struct_size = sizeof st;
        CHECK_STATUS(fragtex_texture_system_stats(ts, &st), FRAGTEX_OK);
        CHECK(st.udim_patterns == 1);
        /* red.png and its absolute name, ramp, 3 tiles + 1012, none, junk, v_live */
        CHECK(st.files == 10);
        CHECK(st.files_failed == 3 && st.files_open == 7);
        CHECK(st.max_memory_bytes == 64ull << 20);
        CHECK(st.bytes > 0 && st.invalidations == 1);
        for (k = 0; k < st.files; k++) {
            memset(&f, 0, sizeof f);
            f.struct_size = sizeof f;
            CHECK_STATUS(fragtex_texture_system_file_stats(ts, k, &f), FRAGTEX_OK);
            if (strcmp(f.name, "red.png") == 0) {
                found_red = 1;
                CHECK(f.open == 1 && f.width == 8 && f.channels == 3 && strcmp(f.format, "png") == 0);
                CHECK(f.lookups == 4 && f.path != NULL && strstr(f.path, "/ts/red.png") != NULL);
            }
        }
        CHECK(found_red);
        f.struct_size = sizeof f;
        CHECK_STATUS(fragtex_texture_system_file_stats(ts, st.files, &f), FRAGTEX_ERR_INVALID_ARGUMENT);
        f.struct_size = 4;
        CHECK_STATUS(fragtex_texture_system_file_stats(ts, 0, &f), FRAGTEX_ERR_STRUCT_SIZE);
        CHECK_STATUS(fragtex_texture_system_reset_stats(ts), FRAGTEX_OK);
        CHECK_STATUS(fragtex_texture_system_stats(ts, &st), FRAGTEX_OK);
        CHECK(st.lookups == 0 && st.files_open == 7);
    }

    /* ---- bad arguments: statuses, never a crash */
    CHECK_STATUS(fragtex_texture(NULL, "red.png", &o, 0, 0, 0, 0, 0, 0, 1, out, NULL, NULL),
                 FRAGTEX_ERR_NULL_POINTER);
    CHECK_STATUS(fragtex_texture(ts, NULL, &o, 0, 0, 0, 0, 0, 0, 1, out, NULL, NULL), FRAGTEX_ERR_NULL_POINTER);
    CHECK_STATUS(fragtex_texture(ts, "red.png", &o, 0, 0, 0, 0, 0, 0, 0, out, NULL, NULL),
                 FRAGTEX_ERR_INVALID_ARGUMENT);
    CHECK_STATUS(fragtex_texture(ts, "red.png", &o, 0, 0, 0, 0, 0, 0, 1, NULL, NULL, NULL),
                 FRAGTEX_ERR_NULL_POINTER);
    CHECK_STATUS(fragtex_texture_by_handle(ts, NULL, &o, 0, 0, 0, 0, 0, 0, 1, out, NULL, NULL),
                 FRAGTEX_ERR_NULL_POINTER);
    out[0] = 5.0f;
    CHECK_STATUS(fragtex_texture(ts, "red.png", &o, NAN, 0.5f, 0, 0, 0, 0, 1, out, NULL, NULL),
                 FRAGTEX_ERR_NON_FINITE);
    CHECK(out[0] == 0.0f); /* the fill */
    o.wrap_s = 9;
    CHECK_STATUS(fragtex_texture(ts, "red.png", &o, 0.5f, 0.5f, 0, 0, 0, 0, 1, out, NULL, NULL),
                 FRAGTEX_ERR_INVALID_ARGUMENT);
    fragtex_texture_opt_default(&o);
    o.delta = -0.5f;
    CHECK_STATUS(fragtex_texture(ts, "red.png", &o, 0.5f, 0.5f, 0, 0, 0, 0, 1, out, NULL, NULL),
                 FRAGTEX_ERR_INVALID_ARGUMENT);
    fragtex_texture_opt_default(&o);
    o.struct_size = 12;
    CHECK_STATUS(fragtex_texture(ts, "red.png", &o, 0.5f, 0.5f, 0, 0, 0, 0, 1, out, NULL, NULL),
                 FRAGTEX_ERR_STRUCT_SIZE);
    fragtex_texture_opt_default(&o);
    o.reserved = 1;
    CHECK_STATUS(fragtex_texture(ts, "red.png", &o, 0.5f, 0.5f, 0, 0, 0, 0, 1, out, NULL, NULL),
                 FRAGTEX_ERR_INVALID_ARGUMENT);
    CHECK_STATUS(fragtex_texture_system_set_search_path(ts, NULL), FRAGTEX_OK);
    CHECK_STATUS(fragtex_texture_system_handle(ts, NULL, &h), FRAGTEX_ERR_NULL_POINTER);
    CHECK(h == NULL);
    fragtex_texture_system_free(ts);

    threads_test();
    return check_report();
}
