/* Hostile scene files through fragtex_scene_from_file(_ex): each is an
 * error, never a crash or a hang, in the isolated loader (the default) and
 * in-process; what only a child can stop ends at its time limit; the
 * isolated loader gives what the in-process one gives.
 * Usage: test_scene_guard FIXTURE_DIR SCENES_DIR REGRESSIONS_DIR FAN_OUT_SCENE
 *   REGRESSIONS_DIR is fuzz/regressions/usd; FAN_OUT_SCENE a scene whose
 *   layers fan out only across files (render/tests/data/cross-layer-fan-out).
 *   The isolated loader is found through FRAGTEX_SCENE_LOADER.
 * Prints "N passed, N failed". */
#define _POSIX_C_SOURCE 200809L
#include <dirent.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "fragtex.h"
#include "check.h"

static char path_buf[4096];

static const char *in_dir(const char *dir, const char *name) {
    snprintf(path_buf, sizeof path_buf, "%s/%s", dir, name);
    return path_buf;
}

static double now(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static FragtexSceneLoadOptions opts(uint32_t isolation) {
    FragtexSceneLoadOptions o;
    CHECK_STATUS(fragtex_scene_load_options_default(&o), FRAGTEX_OK);
    o.isolation = isolation;
    return o;
}

/* every regression input, isolated and in-process: an error, no scene */
static void test_hostile_inputs(const char *dir) {
    DIR *d = opendir(dir);
    struct dirent *e;
    int files = 0;
    CHECK(d != NULL);
    if (!d) return;
    while ((e = readdir(d)) != NULL) {
        FragtexSceneLoadOptions in_process = opts(FRAGTEX_SCENE_IN_PROCESS);
        FragtexScene *s = (FragtexScene *)&s;
        FragtexStatus st;
        double t0;
        if (e->d_name[0] == '.') continue;
        files++;
        t0 = now();
        st = fragtex_scene_from_file(in_dir(dir, e->d_name), &s);
        if (st != FRAGTEX_ERR_DECODE)
            fprintf(stderr, "%s isolated: %s (%s)\n", e->d_name, fragtex_status_name((int)st),
                    fragtex_last_error());
        CHECK(st == FRAGTEX_ERR_DECODE);
        CHECK(s == NULL);
        CHECK(strstr(fragtex_last_error(), e->d_name) != NULL);
        CHECK(now() - t0 < 15.0);
        s = (FragtexScene *)&s;
        st = fragtex_scene_from_file_ex(in_dir(dir, e->d_name), &in_process, &s);
        if (st != FRAGTEX_ERR_DECODE)
            fprintf(stderr, "%s in-process: %s (%s)\n", e->d_name, fragtex_status_name((int)st),
                    fragtex_last_error());
        CHECK(st == FRAGTEX_ERR_DECODE);
        CHECK(s == NULL);
        CHECK(strstr(fragtex_last_error(), "refused before reading") != NULL);
    }
    closedir(d);
    CHECK(files >= 10);
}

static void test_time_limit(const char *fan_out) {
    FragtexSceneLoadOptions o = opts(FRAGTEX_SCENE_ISOLATED);
    FragtexScene *s = NULL;
    double t0 = now();
    o.time_limit_ms = 1500;
    CHECK_STATUS(fragtex_scene_from_file_ex(fan_out, &o, &s), FRAGTEX_ERR_LIMIT);
    CHECK(s == NULL);
    CHECK(strstr(fragtex_last_error(), "time limit") != NULL);
    CHECK(now() - t0 < 10.0);
    CHECK(strcmp(fragtex_status_name(FRAGTEX_ERR_LIMIT), "FRAGTEX_ERR_LIMIT") == 0);
}

/* the isolated loader's scene is the in-process one */
static void test_same_scene(const char *scenes) {
    const char *names[] = {"objects.usda", "lit.usda", "horizon.usda"};
    size_t i;
    for (i = 0; i < sizeof names / sizeof names[0]; i++) {
        FragtexSceneLoadOptions in_process = opts(FRAGTEX_SCENE_IN_PROCESS);
        FragtexScene *a = NULL, *b = NULL;
        uint32_t wa = 0, ha = 0, wb = 1, hb = 1, na = 0, nb = 1;
        CHECK_STATUS(fragtex_scene_from_file(in_dir(scenes, names[i]), &a), FRAGTEX_OK);
        CHECK_STATUS(fragtex_scene_from_file_ex(in_dir(scenes, names[i]), &in_process, &b),
                     FRAGTEX_OK);
        if (!a || !b) {
            fragtex_scene_free(a);
            fragtex_scene_free(b);
            continue;
        }
        CHECK_STATUS(fragtex_scene_image_size(a, &wa, &ha), FRAGTEX_OK);
        CHECK_STATUS(fragtex_scene_image_size(b, &wb, &hb), FRAGTEX_OK);
        CHECK(wa == wb && ha == hb && wa > 0);
        CHECK_STATUS(fragtex_scene_warning_count(a, &na), FRAGTEX_OK);
        CHECK_STATUS(fragtex_scene_warning_count(b, &nb), FRAGTEX_OK);
        CHECK(na == nb);
        fragtex_scene_free(a);
        fragtex_scene_free(b);
    }
}

static void test_options(const char *scenes) {
    FragtexSceneLoadOptions o = opts(FRAGTEX_SCENE_ISOLATED);
    FragtexScene *s = NULL;
    const char *objects = "objects.usda";
    char scene[4096];
    snprintf(scene, sizeof scene, "%s/%s", scenes, objects);
    /* defaults: isolated, limits from the library */
    CHECK(o.struct_size == sizeof o);
    CHECK(o.isolation == FRAGTEX_SCENE_ISOLATED);
    CHECK(o.memory_limit == 0 && o.time_limit_ms == 0 && o.loader_path == NULL);
    /* NULL options are the defaults */
    CHECK_STATUS(fragtex_scene_from_file_ex(scene, NULL, &s), FRAGTEX_OK);
    fragtex_scene_free(s);
    s = NULL;
    /* a loader that is not there */
    o.loader_path = "/no/such/fragtex-scene-loader";
    CHECK_STATUS(fragtex_scene_from_file_ex(scene, &o, &s), FRAGTEX_ERR_IO);
    CHECK(strstr(fragtex_last_error(), "fragtex-scene-loader") != NULL);
    CHECK(s == NULL);
    /* in-process needs no loader */
    o.isolation = FRAGTEX_SCENE_IN_PROCESS;
    CHECK_STATUS(fragtex_scene_from_file_ex(scene, &o, &s), FRAGTEX_OK);
    fragtex_scene_free(s);
    s = NULL;
    /* FRAGTEX_SCENE_ISOLATION=off: in-process, the loader never looked for */
    o.isolation = FRAGTEX_SCENE_ISOLATED;
    setenv("FRAGTEX_SCENE_ISOLATION", "off", 1);
    CHECK_STATUS(fragtex_scene_from_file_ex(scene, &o, &s), FRAGTEX_OK);
    unsetenv("FRAGTEX_SCENE_ISOLATION");
    fragtex_scene_free(s);
    s = NULL;
    o.loader_path = NULL;
    /* bad fields */
    o.isolation = 7;
    CHECK_STATUS(fragtex_scene_from_file_ex(scene, &o, &s), FRAGTEX_ERR_INVALID_ARGUMENT);
    o.isolation = FRAGTEX_SCENE_ISOLATED;
    o.reserved = 1;
    CHECK_STATUS(fragtex_scene_from_file_ex(scene, &o, &s), FRAGTEX_ERR_INVALID_ARGUMENT);
    o.reserved = 0;
    o.struct_size = 4;
    CHECK_STATUS(fragtex_scene_from_file_ex(scene, &o, &s), FRAGTEX_ERR_STRUCT_SIZE);
    CHECK_STATUS(fragtex_scene_load_options_default(NULL), FRAGTEX_ERR_NULL_POINTER);
    /* a tiny node bound refuses the scene in the child too */
    o = opts(FRAGTEX_SCENE_ISOLATED);
    o.max_prim_index_nodes = 3;
    CHECK_STATUS(fragtex_scene_from_file_ex(scene, &o, &s), FRAGTEX_ERR_DECODE);
    CHECK(strstr(fragtex_last_error(), "prim-index nodes") != NULL);
}

/* a host that ignores SIGCHLD (children reaped by the kernel) still gets
 * the scene, and the errors */
static void test_sigchld_ignored(const char *scenes, const char *regressions) {
    FragtexScene *s = NULL;
    void (*old)(int) = signal(SIGCHLD, SIG_IGN);
    CHECK_STATUS(fragtex_scene_from_file(in_dir(scenes, "objects.usda"), &s), FRAGTEX_OK);
    CHECK(s != NULL);
    fragtex_scene_free(s);
    s = NULL;
    CHECK_STATUS(fragtex_scene_from_file(in_dir(regressions, "usdz-deflate-bomb.usdz"), &s),
                 FRAGTEX_ERR_DECODE);
    signal(SIGCHLD, old);
}

int main(int argc, char **argv) {
    const char *scenes = argc > 2 ? argv[2] : "examples/scenes";
    const char *regressions = argc > 3 ? argv[3] : "fuzz/regressions/usd";
    const char *fan_out = argc > 4 ? argv[4] : "render/tests/data/cross-layer-fan-out/scene.usda";
    test_hostile_inputs(regressions);
    test_time_limit(fan_out);
    test_same_scene(scenes);
    test_options(scenes);
    test_sigchld_ignored(scenes, regressions);
    return check_report();
}
