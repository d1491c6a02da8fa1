/* C tests of the process's open-thread setting through include/fragtex.h:
 * the setter accepts 0 (all cores), 1 (the default) and n (capped at 64)
 * and the getter reads it back; a packed file opened after each setting
 * looks up what the tree built in memory does, bit for bit; a damaged file
 * is refused with the same message on 1 and on 4 threads.
 * Usage: test_open_threads SCRATCH_DIR. Prints "N passed, N failed". */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fragtex.h"
#include "check.h"

/* Copy `src` to `dst` with bytes `flip[0..n]` xor-ed with 0x20. Returns 0
 * on success. */
static int copy_flipped(const char *src, const char *dst, const long *flip, int n) {
    FILE *in = fopen(src, "rb"), *out = fopen(dst, "wb");
    long i;
    int c, k;
    if (!in || !out) {
        if (in) fclose(in);
        if (out) fclose(out);
        return -1;
    }
    for (i = 0; (c = fgetc(in)) != EOF; i++) {
        for (k = 0; k < n; k++)
            if (i == flip[k]) c ^= 0x20;
        fputc(c, out);
    }
    fclose(in);
    fclose(out);
    return 0;
}

int main(int argc, char **argv) {
    enum { W = 300, H = 200 };
    static float px[W * H];
    const char *dir = argc > 1 ? argv[1] : ".";
    char path[4096], bad[4096], first[1024] = "";
    FragtexTree *mem = NULL, *map = NULL;
    uint32_t threads = 99;
    const uint32_t settings[] = {0, 1, 4};
    long size, flips[2];
    int i, s;

    /* the library's default, the setter's range, the getter */
    CHECK_STATUS(fragtex_texture_cache_open_threads(&threads), FRAGTEX_OK);
    CHECK(threads == 1);
    CHECK_STATUS(fragtex_texture_cache_open_threads(NULL), FRAGTEX_ERR_NULL_POINTER);
    for (s = 0; s < 3; s++) {
        CHECK_STATUS(fragtex_texture_cache_set_open_threads(settings[s]), FRAGTEX_OK);
        CHECK_STATUS(fragtex_texture_cache_open_threads(&threads), FRAGTEX_OK);
        CHECK(threads == settings[s]);
    }
    CHECK_STATUS(fragtex_texture_cache_set_open_threads(1000), FRAGTEX_OK);
    CHECK_STATUS(fragtex_texture_cache_open_threads(&threads), FRAGTEX_OK);
    CHECK(threads == 64);

    for (i = 0; i < W * H; i++) px[i] = (float)((i * 7919) % 101) / 100.0f;
    CHECK_STATUS(fragtex_tree_from_f32(px, W, H, 1, 0, NULL, &mem), FRAGTEX_OK);
    snprintf(path, sizeof path, "%s/open-threads.ftree", dir);
    CHECK_STATUS(fragtex_tree_save_packed(mem, path), FRAGTEX_OK);

    /* the same lookups, bit for bit, whatever the setting */
    for (s = 0; s < 3; s++) {
        CHECK_STATUS(fragtex_texture_cache_set_open_threads(settings[s]), FRAGTEX_OK);
        map = NULL;
        CHECK_STATUS(fragtex_tree_open_packed(path, &map), FRAGTEX_OK);
        if (!map) continue;
        for (i = 0; i < 100; i++) {
            double u = (double)(i % 17) / 7.3 - 0.4, v = (double)(i % 13) / 5.1 - 0.7;
            double d = 0.002 * (1 + i % 40);
            double q[8] = {u, v, u + d, v + 0.3 * d, u + 1.2 * d, v + d, u - 0.2 * d, v + 0.8 * d};
            float a[4], b[4];
            CHECK_STATUS(fragtex_filter_footprint(mem, q, 0.05f, NULL, a, NULL), FRAGTEX_OK);
            CHECK_STATUS(fragtex_filter_footprint(map, q, 0.05f, NULL, b, NULL), FRAGTEX_OK);
            CHECK(memcmp(a, b, sizeof a) == 0);
        }
        fragtex_tree_free(map);
    }

    /* two bytes damaged: one message on 1 and on 4 threads */
    size = check_file_size(path);
    CHECK(size > 4096);
    flips[0] = size / 3;
    flips[1] = size - 9;
    snprintf(bad, sizeof bad, "%s/open-threads-bad.ftree", dir);
    CHECK(copy_flipped(path, bad, flips, 2) == 0);
    for (s = 1; s < 3; s++) {
        CHECK_STATUS(fragtex_texture_cache_set_open_threads(settings[s]), FRAGTEX_OK);
        map = (FragtexTree *)1;
        CHECK_STATUS(fragtex_tree_open_packed(bad, &map), FRAGTEX_ERR_DECODE);
        CHECK(map == NULL);
        if (s == 1) {
            snprintf(first, sizeof first, "%s", fragtex_last_error());
            CHECK(strstr(first, "checksum mismatch") != NULL);
        } else {
            CHECK(strcmp(first, fragtex_last_error()) == 0);
        }
    }
    CHECK_STATUS(fragtex_texture_cache_set_open_threads(1), FRAGTEX_OK);
    remove(bad);
    remove(path);
    fragtex_tree_free(mem);
    return check_report();
}
