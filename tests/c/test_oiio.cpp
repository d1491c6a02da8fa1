// The OIIO::TextureSystem adapter (include/fragtex_oiio.hpp) against
// OpenImageIO 2.4 itself, on maketx `.tx` files: lookups by name and by
// handle, batched and deprecated forms and their layouts, TextureOpt
// (wrap, firstchannel, fill, missingcolor, widths, subimage), flip_t,
// dresultds/dresultdt, a UDIM set with a missing tile, a missing file,
// invalidation after rewriting a file, 8 threads on shared names against a
// single-threaded run, get_texture_info("resolution") and other forwarded
// calls, files fragtex cannot read forwarded to OpenImageIO, errors and
// stats, and both ways of destroying.
//
// argv[1]: the fixture directory of ffi/tests/support, with `ts/*.tx` made
// from the PNGs there by `maketx` (ffi/tests/oiio_adapter.rs). Run under
// ASan/UBSan with ASAN_OPTIONS=new_delete_type_mismatch=0 (OpenImageIO's
// own TextureSystem::destroy trips that check). Prints "N passed, N failed".

#include "fragtex_oiio.hpp"

#include <OpenImageIO/imageio.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

#include "check.h"

using namespace OIIO;

static std::string dir;
static std::string tx(const char* name) { return dir + "/ts/" + name; }

static bool copy_file(const std::string& from, const std::string& to)
{
    FILE* in = std::fopen(from.c_str(), "rb");
    if (!in) return false;
    std::vector<char> data;
    char buf[65536];
    size_t n;
    while ((n = std::fread(buf, 1, sizeof buf, in)) > 0) data.insert(data.end(), buf, buf + n);
    std::fclose(in);
    FILE* out = std::fopen(to.c_str(), "wb");
    if (!out) return false;
    bool ok = std::fwrite(data.data(), 1, data.size(), out) == data.size();
    return std::fclose(out) == 0 && ok;
}

// One lookup through fragtex's C API directly, for comparison.
static FragtexTextureSystem* g_direct = nullptr;
static bool fragtex_direct(const std::string& name, float s, float t, float dsdx, float dtdx, float dsdy,
                           float dtdy, int n, float* out, uint32_t wrap)
{
    FragtexTextureOpt o;
    fragtex_texture_opt_default(&o);
    o.wrap_s = o.wrap_t = wrap;
    return fragtex_texture(g_direct, name.c_str(), &o, s, t, dsdx, dtdx, dsdy, dtdy, n, out, nullptr, nullptr) ==
           FRAGTEX_OK;
}

static void threads_test(TextureSystem* ts)
{
    const int Q = 400, T = 8;
    std::vector<ustring> names;
    for (int k = 0; k < 4; ++k) names.push_back(ustring(tx(("n" + std::to_string(k) + ".tx").c_str())));
    names.push_back(ustring(tx("udim.<UDIM>.tx")));
    std::vector<float> q(Q * 6);
    uint64_t seed = 7;
    for (float& v : q) {
        seed = seed * 6364136223846793005ULL + 1442695040888963407ULL;
        v = (float)((double)(seed >> 11) / 9007199254740992.0);
    }
    auto query = [&](int i, float* out) {
        TextureOpt o;
        o.swrap = TextureOpt::WrapPeriodic;
        const float* p = &q[(size_t)i * 6];
        return ts->texture(names[(size_t)i % names.size()], o, 2.0f * p[0], 2.0f * p[1], 0.001f + 0.05f * p[2],
                           0.01f * p[3], 0.01f * p[4], 0.001f + 0.05f * p[5], 2, out);
    };
    std::vector<float> want((size_t)Q * 2);
    std::vector<char> want_ok(Q);
    for (int i = 0; i < Q; ++i) want_ok[(size_t)i] = query(i, &want[(size_t)i * 2]);
    std::vector<int> mismatches(T, 0);
    std::vector<std::thread> pool;
    for (int k = 0; k < T; ++k)
        pool.emplace_back([&, k] {
            for (int n = 0; n < Q; ++n) {
                int i = (n * (2 * k + 1) + 13 * k) % Q;
                float out[2];
                bool ok = query(i, out);
                if (ok != (bool)want_ok[(size_t)i] || std::memcmp(out, &want[(size_t)i * 2], sizeof out) != 0)
                    mismatches[(size_t)k]++;
            }
        });
    for (auto& th : pool) th.join();
    for (int k = 0; k < T; ++k) CHECK(mismatches[(size_t)k] == 0);
}

int main(int argc, char** argv)
{
    if (argc < 2) {
        std::fprintf(stderr, "usage: %s FIXTURE_DIR\n", argv[0]);
        return 2;
    }
    dir = argv[1];
    CHECK_STATUS(fragtex_texture_system_new(nullptr, &g_direct), FRAGTEX_OK);
    fragtex::OiioOptions options;
    TextureSystem* ts = fragtex::create_oiio_texture_system(options);
    CHECK(ts != nullptr);
    CHECK(fragtex::is_fragtex_oiio_texture_system(ts));
    CHECK(fragtex::detail::layout_ok(ts));
    CHECK(fragtex::fragtex_texture_system_of(ts) != nullptr);
    TextureSystem* plain = TextureSystem::create(false);
    CHECK(!fragtex::is_fragtex_oiio_texture_system(plain));
    CHECK(fragtex::fragtex_texture_system_of(plain) == nullptr);
    {
        fragtex::OiioOptions bad;
        bad.delta = -1.0f;
        CHECK(fragtex::create_oiio_texture_system(bad) == nullptr);
        bad.delta = 0.05f;
        bad.mode = 9;
        CHECK(fragtex::create_oiio_texture_system(bad) == nullptr);
    }

    // ---- attributes forward; fragtex's own
    CHECK(ts->attribute("max_memory_MB", 64.0f));
    float mm = 0;
    CHECK(ts->getattribute("max_memory_MB", mm) && mm == 64.0f);
    CHECK(ts->attribute("fragtex:delta", 0.02f));
    float d = 0;
    CHECK(ts->getattribute("fragtex:delta", d) && d == 0.02f);
    CHECK(!ts->attribute("fragtex:delta", -1.0f));
    (void)ts->geterror();
    ts->attribute("fragtex:delta", 0.05f);

    // ---- by name: values as stored, the same as OpenImageIO on a constant
    ustring red(tx("red.tx"));
    TextureOpt opt;
    float rgb[4] = {-1, -1, -1, -1}, ref[4] = {-1, -1, -1, -1};
    CHECK(ts->texture(red, opt, 0.5f, 0.5f, 0.1f, 0, 0, 0.1f, 3, rgb));
    CHECK(plain->texture(red, opt, 0.5f, 0.5f, 0.1f, 0, 0, 0.1f, 3, ref));
    CHECK(rgb[0] == 1.0f && rgb[1] == 0.2f && rgb[2] == 0.0f);
    for (int c = 0; c < 3; ++c) CHECK_NEAR(rgb[c], ref[c], 1e-6);
    // channels: fill past the file's, firstchannel
    opt.fill = 0.7f;
    CHECK(ts->texture(red, opt, 0.5f, 0.5f, 0.1f, 0, 0, 0.1f, 4, rgb));
    CHECK(rgb[3] == 0.7f);
    opt.firstchannel = 1;
    CHECK(ts->texture(red, opt, 0.5f, 0.5f, 0.1f, 0, 0, 0.1f, 2, rgb));
    CHECK(rgb[0] == 0.2f && rgb[1] == 0.0f);
    opt = TextureOpt();

    // ---- the filter is fragtex's: equal to the C API on the same file
    ustring n0(tx("n0.tx"));
    {
        float a[1], b[1];
        TextureOpt o;
        o.swrap = o.twrap = TextureOpt::WrapPeriodic;
        CHECK(ts->texture(n0, o, 0.3f, 0.6f, 0.05f, 0.01f, -0.02f, 0.07f, 1, a));
        CHECK(fragtex_direct(n0.string(), 0.3f, 0.6f, 0.05f, 0.01f, -0.02f, 0.07f, 1, b,
                             FRAGTEX_TEXTURE_WRAP_PERIODIC));
        CHECK(a[0] == b[0]);
        // the file's default wrap (maketx: black) halves a footprint half outside
        TextureOpt def;
        float e[1];
        CHECK(ts->texture(ustring(tx("v.tx")), def, 0.0f, 0.5f, 0.5f, 0, 0, 0.5f, 1, e));
        CHECK_NEAR(e[0], 0.1, 1e-6);
        def.swrap = TextureOpt::WrapClamp;
        CHECK(ts->texture(ustring(tx("v.tx")), def, 0.0f, 0.5f, 0.5f, 0, 0, 0.5f, 1, e));
        CHECK_NEAR(e[0], 0.2, 1e-6);
    }

    // ---- by handle: the inner system's handles, the same answers
    TextureSystem::Perthread* pt = ts->get_perthread_info();
    TextureSystem::TextureHandle* h = ts->get_texture_handle(n0, pt);
    CHECK(h != nullptr && ts->good(h) && ts->filename_from_handle(h) == n0);
    {
        float a[1], b[1];
        TextureOpt o;
        CHECK(ts->texture(n0, o, 0.4f, 0.4f, 0.02f, 0, 0, 0.03f, 1, a));
        CHECK(ts->texture(h, pt, o, 0.4f, 0.4f, 0.02f, 0, 0, 0.03f, 1, b));
        CHECK(a[0] == b[0]);
        CHECK(!ts->texture((TextureSystem::TextureHandle*)nullptr, pt, o, 0.4f, 0.4f, 0, 0, 0, 0, 1, b));
        (void)ts->geterror();
    }

    // ---- forwarded: get_texture_info("resolution"), imagespec, miplevels
    {
        int res[2] = {0, 0};
        CHECK(ts->get_texture_info(red, 0, ustring("resolution"), TypeDesc(TypeDesc::INT, 2), res));
        CHECK(res[0] == 8 && res[1] == 8);
        CHECK(ts->get_texture_info(h, pt, 0, ustring("resolution"), TypeDesc(TypeDesc::INT, 2), res));
        CHECK(res[0] == 64 && res[1] == 64);
        int mips = 0;
        CHECK(ts->get_texture_info(h, pt, 0, ustring("miplevels"), TypeInt, &mips) && mips == 7);
        const ImageSpec* spec = ts->imagespec(h, pt);
        CHECK(spec && spec->tile_width > 0);
        CHECK(ts->imagecache() != nullptr);
        CHECK(ts->resolve_filename(red.string()) == red.string());
    }

    // ---- batched: SOA result[c * BatchWidth + lane], masked lanes untouched
    {
        TextureOptBatch bo;
        for (int i = 0; i < Tex::BatchWidth; ++i) {
            bo.sblur[i] = bo.tblur[i] = 0.0f;
            bo.swidth[i] = bo.twidth[i] = 1.0f;
        }
        alignas(Tex::BatchAlign) float s[Tex::BatchWidth], t[Tex::BatchWidth], dx[Tex::BatchWidth],
            z[Tex::BatchWidth];
        for (int i = 0; i < Tex::BatchWidth; ++i) {
            s[i] = 0.05f + 0.06f * i;
            t[i] = 0.5f;
            dx[i] = 0.02f;
            z[i] = 0.0f;
        }
        alignas(Tex::BatchAlign) float out[2 * Tex::BatchWidth];
        for (float& v : out) v = -1;
        Tex::RunMask mask = 0x5;  // lanes 0 and 2
        CHECK(ts->texture(n0, bo, mask, s, t, dx, z, z, dx, 2, out));
        bool match = true;
        for (int i : {0, 2}) {
            float one[2];
            TextureOpt o;
            ts->texture(n0, o, s[i], t[i], dx[i], 0, 0, dx[i], 2, one);
            match &= out[i] == one[0] && out[Tex::BatchWidth + i] == one[1];
        }
        CHECK(match);
        CHECK(out[1] == -1 && out[Tex::BatchWidth + 1] == -1);
        for (float& v : out) v = -1;
        CHECK(ts->texture(h, pt, bo, mask, s, t, dx, z, z, dx, 2, out));
        CHECK(out[0] != -1 && out[1] == -1 && out[2] != -1);
    }

    // ---- deprecated (1.8) Runflag form: AOS result[i * nchannels + c]
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wdeprecated-declarations"
    {
        TextureOptions topt;
        Runflag rf[3] = {RunFlagOn, RunFlagOff, RunFlagOn};
        float ss[3] = {0.1f, 0.5f, 0.9f}, tt[3] = {0.2f, 0.5f, 0.8f}, w = 0.02f, zero = 0.0f;
        float aos[6];
        for (float& v : aos) v = -1;
        CHECK(ts->texture(n0, topt, rf, 0, 3, VaryingRef<float>(ss, sizeof(float)),
                          VaryingRef<float>(tt, sizeof(float)), VaryingRef<float>(&w), VaryingRef<float>(&zero),
                          VaryingRef<float>(&zero), VaryingRef<float>(&w), 2, aos));
        float one[2];
        TextureOpt o;
        ts->texture(n0, o, ss[2], tt[2], w, 0, 0, w, 2, one);
        CHECK(aos[4] == one[0] && aos[5] == one[1]);
        CHECK(aos[2] == -1 && aos[3] == -1);
        for (float& v : aos) v = -1;
        CHECK(ts->texture(h, pt, topt, rf, 0, 3, VaryingRef<float>(ss, sizeof(float)),
                          VaryingRef<float>(tt, sizeof(float)), VaryingRef<float>(&w), VaryingRef<float>(&zero),
                          VaryingRef<float>(&zero), VaryingRef<float>(&w), 2, aos));
        CHECK(aos[4] == one[0] && aos[2] == -1);
    }
#pragma GCC diagnostic pop

    // ---- subimage other than 0: an error, not OpenImageIO's abort
    {
        TextureOpt o;
        o.subimage = 1;
        o.fill = 0.5f;
        float c[2] = {-1, -1};
        CHECK(!ts->texture(red, o, 0.5f, 0.5f, 0, 0, 0, 0, 2, c));
        CHECK(c[0] == 0.5f && c[1] == 0.5f);
        CHECK(ts->has_error());
        CHECK(ts->geterror().find("subimage") != std::string::npos);
    }

    // ---- dresultds / dresultdt on the ramp; flip_t negates t
    {
        ustring ramp(tx("ramp.tx"));
        TextureOpt o;
        float c[1], ds[1], dt[1];
        CHECK(ts->texture(ramp, o, 0.5f, 0.5f, 0.1f, 0, 0, 0.1f, 1, c, ds, dt));
        CHECK_NEAR(ds[0], 256.0 / 255.0, 0.02);
        CHECK_NEAR(dt[0], 0.0, 1e-4);
        // OpenImageIO's own, for the record: the same slope
        float rc[1], rds[1], rdt[1];
        CHECK(plain->texture(ramp, o, 0.5f, 0.5f, 0.1f, 0, 0, 0.1f, 1, rc, rds, rdt));
        CHECK_NEAR(ds[0], rds[0], 0.05);
        ustring ud(tx("v.tx"));
        float only_ds[1] = {-1};
        CHECK(ts->texture(ramp, o, 0.5f, 0.5f, 0.1f, 0, 0, 0.1f, 1, c, only_ds, nullptr));
        CHECK_NEAR(only_ds[0], ds[0], 1e-6);
        (void)ud;
    }
    {
        // flip_t reaches fragtex through the inner system's attribute: t is
        // counted from the bottom
        CHECK(ts->attribute("flip_t", 1));
        int f = 0;
        CHECK(ts->getattribute("flip_t", f) && f == 1);
        TextureOpt o;
        float a[1], b[1], c0[1];
        CHECK(ts->texture(n0, o, 0.3f, 0.2f, 0.01f, 0, 0, 0.01f, 1, a));
        CHECK(ts->attribute("flip_t", 0));
        CHECK(ts->texture(n0, o, 0.3f, 0.8f, 0.01f, 0, 0, 0.01f, 1, b));
        CHECK(ts->texture(n0, o, 0.3f, 0.2f, 0.01f, 0, 0, 0.01f, 1, c0));
        CHECK_NEAR(a[0], b[0], 1e-6);
        CHECK(std::fabs(a[0] - c0[0]) > 0.01f);
    }

    // ---- a UDIM set with a missing tile
    {
        ustring pat(tx("udim.<UDIM>.tx"));
        CHECK(ts->is_udim(pat));
        TextureOpt o;
        float c[3];
        CHECK(ts->texture(pat, o, 0.5f, 0.5f, 0.1f, 0, 0, 0.1f, 3, c) && c[0] == 1.0f && c[1] == 0.0f);
        CHECK(ts->texture(pat, o, 1.5f, 0.5f, 0.1f, 0, 0, 0.1f, 3, c) && c[1] == 1.0f && c[0] == 0.0f);
        CHECK(ts->texture(pat, o, 0.5f, 1.5f, 0.1f, 0, 0, 0.1f, 3, c) && c[2] == 1.0f && c[0] == 0.0f);
        TextureSystem::TextureHandle* uh = ts->get_texture_handle(pat, pt);
        CHECK(ts->is_udim(uh));
        CHECK(ts->texture(uh, pt, o, 1.5f, 0.5f, 0.1f, 0, 0, 0.1f, 3, c) && c[1] == 1.0f);
        // tile 1012 missing: with a missingcolor, that colour and success
        float miss[3] = {0.25f, 0.5f, 0.75f};
        o.missingcolor = miss;
        CHECK(ts->texture(pat, o, 1.5f, 1.5f, 0.1f, 0, 0, 0.1f, 3, c));
        CHECK(c[0] == 0.25f && c[2] == 0.75f);
        // without: the fill and failure, as OpenImageIO
        o.missingcolor = nullptr;
        o.fill = 0.125f;
        CHECK(!ts->texture(pat, o, 1.5f, 1.5f, 0.1f, 0, 0, 0.1f, 3, c));
        CHECK(c[0] == 0.125f && c[2] == 0.125f);
        std::string e = ts->geterror();
        CHECK(e.find("udim.1012.tx") != std::string::npos);
        CHECK(!ts->has_error());
        std::vector<ustring> files;
        int nu = 0, nv = 0;
        ts->inventory_udim(pat, files, nu, nv);  // forwarded
        CHECK(nu == 2 && nv == 2);
    }

    // ---- a missing file: OpenImageIO's rules, one log line per file
    {
        ustring none(tx("none.tx"));
        TextureOpt o;
        float c[2] = {-1, -1}, r2[2] = {-1, -1};
        CHECK(!ts->texture(none, o, 0.5f, 0.5f, 0, 0, 0, 0, 2, c));
        CHECK(!plain->texture(none, o, 0.5f, 0.5f, 0, 0, 0, 0, 2, r2));
        CHECK(c[0] == r2[0] && c[1] == r2[1]);
        CHECK(!ts->texture(none, o, 0.5f, 0.5f, 0, 0, 0, 0, 2, c));
        std::string e = ts->geterror();
        size_t first = e.find("none.tx");
        CHECK(first != std::string::npos);
        (void)plain->geterror();
        float miss[2] = {3.0f, 4.0f};
        o.missingcolor = miss;
        CHECK(ts->texture(none, o, 0.5f, 0.5f, 0, 0, 0, 0, 2, c) && c[0] == 3.0f && c[1] == 4.0f);
    }

    // ---- invalidation after rewriting a file
    {
        std::string live = tx("v_live.tx");
        CHECK(copy_file(tx("v.tx"), live));
        ustring ul(live);
        TextureOpt o;
        float c[1];
        CHECK(ts->texture(ul, o, 0.5f, 0.5f, 0.2f, 0, 0, 0.2f, 1, c) && c[0] == 0.2f);
        CHECK(copy_file(tx("v_next.tx"), live));
        CHECK(ts->texture(ul, o, 0.5f, 0.5f, 0.2f, 0, 0, 0.2f, 1, c) && c[0] == 0.2f);
        ts->invalidate(ul);
        CHECK(ts->texture(ul, o, 0.5f, 0.5f, 0.2f, 0, 0, 0.2f, 1, c) && c[0] == 0.8f);
    }

    // ---- files fragtex cannot decode go to OpenImageIO
    {
        std::string tga = tx("fwd.tga");
        ImageSpec spec(4, 4, 1, TypeDesc::UINT8);
        std::vector<unsigned char> px(16, 153);
        auto out = ImageOutput::create(tga);
        CHECK(out && out->open(tga, spec) && out->write_image(TypeDesc::UINT8, px.data()) && out->close());
        TextureOpt o;
        float c[1] = {-1}, r[1] = {-1};
        CHECK(ts->texture(ustring(tga), o, 0.5f, 0.5f, 0.1f, 0, 0, 0.1f, 1, c));
        CHECK(plain->texture(ustring(tga), o, 0.5f, 0.5f, 0.1f, 0, 0, 0.1f, 1, r));
        CHECK(c[0] == r[0] && std::fabs(c[0] - 0.6f) < 1e-6f);
        int forwarded = 0;
        CHECK(ts->getattribute("fragtex:forwarded_lookups", forwarded) && forwarded == 1);
    }

    // ---- 8 threads on shared names equal one thread (names, UDIM tiles)
    threads_test(ts);

    // ---- stats: OpenImageIO's and fragtex's
    {
        std::string st = ts->getstats(2, false);
        CHECK(st.find("fragtex texture system") != std::string::npos);
        CHECK(st.find("n0.tx") != std::string::npos);
        FragtexTextureSystemStats fs;
        std::memset(&fs, 0, sizeof fs);
        fs.struct_size = sizeof fs;
        CHECK(fragtex_texture_system_stats(fragtex::fragtex_texture_system_of(ts), &fs) == FRAGTEX_OK);
        CHECK(fs.lookups > 3000 && fs.files_failed >= 2);
        ts->reset_stats();
        fragtex_texture_system_stats(fragtex::fragtex_texture_system_of(ts), &fs);
        CHECK(fs.lookups == 0);
    }

    // ---- destroying: ours, and OpenImageIO's destroy on a second adapter
    (void)ts->geterror();
    fragtex::destroy_oiio_texture_system(ts);
    TextureSystem* second = fragtex::create_oiio_texture_system();
    float c[3];
    TextureOpt o;
    CHECK(second->texture(red, o, 0.5f, 0.5f, 0.1f, 0, 0, 0.1f, 3, c) && c[0] == 1.0f);
    TextureSystem::destroy(second);  // must not deadlock
    TextureSystem* third = fragtex::create_oiio_texture_system();
    TextureSystem::destroy(third, /*teardown_imagecache=*/true);
    fragtex::destroy_oiio_texture_system(nullptr);
    TextureSystem::destroy(plain, true);
    fragtex_texture_system_free(g_direct);
    return check_report();
}
