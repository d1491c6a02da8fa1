// The drop-in proof: a tiny "renderer" of the horizon scene
// (../shared/docs/horizon.md) that makes every texture lookup through
// OIIO::TextureSystem::texture(), on maketx-made .tx files. Its modes differ
// only in the TextureSystem* (and TextureOpt) the lookup goes to:
// OpenImageIO's own (MIP trilinear, anisotropic 16) or fragtex's adapter
// (include/fragtex_oiio.hpp: the one-line swap). Each frame is compared with
// a supersampled reference.
//
// Build (see examples/oiio_host/README.md), after ffi/install.sh PREFIX:
//   c++ -std=c++17 -O2 oiio_host.cpp $(pkg-config --cflags --libs fragtex-oiio) -pthread
// Run:
//   ./oiio_host [--out DIR] [--ref-n N] [--textures checker,zoneplate] [--check]
//
// --check exits 1 unless fragtex's RMSE below the horizon is below
// OpenImageIO trilinear's on the checker texture.

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>
#include <OpenImageIO/imageio.h>
#include <OpenImageIO/texture.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include "fragtex_oiio.hpp"

using namespace OIIO;

namespace {

// ---------------------------------------------------------------- scene
// image size (--width/--height; default 512 x 384); the vertical FOV stays
// 60 degrees, so the aspect A and the per-pixel step K follow the size
int W = 512, H = 384;
double A = 4.0 / 3.0;
const double T = std::tan(30.0 * M_PI / 180.0);
double K = 2.0 * A * T / 512.0;  // dD per pixel step
// camera basis (horizon.md): f, r, u'
const double FY = -0.25 / std::sqrt(1.0 + 0.0625), FZ = 1.0 / std::sqrt(1.0 + 0.0625);
const double UY = FZ, UZ = -FY;  // u' = r x f = (0, f.z, -f.y)
double Y_HORIZON = 192.0 * (1.0 - 0.25 / T);
int FIRST_BELOW = 109;  // rows j >= 109 are below the horizon (at 384 rows)

void set_size(int w, int h) {
    W = w;
    H = h;
    A = (double)w / (double)h;
    K = 2.0 * A * T / (double)w;
    Y_HORIZON = 0.5 * h * (1.0 - 0.25 / T);
    FIRST_BELOW = (int)std::ceil(Y_HORIZON);
}

struct Ray {
    double a, dx, dy, dz;  // D = f + a r + b u'
};

inline Ray ray(double x, double y) {
    double a = (2.0 * x / W - 1.0) * A * T;
    double b = (1.0 - 2.0 * y / H) * T;
    return Ray{a, -a, FY + b * UY, FZ + b * UZ};
}

// (u, v) where the ray through (x, y) hits the plane; false if it misses.
inline bool hit_uv(double x, double y, double &u, double &v) {
    Ray d = ray(x, y);
    if (d.dy >= 0.0) return false;
    double t = -1.0 / d.dy;
    u = (t * d.dx) / 4.0;        // P.x = E.x + t D.x, E.x = 0
    v = (t * d.dz) / 4.0;        // P.z = E.z + t D.z, E.z = 0
    return true;
}

// ---------------------------------------------------------------- textures
constexpr int TEX = 1024;

struct Texture {
    std::string name;
    int size = TEX;               // size x size texels
    std::vector<uint8_t> texels;  // row 0 = top row of the file
    std::string png, tx;

    float texel(double u, double v) const {  // box reconstruction, repeat
        long c = (long)std::floor(size * u) % size, r = (long)std::floor(size * v) % size;
        if (c < 0) c += size;
        if (r < 0) r += size;
        return texels[(size_t)r * size + (size_t)c] / 255.0f;
    }
};

Texture make_checker() {
    Texture t;
    t.name = "checker";
    t.texels.resize((size_t)TEX * TEX);
    for (int r = 0; r < TEX; r++)
        for (int c = 0; c < TEX; c++) t.texels[(size_t)r * TEX + c] = (((c >> 7) + (r >> 7)) % 2 == 0) ? 255 : 0;
    return t;
}

Texture make_zoneplate() {
    Texture t;
    t.name = "zoneplate";
    t.texels.resize((size_t)TEX * TEX);
    for (int r = 0; r < TEX; r++)
        for (int c = 0; c < TEX; c++) {
            double dx = c + 0.5 - 512.0, dy = r + 0.5 - 512.0;
            double v = 0.5 + 0.5 * std::cos(M_PI * (dx * dx + dy * dy) / 1024.0);
            t.texels[(size_t)r * TEX + c] = (uint8_t)std::lround(255.0 * v);
        }
    return t;
}

// A square 8-bit grey texture from a file (--texture NAME=PATH), values
// taken as data (code / 255). Exits on anything else. A .tx file is used
// as it is (e.g. one made with the maketx tool); anything else is turned
// into one.
Texture load_grey(const std::string &name, const std::string &path) {
    Texture t;
    t.name = name;
    auto in = ImageInput::open(path);
    if (!in) {
        std::fprintf(stderr, "cannot read %s: %s\n", path.c_str(), OIIO::geterror().c_str());
        std::exit(2);
    }
    const ImageSpec &spec = in->spec();
    if (spec.width != spec.height || spec.width < 1) {
        std::fprintf(stderr, "%s: texture must be square, got %dx%d\n", path.c_str(), spec.width, spec.height);
        std::exit(2);
    }
    t.size = spec.width;
    std::vector<uint8_t> px((size_t)spec.width * spec.height * spec.nchannels);
    if (!in->read_image(0, 0, 0, spec.nchannels, TypeDesc::UINT8, px.data())) {
        std::fprintf(stderr, "cannot read %s: %s\n", path.c_str(), in->geterror().c_str());
        std::exit(2);
    }
    t.texels.resize((size_t)t.size * t.size);
    for (size_t k = 0; k < t.texels.size(); k++) t.texels[k] = px[k * spec.nchannels];
    if (path.size() > 3 && path.compare(path.size() - 3, 3, ".tx") == 0) t.tx = path;
    return t;
}

bool write_grey_png(const std::string &path, int w, int h, const uint8_t *px) {
    auto out = ImageOutput::create(path);
    if (!out) return false;
    ImageSpec spec(w, h, 1, TypeDesc::UINT8);
    if (!out->open(path, spec)) return false;
    bool ok = out->write_image(TypeDesc::UINT8, px);
    return out->close() && ok;
}

// The PNG and its MIP-mapped .tx (periodic, box filter), made with
// ImageBufAlgo::make_texture(MakeTxTexture): the code of the maketx tool of
// the same OpenImageIO. Both TextureSystems read the .tx.
void prepare(Texture &t, const std::string &dir) {
    if (!t.tx.empty()) return;  // a .tx given with --texture
    t.png = dir + "/" + t.name + ".png";
    t.tx = dir + "/" + t.name + ".tx";
    if (!write_grey_png(t.png, t.size, t.size, t.texels.data())) {
        std::fprintf(stderr, "cannot write %s: %s\n", t.png.c_str(), OIIO::geterror().c_str());
        std::exit(2);
    }
    ImageBuf src(t.png);
    ImageSpec config;
    config.attribute("wrapmodes", "periodic");
    config.attribute("maketx:filtername", "box");
    if (!ImageBufAlgo::make_texture(ImageBufAlgo::MakeTxTexture, src, t.tx, config)) {
        std::fprintf(stderr, "make_texture %s: %s\n", t.tx.c_str(), OIIO::geterror().c_str());
        std::exit(2);
    }
}

// ---------------------------------------------------------------- lookups
// What the renderer knows at a pixel, computed once per pixel by the ray
// work: the centre hit with OpenImageIO's arguments (s, t and the analytic
// screen derivatives).
struct ShadePoint {
    bool hit = false;  // the centre ray hits the plane
    float s = 0, t = 0, dsdx = 0, dtdx = 0, dsdy = 0, dtdy = 0;
};

constexpr float DELTA = 0.05f;  // fragtex's relative accuracy

// THE swap: every lookup is this call; a mode is the TextureSystem* (and
// TextureOpt) it goes to.
struct Mode {
    const char *name;
    TextureSystem *ts;
    TextureOpt *opt;
};

float lookup(const Mode &m, TextureSystem::TextureHandle *h, TextureSystem::Perthread *pt, const ShadePoint &p) {
    if (!p.hit) return 0.0f;
    float r = 0.0f;
    m.ts->texture(h, pt, *m.opt, p.s, p.t, p.dsdx, p.dtdx, p.dsdy, p.dtdy, 1, &r);
    return r;
}

double thread_cpu_seconds() {
    timespec ts;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

// ---------------------------------------------------------------- ray work
void shade_point(int i, int j, ShadePoint &p) {
    double x = i + 0.5, y = j + 0.5;
    Ray d = ray(x, y);
    p.hit = d.dy < 0.0;
    if (p.hit) {
        double t = -1.0 / d.dy;
        p.s = (float)(t * d.dx / 4.0);
        p.t = (float)(t * d.dz / 4.0);
        // analytic ray differentials per one-pixel step (horizon.md)
        p.dsdx = (float)(K / (4.0 * d.dy));
        p.dtdx = 0.0f;
        p.dsdy = (float)(K * UY * d.a / (4.0 * d.dy * d.dy));
        p.dtdy = (float)(-K / (4.0 * d.dy * d.dy));
    }
}

// Returns wall seconds; *cpu gets this thread's CPU seconds (the honest
// figure on a shared machine).
double render(const Mode &m, TextureSystem::TextureHandle *h, TextureSystem::Perthread *pt,
              std::vector<float> &img, double *cpu) {
    img.assign((size_t)W * H, 0.0f);
    ShadePoint p;
    double c0 = thread_cpu_seconds();
    auto t0 = std::chrono::steady_clock::now();
    for (int j = 0; j < H; j++)
        for (int i = 0; i < W; i++) {
            shade_point(i, j, p);
            img[(size_t)j * W + i] = lookup(m, h, pt, p);
        }
    *cpu = thread_cpu_seconds() - c0;
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// ---------------------------------------------------------------- reference
inline uint64_t splitmix(uint64_t &s) {
    uint64_t z = (s += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
}
inline double unit(uint64_t &s) { return (double)(splitmix(s) >> 11) * (1.0 / 9007199254740992.0); }

// Per pixel: mean over n x n jittered strata of the box-reconstructed texel
// hit by D(x, y) (0 for misses).
void reference(const Texture &tex, int n, uint64_t seed, std::vector<float> &img, int threads) {
    img.assign((size_t)W * H, 0.0f);
    auto rows = [&](int j0, int step) {
        for (int j = j0; j < H; j += step) {
            if (j + 1 <= Y_HORIZON) continue;  // every sample misses
            for (int i = 0; i < W; i++) {
                uint64_t s = seed ^ ((uint64_t)j * 0x100000001B3ULL + (uint64_t)i) * 0xD1342543DE82EF95ULL;
                double sum = 0.0;
                for (int a = 0; a < n; a++)
                    for (int b = 0; b < n; b++) {
                        double x = i + (b + unit(s)) / n, y = j + (a + unit(s)) / n, u, v;
                        if (hit_uv(x, y, u, v)) sum += tex.texel(u, v);
                    }
                img[(size_t)j * W + i] = (float)(sum / ((double)n * n));
            }
        }
    };
    std::vector<std::thread> pool;
    for (int k = 0; k < threads; k++) pool.emplace_back(rows, k, threads);
    for (auto &th : pool) th.join();
}

double rmse(const std::vector<float> &a, const std::vector<float> &b, int first_row) {
    double s = 0.0;
    size_t n = 0;
    for (int j = first_row; j < H; j++)
        for (int i = 0; i < W; i++, n++) {
            double d = (double)a[(size_t)j * W + i] - b[(size_t)j * W + i];
            s += d * d;
        }
    return std::sqrt(s / (double)n);
}

// Raw little-endian float32, W x H, row-major, top row first (--float).
void write_float(const std::string &path, const std::vector<float> &img) {
    FILE *f = std::fopen(path.c_str(), "wb");
    if (!f || std::fwrite(img.data(), sizeof(float), img.size(), f) != img.size())
        std::fprintf(stderr, "warning: cannot write %s\n", path.c_str());
    if (f) std::fclose(f);
}

void write_image(const std::string &path, const std::vector<float> &img) {
    std::vector<uint8_t> px(img.size());
    for (size_t k = 0; k < img.size(); k++)
        px[k] = (uint8_t)std::lround(255.0 * std::clamp((double)img[k], 0.0, 1.0));
    if (!write_grey_png(path, W, H, px.data()))
        std::fprintf(stderr, "warning: cannot write %s\n", path.c_str());
}

}  // namespace

int main(int argc, char **argv) {
    std::string out = "oiio_host_out";
    int ref_n = 32;
    bool check = false, floats = false;
    int repeat = 1, width = 512, height = 384;
    std::string textures = "checker,zoneplate", only_modes;
    std::vector<std::pair<std::string, std::string>> files;  // --texture NAME=PATH
    for (int k = 1; k < argc; k++) {
        std::string a = argv[k];
        if (a == "--out" && k + 1 < argc) out = argv[++k];
        else if (a == "--ref-n" && k + 1 < argc) ref_n = std::max(0, std::atoi(argv[++k]));
        else if (a == "--check") check = true;
        else if (a == "--float") floats = true;
        else if (a == "--textures" && k + 1 < argc) textures = argv[++k];
        else if (a == "--modes" && k + 1 < argc) only_modes = argv[++k];
        else if (a == "--repeat" && k + 1 < argc) repeat = std::max(1, std::atoi(argv[++k]));
        else if (a == "--width" && k + 1 < argc) width = std::max(1, std::atoi(argv[++k]));
        else if (a == "--height" && k + 1 < argc) height = std::max(1, std::atoi(argv[++k]));
        else if (a == "--texture" && k + 1 < argc) {
            std::string v = argv[++k];
            size_t eq = v.find('=');
            if (eq == std::string::npos || eq == 0) {
                std::fprintf(stderr, "--texture wants NAME=PATH, got %s\n", v.c_str());
                return 2;
            }
            files.emplace_back(v.substr(0, eq), v.substr(eq + 1));
        } else {
            std::fprintf(stderr,
                         "usage: %s [--out DIR] [--ref-n N (0: no reference)] [--textures checker,zoneplate]\n"
                         "          [--texture NAME=PATH.png ...] [--modes m1,m2] [--width W --height H]\n"
                         "          [--repeat N] [--float] [--check]\n",
                         argv[0]);
            return 2;
        }
    }
    set_size(width, height);
    {
        std::error_code err;
        std::filesystem::create_directories(out, err);
        if (err) {
            std::fprintf(stderr, "cannot create %s: %s\n", out.c_str(), err.message().c_str());
            return 2;
        }
    }
    unsigned hw = std::thread::hardware_concurrency();
    int threads = (int)std::max(1u, std::min(hw, 2u));

    // OpenImageIO's own TextureSystem, and fragtex's adapter (the one-line
    // swap): box magnification (fragtex's default) and exact bilinear.
    TextureSystem *oiio = TextureSystem::create(false);
    oiio->attribute("max_memory_MB", 512.0f);
    fragtex::OiioOptions fo;
    fo.delta = DELTA;
    TextureSystem *frag = fragtex::create_oiio_texture_system(fo);
    fo.magnification = FRAGTEX_MAGNIFICATION_BILINEAR;
    TextureSystem *frag_bilinear = fragtex::create_oiio_texture_system(fo);
    if (!frag || !frag_bilinear) {
        std::fprintf(stderr, "fragtex: %s\n", fragtex_last_error());
        return 2;
    }
    TextureOpt trilinear, aniso;
    for (TextureOpt *o : {&trilinear, &aniso}) {
        o->swrap = o->twrap = TextureOpt::WrapPeriodic;
        o->interpmode = TextureOpt::InterpBilinear;
    }
    trilinear.mipmode = TextureOpt::MipModeTrilinear;
    aniso.mipmode = TextureOpt::MipModeAniso;
    aniso.anisotropic = 16;

    std::printf("fragtex %s (ABI %u), OpenImageIO %s; horizon scene %dx%d, delta %.2f\n",
                fragtex_version(), fragtex_abi_version(), OIIO_VERSION_STRING, W, H, (double)DELTA);
    // The fragtex modes make the very call oiio-aniso16 makes (same
    // TextureOpt); only the TextureSystem* differs. mipmode, interpmode and
    // anisotropic are replaced by fragtex's filter.
    const Mode modes[] = {{"oiio-trilinear", oiio, &trilinear},
                          {"oiio-aniso16", oiio, &aniso},
                          {"fragtex", frag, &aniso},
                          {"fragtex-bilinear", frag_bilinear, &aniso}};
    auto wanted = [&](const char *name) {
        if (only_modes.empty()) return true;
        size_t b = 0;
        while (b <= only_modes.size()) {
            size_t e = only_modes.find(',', b);
            if (e == std::string::npos) e = only_modes.size();
            if (only_modes.compare(b, e - b, name) == 0) return true;
            b = e + 1;
        }
        return false;
    };
    double checker_tri = -1, checker_frag = -1;
    std::printf("%-10s %-16s %9s %9s %12s %10s\n", "texture", "mode", "wall_s", "cpu_s", "rmse_below",
                "rmse_all");
    std::vector<Texture> list;
    for (int which = 0; which < 2; which++) {
        const char *tname = which == 0 ? "checker" : "zoneplate";
        if (textures.find(tname) == std::string::npos) continue;
        list.push_back(which == 0 ? make_checker() : make_zoneplate());
    }
    for (auto &f : files) list.push_back(load_grey(f.first, f.second));
    for (Texture &tex : list) {
        prepare(tex, out);
        std::vector<float> ref, ref2, img;
        if (ref_n > 0) {
            auto t0 = std::chrono::steady_clock::now();
            reference(tex, ref_n, 1, ref, threads);
            reference(tex, ref_n, 2, ref2, threads);
            double rt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
            std::printf("%-10s %-16s %9.3f %9s %12.5f %10.5f   (reference %dx%d strata; self-error = "
                        "RMS(seed1 - seed2)/sqrt2; time for both seeds, %d threads)\n",
                        tex.name.c_str(), "reference", rt, "-", rmse(ref, ref2, FIRST_BELOW) / std::sqrt(2.0),
                        rmse(ref, ref2, 0) / std::sqrt(2.0), ref_n, ref_n, threads);
            write_image(out + "/" + tex.name + "_reference.png", ref);
        }
        for (const Mode &m : modes) {
            if (!wanted(m.name)) continue;
            TextureSystem::Perthread *pt = m.ts->get_perthread_info();
            TextureSystem::TextureHandle *h = m.ts->get_texture_handle(ustring(tex.tx), pt);
            // One lookup before the clock starts opens the file: fragtex
            // reads the .tx and builds its tree then; OpenImageIO reads
            // tiles on demand, so its first frame still reads tiles (the
            // fastest of --repeat frames excludes that).
            float first = 0.0f;
            if (!m.ts->texture(h, pt, *m.opt, 0.5f, 0.5f, 0.01f, 0.0f, 0.0f, 0.01f, 1, &first)) {
                std::fprintf(stderr, "%s: %s: %s\n", m.name, tex.tx.c_str(), m.ts->geterror().c_str());
                return 2;
            }
            // the fastest of --repeat runs (wall and CPU of that run)
            double cpu = 0.0, secs = 1e300;
            for (int r = 0; r < repeat; r++) {
                double c = 0.0;
                double w = render(m, h, pt, img, &c);
                if (w < secs) {
                    secs = w;
                    cpu = c;
                }
            }
            double below = ref_n > 0 ? rmse(img, ref, FIRST_BELOW) : NAN;
            double all = ref_n > 0 ? rmse(img, ref, 0) : NAN;
            std::printf("%-10s %-16s %9.4f %9.4f %12.5f %10.5f\n", tex.name.c_str(), m.name, secs, cpu, below,
                        all);
            std::fflush(stdout);
            write_image(out + "/" + tex.name + "_" + m.name + ".png", img);
            if (floats) write_float(out + "/" + tex.name + "_" + m.name + ".f32", img);
            if (tex.name == "checker" && m.ts == oiio && m.opt == &trilinear) checker_tri = below;
            if (tex.name == "checker" && m.ts == frag) checker_frag = below;
        }
    }
    for (TextureSystem *ts : {frag, frag_bilinear}) {
        FragtexTextureSystemStats st;
        std::memset(&st, 0, sizeof st);
        st.struct_size = sizeof st;
        if (fragtex_texture_system_stats(fragtex::fragtex_texture_system_of(ts), &st) == FRAGTEX_OK &&
            st.lookups > 0)
            std::printf("fragtex%s: %llu lookups on %llu files; opening them (read .tx, build tree and tables) "
                        "took %.3f s, before the clock\n",
                        ts == frag ? "" : "-bilinear", (unsigned long long)st.lookups,
                        (unsigned long long)st.files, st.open_seconds);
    }
    fragtex::destroy_oiio_texture_system(frag);
    fragtex::destroy_oiio_texture_system(frag_bilinear);
    TextureSystem::destroy(oiio);

    bool ok = checker_frag >= 0 && checker_frag < checker_tri;
    // only where it means something: asked for, or both modes ran on the
    // checker with a reference (not in the study's reference-free runs)
    if (check || (checker_frag >= 0 && checker_tri >= 0))
        std::printf("CHECK fragtex RMSE below horizon < oiio-trilinear on checker: %s (%.5f vs %.5f)\n",
                    ok ? "PASS" : "FAIL", checker_frag, checker_tri);
    return (check && !ok) ? 1 : 0;
}
