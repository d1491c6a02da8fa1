/* C tests of packed tree files (.ftree) through include/fragtex.h: save,
 * open in place (memory-mapped), lookups equal to the in-memory tree's bit
 * for bit, and clear statuses for missing, truncated and corrupted files.
 * Usage: test_packed SCRATCH_DIR. Prints "N passed, N failed". */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fragtex.h"
#include "check.h"

static const char *dir = ".";

/* Copy `src` to `dst`, keeping `keep` bytes and flipping byte `flip`
 * (if < keep). Returns 0 on success. */
static int copy_damaged(const char *src, const char *dst, long keep, long flip) {
    FILE *in = fopen(src, "rb"), *out = fopen(dst, "wb");
    long i;
    int c;
    if (!in || !out) {
        if (in) fclose(in);
        if (out) fclose(out);
        return -1;
    }
    for (i = 0; i < keep && (c = fgetc(in)) != EOF; i++) {
        if (i == flip) c ^= 0x40;
        fputc(c, out);
    }
    fclose(in);
    fclose(out);
    return 0;
}

int main(int argc, char **argv) {
    enum { W = 37, H = 23 };
    float px[W * H * 3];
    char path[4096], bad[4096];
    FragtexTree *mem = NULL, *map = NULL, *viafile = NULL;
    uint32_t mapped = 7;
    uint64_t n_mem = 0, n_map = 0;
    int i;
    long size;
    if (argc > 1) dir = argv[1];
    for (i = 0; i < W * H * 3; i++) px[i] = (float)((i * 7919) % 101) / 100.0f;
    CHECK_STATUS(fragtex_tree_from_f32(px, W, H, 3, 0, NULL, &mem), FRAGTEX_OK);

    snprintf(path, sizeof path, "%s/rgb.ftree", dir);
    CHECK_STATUS(fragtex_tree_save_packed(mem, path), FRAGTEX_OK);
    CHECK_STATUS(fragtex_tree_open_packed(path, &map), FRAGTEX_OK);
    CHECK_STATUS(fragtex_tree_is_mapped(map, &mapped), FRAGTEX_OK);
    CHECK(mapped == 1);
    CHECK_STATUS(fragtex_tree_is_mapped(mem, &mapped), FRAGTEX_OK);
    CHECK(mapped == 0);
    CHECK_STATUS(fragtex_tree_node_count(mem, &n_mem), FRAGTEX_OK);
    CHECK_STATUS(fragtex_tree_node_count(map, &n_map), FRAGTEX_OK);
    CHECK(n_mem == n_map && n_mem > 1);
    CHECK_STATUS(fragtex_tree_from_file(path, NULL, &viafile), FRAGTEX_OK);

    /* the same lookups, bit for bit */
    for (i = 0; i < 200; i++) {
        double s = (double)(i % 17) / 7.3 - 0.4, t = (double)(i % 13) / 5.1 - 0.7;
        double d = 0.001 * (1 + i % 50);
        double q[8] = {s, t, s + d, t + 0.3 * d, s + 1.2 * d, t + d, s - 0.2 * d, t + 0.8 * d};
        float a[4], b[4], c[4];
        CHECK_STATUS(fragtex_filter_footprint(mem, q, 0.05f, NULL, a, NULL), FRAGTEX_OK);
        CHECK_STATUS(fragtex_filter_footprint(map, q, 0.05f, NULL, b, NULL), FRAGTEX_OK);
        CHECK_STATUS(fragtex_filter_footprint(viafile, q, 0.05f, NULL, c, NULL), FRAGTEX_OK);
        CHECK(memcmp(a, b, sizeof a) == 0 && memcmp(a, c, sizeof a) == 0);
    }
    fragtex_tree_free(viafile);
    fragtex_tree_free(map);

    /* damaged copies: truncated at several lengths, one byte flipped */
    size = check_file_size(path);
    CHECK(size > 64);
    snprintf(bad, sizeof bad, "%s/bad.ftree", dir);
    {
        long cuts[] = {0, 1, 8, 63, 64, 65, size / 2, size - 1};
        for (i = 0; i < (int)(sizeof cuts / sizeof cuts[0]); i++) {
            FragtexStatus s;
            map = (FragtexTree *)1;
            CHECK(copy_damaged(path, bad, cuts[i], -1) == 0);
            s = fragtex_tree_open_packed(bad, &map);
            CHECK(s == FRAGTEX_ERR_DECODE);
            CHECK(map == NULL);
            CHECK(strlen(fragtex_last_error()) > 0);
        }
        for (i = 0; i < 40; i++) {
            long flip = (long)i * (size - 1) / 39;
            map = (FragtexTree *)1;
            CHECK(copy_damaged(path, bad, size, flip) == 0);
            CHECK_STATUS(fragtex_tree_open_packed(bad, &map), FRAGTEX_ERR_DECODE);
            CHECK(map == NULL);
        }
    }
    remove(bad);
    remove(path);

    /* missing file, NULL arguments, unwritable destination */
    snprintf(bad, sizeof bad, "%s/does-not-exist.ftree", dir);
    CHECK_STATUS(fragtex_tree_open_packed(bad, &map), FRAGTEX_ERR_IO);
    CHECK(strstr(fragtex_last_error(), "does-not-exist") != NULL);
    CHECK_STATUS(fragtex_tree_open_packed(NULL, &map), FRAGTEX_ERR_NULL_POINTER);
    CHECK_STATUS(fragtex_tree_open_packed(path, NULL), FRAGTEX_ERR_NULL_POINTER);
    CHECK_STATUS(fragtex_tree_save_packed(NULL, path), FRAGTEX_ERR_NULL_POINTER);
    CHECK_STATUS(fragtex_tree_save_packed(mem, NULL), FRAGTEX_ERR_NULL_POINTER);
    CHECK_STATUS(fragtex_tree_save_packed(mem, "/nonexistent-dir/x.ftree"), FRAGTEX_ERR_IO);
    CHECK_STATUS(fragtex_tree_is_mapped(NULL, &mapped), FRAGTEX_ERR_NULL_POINTER);
    fragtex_tree_free(mem);
    return check_report();
}
