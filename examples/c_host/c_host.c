/* The smallest fragtex host: load a texture (or make a checker), filter one
 * pixel footprint, print the colour.
 *
 *   cc c_host.c $(pkg-config --cflags --libs fragtex) -o c_host
 *   ./c_host [texture.png|.jpg|.exr|.svg]
 */
#include <stdio.h>

#include <fragtex.h>

int main(int argc, char **argv) {
    FragtexTree *tree = NULL;
    FragtexStatus st;
    if (argc > 1) {
        st = fragtex_tree_from_file(argv[1], NULL, &tree);
    } else {
        static unsigned char checker[64 * 64];
        int x, y;
        for (y = 0; y < 64; y++)
            for (x = 0; x < 64; x++) checker[y * 64 + x] = ((x / 8 + y / 8) % 2) ? 0 : 255;
        st = fragtex_tree_from_u8(checker, 64, 64, 1, 64, FRAGTEX_COLOUR_SPACE_LINEAR, NULL, &tree);
    }
    if (st != FRAGTEX_OK) {
        fprintf(stderr, "fragtex: %s\n", fragtex_last_error());
        return 1;
    }

    /* A pixel's footprint: its four corners in texture space (s, t), in
     * order around the pixel. Here a long thin sliver, as seen at grazing
     * angles. */
    const double quad[8] = {0.10, 0.20, 0.55, 0.24, 0.56, 0.27, 0.11, 0.23};
    float rgba[4];
    st = fragtex_filter_footprint(tree, quad, 0.05f, NULL, rgba, NULL);
    if (st != FRAGTEX_OK) {
        fprintf(stderr, "fragtex: %s\n", fragtex_last_error());
        fragtex_tree_free(tree);
        return 1;
    }
    printf("fragtex %s: rgba = %.6f %.6f %.6f %.6f\n", fragtex_version(), rgba[0], rgba[1], rgba[2],
           rgba[3]);
    fragtex_tree_free(tree);
    return 0;
}
