// The header compiles as C++17 (extern "C", no C-only constructs) and links.
#include "fragtex.h"

#include <array>
#include <cstdio>
#include <memory>

namespace {
struct TreeDeleter {
    void operator()(FragtexTree *t) const noexcept { fragtex_tree_free(t); }
};
using TreePtr = std::unique_ptr<FragtexTree, TreeDeleter>;
}  // namespace

int main() {
    int passed = 0, failed = 0;
    auto check = [&](bool ok, const char *what) {
        if (ok) {
            ++passed;
        } else {
            ++failed;
            std::fprintf(stderr, "C++ check failed: %s (%s)\n", what, fragtex_last_error());
        }
    };
    const std::array<float, 4> grey{0.5f, 0.5f, 0.5f, 0.5f};
    FragtexTree *raw = nullptr;
    check(fragtex_tree_from_f32(grey.data(), 2, 2, 1, 0, nullptr, &raw) == FRAGTEX_OK, "build");
    TreePtr tree(raw);
    FragtexFilterOptions opt{};
    check(fragtex_filter_options_default(&opt) == FRAGTEX_OK, "defaults");
    opt.wrap_s = FRAGTEX_WRAP_MIRROR;
    const double quad[8] = {0.1, 0.1, 0.9, 0.1, 0.9, 0.9, 0.1, 0.9};
    float rgba[4] = {};
    FragtexFilterStats stats{};
    stats.struct_size = sizeof stats;
    check(fragtex_filter_footprint(tree.get(), quad, 0.05f, &opt, rgba, &stats) == FRAGTEX_OK,
          "filter");
    check(rgba[0] == 0.5f && rgba[3] == 1.0f, "value");
    check(stats.kind == FRAGTEX_KIND_AREA, "stats");
    check(fragtex_filter_derivatives(tree.get(), 0.5, 0.5, 0.1, 0, 0, 0.1, 0.05f, nullptr, rgba,
                                     nullptr) == FRAGTEX_OK,
          "derivatives");
    check(fragtex_abi_version() == FRAGTEX_ABI_VERSION, "abi");
    std::printf("%d passed, %d failed\n", passed, failed);
    return failed == 0 ? 0 : 1;
}
