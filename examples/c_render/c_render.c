/* Render a USD scene through the fragtex C ABI: load it, render into a
 * float RGBA buffer with the fragment filter, write the image with the
 * library (PNG, sRGB; or EXR, linear, by extension) and print the stats.
 *
 *   cc c_render.c $(pkg-config --cflags --libs fragtex) -o c_render
 *   ./c_render [SCENE [OUT.png|OUT.exr [WIDTH HEIGHT]]]
 *
 * Defaults: examples/scenes/horizon.usda, horizon.png, the scene's size
 * (512 x 384 for the horizon scene). */
#include <stdio.h>
#include <stdlib.h>

#include <fragtex.h>

static int fail(const char *what) {
    fprintf(stderr, "c_render: %s: %s\n", what, fragtex_last_error());
    return 1;
}

int main(int argc, char **argv) {
    const char *scene_path = argc > 1 ? argv[1] : "examples/scenes/horizon.usda";
    const char *out_path = argc > 2 ? argv[2] : "horizon.png";
    FragtexScene *scene = NULL;
    FragtexRenderOptions opt;
    FragtexRenderStats st;
    uint32_t w, h, i, warnings = 0;
    float *rgba;
    double sum = 0.0;

    if (!fragtex_has_render()) {
        fprintf(stderr, "c_render: libfragtex was built without the render feature\n");
        return 1;
    }
    if (fragtex_scene_from_file(scene_path, &scene) != FRAGTEX_OK) return fail(scene_path);
    fragtex_scene_warning_count(scene, &warnings);
    for (i = 0; i < warnings; i++) {
        const char *msg = NULL;
        if (fragtex_scene_warning(scene, i, &msg) == FRAGTEX_OK) fprintf(stderr, "warning: %s\n", msg);
    }

    fragtex_render_options_default(&opt);
    opt.filter = FRAGTEX_RENDER_FILTER_FRAGMENT;
    opt.delta = 0.05f;
    if (argc > 4) {
        opt.width = (uint32_t)strtoul(argv[3], NULL, 10);
        opt.height = (uint32_t)strtoul(argv[4], NULL, 10);
    }
    if (fragtex_render_output_size(scene, &opt, &w, &h) != FRAGTEX_OK) {
        fragtex_scene_free(scene);
        return fail("options");
    }
    rgba = malloc(sizeof(float) * 4 * (size_t)w * h);
    if (!rgba) {
        fragtex_scene_free(scene);
        fprintf(stderr, "c_render: out of memory\n");
        return 1;
    }
    st.struct_size = sizeof st;
    if (fragtex_render(scene, &opt, rgba, 4 * (size_t)w * h, &st) != FRAGTEX_OK ||
        fragtex_image_write(out_path, rgba, w, h, 8) != FRAGTEX_OK) {
        free(rgba);
        fragtex_scene_free(scene);
        return fail("render");
    }
    for (i = 0; i < w * h; i++) sum += rgba[4 * i];

    printf("fragtex %s: %s -> %s, %ux%u, %u threads\n", fragtex_version(), scene_path, out_path,
           w, h, st.threads);
    printf("time: %.3f s (textures %.3f, bvh %.3f, corner rays %.3f, pixels %.3f)\n",
           st.time_total, st.time_load_textures, st.time_build_bvh, st.time_corner_rays,
           st.time_pixels);
    printf("rays: %llu corner, %llu subdivision, %llu sample, %llu shadow\n",
           (unsigned long long)st.rays_corner, (unsigned long long)st.rays_subdivision,
           (unsigned long long)st.rays_sample, (unsigned long long)st.rays_shadow);
    printf("lookups: %llu, %.2f fragments/lookup; pixels subdivided: %llu of %llu\n",
           (unsigned long long)st.lookups, st.mean_fragments,
           (unsigned long long)st.pixels_subdivided, (unsigned long long)st.pixels);
    printf("effects: %u lights, shading %s, shadows %s; warnings %u\n", st.lights,
           st.shading ? "on" : "off", st.shadows ? "on" : "off", st.warnings);
    printf("mean red: %.6f\n", sum / ((double)w * h));

    free(rgba);
    fragtex_scene_free(scene);
    return 0;
}
