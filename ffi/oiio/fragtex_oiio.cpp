// fragtex behind OpenImageIO 2.4's abstract TextureSystem (see
// include/fragtex_oiio.hpp for what it does; this file is how).
//
// The adapter answers the six 2D texture() overloads through fragtex's C
// texture system (include/fragtex.h) and forwards the other 60 pure virtuals
// to an inner OpenImageIO TextureSystem. Handles are the inner system's; a
// thread-local table maps them (and ustring names) to fragtex handles, so
// the hot path takes no lock of ours.
//
// OpenImageIO 2.4 traps this file works around (found by prototyping, see
// the comments at each):
// - TextureSystem's operator delete is private and empty;
// - TextureSystem::destroy(ts) holds a global non-recursive lock while it
//   deletes ts, so our destructor must not call destroy(inner) then;
// - TextureSystem::destroy(ts, true) reads and writes ts's first data
//   members as if ts were its own implementation class;
// - a subimage out of range aborts inside OpenImageIO.

#include "fragtex_oiio.hpp"

#include <OpenImageIO/imagecache.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <mutex>
#include <string>
#include <unordered_map>
#include <vector>

namespace fragtex {
namespace {

using OIIO::ImageCache;
using OIIO::ImageSpec;
using OIIO::Runflag;
using OIIO::string_view;
using OIIO::TextureOpt;
using OIIO::TextureOptBatch;
using OIIO::TextureOptions;
using OIIO::TypeDesc;
using OIIO::ustring;
using OIIO::V3fParam;
template <class T> using VaryingRef = OIIO::VaryingRef<T>;
namespace Tex = OIIO::Tex;

// True while destroy_oiio_texture_system deletes an adapter on this thread:
// then, and only then, the destructor may destroy the inner system at once.
thread_local bool t_in_our_destroy = false;

// Inner systems of adapters deleted by OIIO::TextureSystem::destroy (which
// holds its global lock while our destructor runs): destroyed later, on the
// next create/destroy of an adapter, or at exit.
struct Parked {
    std::mutex mutex;
    std::vector<OIIO::TextureSystem*> list;
    void drain()
    {
        std::vector<OIIO::TextureSystem*> todo;
        {
            std::lock_guard<std::mutex> lock(mutex);
            todo.swap(list);
        }
        // teardown_imagecache = true: an unshared 2.4 system leaks the image
        // cache it created unless asked to free it (LSan). A caller's cache
        // is not owned, so only the pointer is cleared.
        for (auto* ts : todo) OIIO::TextureSystem::destroy(ts, /*teardown_imagecache=*/true);
    }
    ~Parked() { drain(); }
};

Parked& parked()
{
    static Parked p;
    return p;
}

std::atomic<uint64_t> g_next_id{1};

// What one name or inner handle stands for on the fragtex side.
struct Resolved {
    FragtexTextureHandle* handle = nullptr;
    uint64_t generation = 0;
    bool forward = false;  // fragtex cannot decode it: ask OpenImageIO
};

struct Key {
    uint64_t owner;
    const void* p;
    bool operator==(const Key& o) const { return owner == o.owner && p == o.p; }
};
struct KeyHash {
    size_t operator()(const Key& k) const
    {
        return std::hash<const void*>()(k.p) ^ (std::hash<uint64_t>()(k.owner) * 0x9E3779B97F4A7C15ULL);
    }
};

// Per thread: (adapter id, ustring chars or inner handle) -> Resolved. Ids
// are never reused, so entries of a destroyed adapter are never hit again.
thread_local std::unordered_map<Key, Resolved, KeyHash> t_resolved;
// The last entry used on this thread (map nodes never move or go away).
struct Last {
    Key key{0, nullptr};
    Resolved* r = nullptr;
};
thread_local Last t_last;

FragtexTextureWrap wrap_of(int w)
{
    switch (w) {
    case TextureOpt::WrapBlack: return FRAGTEX_TEXTURE_WRAP_BLACK;
    case TextureOpt::WrapClamp: return FRAGTEX_TEXTURE_WRAP_CLAMP;
    case TextureOpt::WrapPeriodic:
    case TextureOpt::WrapPeriodicPow2:
    case TextureOpt::WrapPeriodicSharedBorder: return FRAGTEX_TEXTURE_WRAP_PERIODIC;
    case TextureOpt::WrapMirror: return FRAGTEX_TEXTURE_WRAP_MIRROR;
    default: return FRAGTEX_TEXTURE_WRAP_DEFAULT;
    }
}

// OpenImageIO's swidth/twidth of 0 collapse the footprint (a point sample);
// fragtex reads 0 as "default 1", so pass the smallest positive width.
float width_of(float w)
{
    w = std::fabs(w);
    return w > 0.0f ? w : 1e-30f;
}

// The per-lookup fields of TextureOpt / TextureOptBatch lanes that fragtex
// uses; everything else is the same for a whole call.
struct Point {
    int firstchannel;
    int subimage;
    ustring subimagename;
    int swrap, twrap;
    float sblur, tblur, swidth, twidth, fill;
    const float* missingcolor;
};

Point point_of(const TextureOpt& o)
{
    return Point{o.firstchannel, o.subimage, o.subimagename, (int)o.swrap, (int)o.twrap, o.sblur, o.tblur,
                 o.swidth, o.twidth, o.fill, o.missingcolor};
}

Point point_of(const TextureOptBatch& o, int lane)
{
    return Point{o.firstchannel, o.subimage, o.subimagename, (int)o.swrap, (int)o.twrap, o.sblur[lane],
                 o.tblur[lane], o.swidth[lane], o.twidth[lane], o.fill, o.missingcolor};
}

class FragtexOiioTextureSystem final : public OIIO::TextureSystem {
public:
    // DECOYS, must stay the first data members (offsets 8 and 16, right
    // after the vptr): OpenImageIO 2.4's TextureSystem::destroy(ts, true)
    // treats ts as its own pvt::TextureSystemImpl and, before any virtual
    // call, reads the bool at +16 (m_imagecache_owner: if set it destroys
    // the ImageCache* at +8) and stores nullptr at +8. With these decoys
    // that path does nothing on the adapter.
    void* m_decoy_imagecache = nullptr;
    bool m_decoy_imagecache_owner = false;

    FragtexOiioTextureSystem(FragtexTextureSystem* fts, OIIO::TextureSystem* inner, const OiioOptions& o)
        : m_fts(fts), m_inner(inner), m_id(g_next_id.fetch_add(1)), m_delta(o.delta),
          m_magnification(o.magnification), m_mode(o.mode), m_budget(o.budget),
          m_forward_unreadable(o.forward_unreadable)
    {
        fragtex_texture_opt_default(&m_base_opt);
        m_base_opt.mode = m_mode;
        m_base_opt.magnification = m_magnification;
        m_base_opt.budget = m_budget;
        refresh_attributes();
    }

    ~FragtexOiioTextureSystem() override
    {
        fragtex_texture_system_free(m_fts);
        m_fts = nullptr;
        if (t_in_our_destroy) {
            OIIO::TextureSystem::destroy(m_inner, /*teardown_imagecache=*/true);
        } else {
            // Deleted by OIIO::TextureSystem::destroy, which holds its global
            // spin lock now: destroying the inner system here would deadlock.
            std::lock_guard<std::mutex> lock(parked().mutex);
            parked().list.push_back(m_inner);
        }
        m_inner = nullptr;
    }

    // The base declares `void operator delete(void*) {}` private (and
    // empty): the deleting destructor needs an accessible one that frees.
    static void* operator new(std::size_t n) { return ::operator new(n); }
    static void operator delete(void* p) { ::operator delete(p); }

    // The base's non-virtual get_texture_handle(const std::wstring&) is
    // hidden by our override; keep it callable on the derived type.
    using OIIO::TextureSystem::get_texture_handle;

    FragtexTextureSystem* fts() const { return m_fts; }
    bool layout_ok() const
    {
        auto base = reinterpret_cast<const char*>(static_cast<const OIIO::TextureSystem*>(this));
        return reinterpret_cast<const char*>(&m_decoy_imagecache) - base == 8 &&
               reinterpret_cast<const char*>(&m_decoy_imagecache_owner) - base == 16;
    }

    // ---- attributes: forwarded; the ones fragtex uses are re-read ------
    bool attribute(string_view name, TypeDesc type, const void* val) override
    {
        if (name == "fragtex:delta" && type == OIIO::TypeFloat) return set_delta(*(const float*)val);
        bool ok = m_inner->attribute(name, type, val);
        refresh_attributes();
        return ok;
    }
    bool attribute(string_view name, int val) override
    {
        if (name == "fragtex:delta") return set_delta((float)val);
        bool ok = m_inner->attribute(name, val);
        refresh_attributes();
        return ok;
    }
    bool attribute(string_view name, float val) override
    {
        if (name == "fragtex:delta") return set_delta(val);
        bool ok = m_inner->attribute(name, val);
        refresh_attributes();
        return ok;
    }
    bool attribute(string_view name, double val) override
    {
        if (name == "fragtex:delta") return set_delta((float)val);
        bool ok = m_inner->attribute(name, val);
        refresh_attributes();
        return ok;
    }
    bool attribute(string_view name, string_view val) override
    {
        bool ok = m_inner->attribute(name, val);
        refresh_attributes();
        return ok;
    }
    bool getattribute(string_view name, TypeDesc type, void* val) const override
    {
        if (name == "fragtex:delta" && type == OIIO::TypeFloat) {
            *(float*)val = m_delta.load();
            return true;
        }
        if (name == "fragtex:forwarded_lookups" && type == OIIO::TypeInt) {
            *(int*)val = (int)std::min<uint64_t>(m_forwarded.load(), INT32_MAX);
            return true;
        }
        return m_inner->getattribute(name, type, val);
    }
    bool getattribute(string_view name, int& val) const override
    {
        if (name == "fragtex:forwarded_lookups") return getattribute(name, OIIO::TypeInt, &val);
        return m_inner->getattribute(name, val);
    }
    bool getattribute(string_view name, float& val) const override
    {
        if (name == "fragtex:delta") return getattribute(name, OIIO::TypeFloat, &val);
        return m_inner->getattribute(name, val);
    }
    bool getattribute(string_view name, double& val) const override
    {
        if (name == "fragtex:delta") {
            val = m_delta.load();
            return true;
        }
        return m_inner->getattribute(name, val);
    }
    bool getattribute(string_view name, char** val) const override { return m_inner->getattribute(name, val); }
    bool getattribute(string_view name, std::string& val) const override { return m_inner->getattribute(name, val); }
#ifdef OIIO_TEXTURESYSTEM_SUPPORTS_GETATTRIBUTETYPE
    TypeDesc getattributetype(string_view name) const override
    {
        if (name == "fragtex:delta") return OIIO::TypeFloat;
        if (name == "fragtex:forwarded_lookups") return OIIO::TypeInt;
        return m_inner->getattributetype(name);
    }
#endif

    // ---- per-thread and handles (forwarded) ----------------------------
    Perthread* get_perthread_info(Perthread* thread_info = nullptr) override
    {
        return m_inner->get_perthread_info(thread_info);
    }
    Perthread* create_thread_info() override { return m_inner->create_thread_info(); }
    void destroy_thread_info(Perthread* threadinfo) override { m_inner->destroy_thread_info(threadinfo); }
    TextureHandle* get_texture_handle(ustring filename, Perthread* thread_info = nullptr) override
    {
        return m_inner->get_texture_handle(filename, thread_info);
    }
    bool good(TextureHandle* h) override { return m_inner->good(h); }
    ustring filename_from_handle(TextureHandle* h) override { return m_inner->filename_from_handle(h); }

    // ---- 2D texture: answered by fragtex -------------------------------
    bool texture(ustring filename, TextureOpt& options, float s, float t, float dsdx, float dtdx, float dsdy,
                 float dtdy, int nchannels, float* result, float* dresultds = nullptr,
                 float* dresultdt = nullptr) override
    {
        Resolved& r = resolve_name(filename);
        return lookup(r, filename, nullptr, nullptr, options, point_of(options), s, t, dsdx, dtdx, dsdy, dtdy,
                      nchannels, result, dresultds, dresultdt);
    }
    bool texture(TextureHandle* texture_handle, Perthread* thread_info, TextureOpt& options, float s, float t,
                 float dsdx, float dtdx, float dsdy, float dtdy, int nchannels, float* result,
                 float* dresultds = nullptr, float* dresultdt = nullptr) override
    {
        if (!texture_handle) return fail_fill(options.fill, nchannels, result, dresultds, dresultdt,
                                              "fragtex: texture() with a null TextureHandle");
        Resolved& r = resolve_handle(texture_handle);
        return lookup(r, ustring(), texture_handle, thread_info, options, point_of(options), s, t, dsdx, dtdx,
                      dsdy, dtdy, nchannels, result, dresultds, dresultdt);
    }
    bool texture(ustring filename, TextureOptBatch& options, Tex::RunMask mask, const float* s, const float* t,
                 const float* dsdx, const float* dtdx, const float* dsdy, const float* dtdy, int nchannels,
                 float* result, float* dresultds = nullptr, float* dresultdt = nullptr) override
    {
        Resolved& r = resolve_name(filename);
        return batch(r, filename, nullptr, nullptr, options, mask, s, t, dsdx, dtdx, dsdy, dtdy, nchannels, result,
                     dresultds, dresultdt);
    }
    bool texture(TextureHandle* texture_handle, Perthread* thread_info, TextureOptBatch& options,
                 Tex::RunMask mask, const float* s, const float* t, const float* dsdx, const float* dtdx,
                 const float* dsdy, const float* dtdy, int nchannels, float* result, float* dresultds = nullptr,
                 float* dresultdt = nullptr) override
    {
        if (!texture_handle) {
            add_error("fragtex: texture() with a null TextureHandle");
            return false;
        }
        Resolved& r = resolve_handle(texture_handle);
        return batch(r, ustring(), texture_handle, thread_info, options, mask, s, t, dsdx, dtdx, dsdy, dtdy,
                     nchannels, result, dresultds, dresultdt);
    }
    bool texture(ustring filename, TextureOptions& options, Runflag* runflags, int beginactive, int endactive,
                 VaryingRef<float> s, VaryingRef<float> t, VaryingRef<float> dsdx, VaryingRef<float> dtdx,
                 VaryingRef<float> dsdy, VaryingRef<float> dtdy, int nchannels, float* result,
                 float* dresultds = nullptr, float* dresultdt = nullptr) override;
    bool texture(TextureHandle* texture_handle, Perthread* thread_info, TextureOptions& options,
                 Runflag* runflags, int beginactive, int endactive, VaryingRef<float> s, VaryingRef<float> t,
                 VaryingRef<float> dsdx, VaryingRef<float> dtdx, VaryingRef<float> dsdy, VaryingRef<float> dtdy,
                 int nchannels, float* result, float* dresultds = nullptr, float* dresultdt = nullptr) override;

    // ---- 3D / shadow / environment (forwarded) -------------------------
    bool texture3d(ustring filename, TextureOpt& options, V3fParam P, V3fParam dPdx, V3fParam dPdy, V3fParam dPdz,
                   int nchannels, float* result, float* dresultds = nullptr, float* dresultdt = nullptr,
                   float* dresultdr = nullptr) override
    {
        return m_inner->texture3d(filename, options, P, dPdx, dPdy, dPdz, nchannels, result, dresultds, dresultdt,
                                  dresultdr);
    }
    bool texture3d(TextureHandle* h, Perthread* pt, TextureOpt& options, V3fParam P, V3fParam dPdx, V3fParam dPdy,
                   V3fParam dPdz, int nchannels, float* result, float* dresultds = nullptr,
                   float* dresultdt = nullptr, float* dresultdr = nullptr) override
    {
        return m_inner->texture3d(h, pt, options, P, dPdx, dPdy, dPdz, nchannels, result, dresultds, dresultdt,
                                  dresultdr);
    }
    bool shadow(ustring filename, TextureOpt& options, V3fParam P, V3fParam dPdx, V3fParam dPdy, float* result,
                float* dresultds = nullptr, float* dresultdt = nullptr) override
    {
        return m_inner->shadow(filename, options, P, dPdx, dPdy, result, dresultds, dresultdt);
    }
    bool shadow(TextureHandle* h, Perthread* pt, TextureOpt& options, V3fParam P, V3fParam dPdx, V3fParam dPdy,
                float* result, float* dresultds = nullptr, float* dresultdt = nullptr) override
    {
        return m_inner->shadow(h, pt, options, P, dPdx, dPdy, result, dresultds, dresultdt);
    }
    bool environment(ustring filename, TextureOpt& options, V3fParam R, V3fParam dRdx, V3fParam dRdy,
                     int nchannels, float* result, float* dresultds = nullptr, float* dresultdt = nullptr) override
    {
        return m_inner->environment(filename, options, R, dRdx, dRdy, nchannels, result, dresultds, dresultdt);
    }
    bool environment(TextureHandle* h, Perthread* pt, TextureOpt& options, V3fParam R, V3fParam dRdx,
                     V3fParam dRdy, int nchannels, float* result, float* dresultds = nullptr,
                     float* dresultdt = nullptr) override
    {
        return m_inner->environment(h, pt, options, R, dRdx, dRdy, nchannels, result, dresultds, dresultdt);
    }
    bool texture3d(ustring filename, TextureOptBatch& options, Tex::RunMask mask, const float* P,
                   const float* dPdx, const float* dPdy, const float* dPdz, int nchannels, float* result,
                   float* dresultds = nullptr, float* dresultdt = nullptr, float* dresultdr = nullptr) override
    {
        return m_inner->texture3d(filename, options, mask, P, dPdx, dPdy, dPdz, nchannels, result, dresultds,
                                  dresultdt, dresultdr);
    }
    bool texture3d(TextureHandle* h, Perthread* pt, TextureOptBatch& options, Tex::RunMask mask, const float* P,
                   const float* dPdx, const float* dPdy, const float* dPdz, int nchannels, float* result,
                   float* dresultds = nullptr, float* dresultdt = nullptr, float* dresultdr = nullptr) override
    {
        return m_inner->texture3d(h, pt, options, mask, P, dPdx, dPdy, dPdz, nchannels, result, dresultds,
                                  dresultdt, dresultdr);
    }
    bool environment(ustring filename, TextureOptBatch& options, Tex::RunMask mask, const float* R,
                     const float* dRdx, const float* dRdy, int nchannels, float* result,
                     float* dresultds = nullptr, float* dresultdt = nullptr) override
    {
        return m_inner->environment(filename, options, mask, R, dRdx, dRdy, nchannels, result, dresultds,
                                    dresultdt);
    }
    bool environment(TextureHandle* h, Perthread* pt, TextureOptBatch& options, Tex::RunMask mask,
                     const float* R, const float* dRdx, const float* dRdy, int nchannels, float* result,
                     float* dresultds = nullptr, float* dresultdt = nullptr) override
    {
        return m_inner->environment(h, pt, options, mask, R, dRdx, dRdy, nchannels, result, dresultds, dresultdt);
    }
    bool shadow(ustring filename, TextureOptBatch& options, Tex::RunMask mask, const float* P, const float* dPdx,
                const float* dPdy, float* result, float* dresultds = nullptr, float* dresultdt = nullptr) override
    {
        return m_inner->shadow(filename, options, mask, P, dPdx, dPdy, result, dresultds, dresultdt);
    }
    bool shadow(TextureHandle* h, Perthread* pt, TextureOptBatch& options, Tex::RunMask mask, const float* P,
                const float* dPdx, const float* dPdy, float* result, float* dresultds = nullptr,
                float* dresultdt = nullptr) override
    {
        return m_inner->shadow(h, pt, options, mask, P, dPdx, dPdy, result, dresultds, dresultdt);
    }
    // deprecated Runflag forms: defined below, inside a
    // -Wdeprecated-declarations suppression
    bool texture3d(ustring filename, TextureOptions& options, Runflag* runflags, int beginactive, int endactive,
                   VaryingRef<Imath::V3f> P, VaryingRef<Imath::V3f> dPdx, VaryingRef<Imath::V3f> dPdy,
                   VaryingRef<Imath::V3f> dPdz, int nchannels, float* result, float* dresultds = nullptr,
                   float* dresultdt = nullptr, float* dresultdr = nullptr) override;
    bool texture3d(TextureHandle* h, Perthread* pt, TextureOptions& options, Runflag* runflags, int beginactive,
                   int endactive, VaryingRef<Imath::V3f> P, VaryingRef<Imath::V3f> dPdx,
                   VaryingRef<Imath::V3f> dPdy, VaryingRef<Imath::V3f> dPdz, int nchannels, float* result,
                   float* dresultds = nullptr, float* dresultdt = nullptr, float* dresultdr = nullptr) override;
    bool environment(ustring filename, TextureOptions& options, Runflag* runflags, int beginactive, int endactive,
                     VaryingRef<Imath::V3f> R, VaryingRef<Imath::V3f> dRdx, VaryingRef<Imath::V3f> dRdy,
                     int nchannels, float* result, float* dresultds = nullptr, float* dresultdt = nullptr) override;
    bool environment(TextureHandle* h, Perthread* pt, TextureOptions& options, Runflag* runflags, int beginactive,
                     int endactive, VaryingRef<Imath::V3f> R, VaryingRef<Imath::V3f> dRdx,
                     VaryingRef<Imath::V3f> dRdy, int nchannels, float* result, float* dresultds = nullptr,
                     float* dresultdt = nullptr) override;
    bool shadow(ustring filename, TextureOptions& options, Runflag* runflags, int beginactive, int endactive,
                VaryingRef<Imath::V3f> P, VaryingRef<Imath::V3f> dPdx, VaryingRef<Imath::V3f> dPdy, float* result,
                float* dresultds = nullptr, float* dresultdt = nullptr) override;
    bool shadow(TextureHandle* h, Perthread* pt, TextureOptions& options, Runflag* runflags, int beginactive,
                int endactive, VaryingRef<Imath::V3f> P, VaryingRef<Imath::V3f> dPdx, VaryingRef<Imath::V3f> dPdy,
                float* result, float* dresultds = nullptr, float* dresultdt = nullptr) override;

    // ---- metadata, texels, UDIM (forwarded) ----------------------------
    std::string resolve_filename(const std::string& filename) const override
    {
        return m_inner->resolve_filename(filename);
    }
    bool get_texture_info(ustring filename, int subimage, ustring dataname, TypeDesc datatype, void* data) override
    {
        return m_inner->get_texture_info(filename, subimage, dataname, datatype, data);
    }
    bool get_texture_info(TextureHandle* h, Perthread* pt, int subimage, ustring dataname, TypeDesc datatype,
                          void* data) override
    {
        return m_inner->get_texture_info(h, pt, subimage, dataname, datatype, data);
    }
    bool get_imagespec(ustring filename, int subimage, ImageSpec& spec) override
    {
        return m_inner->get_imagespec(filename, subimage, spec);
    }
    bool get_imagespec(TextureHandle* h, Perthread* pt, int subimage, ImageSpec& spec) override
    {
        return m_inner->get_imagespec(h, pt, subimage, spec);
    }
    const ImageSpec* imagespec(ustring filename, int subimage = 0) override
    {
        return m_inner->imagespec(filename, subimage);
    }
    const ImageSpec* imagespec(TextureHandle* h, Perthread* pt = nullptr, int subimage = 0) override
    {
        return m_inner->imagespec(h, pt, subimage);
    }
    bool get_texels(ustring filename, TextureOpt& options, int miplevel, int xbegin, int xend, int ybegin, int yend,
                    int zbegin, int zend, int chbegin, int chend, TypeDesc format, void* result) override
    {
        return m_inner->get_texels(filename, options, miplevel, xbegin, xend, ybegin, yend, zbegin, zend, chbegin,
                                   chend, format, result);
    }
    bool get_texels(TextureHandle* h, Perthread* pt, TextureOpt& options, int miplevel, int xbegin, int xend,
                    int ybegin, int yend, int zbegin, int zend, int chbegin, int chend, TypeDesc format,
                    void* result) override
    {
        return m_inner->get_texels(h, pt, options, miplevel, xbegin, xend, ybegin, yend, zbegin, zend, chbegin,
                                   chend, format, result);
    }
    bool is_udim(ustring filename) override { return m_inner->is_udim(filename); }
    bool is_udim(TextureHandle* h) override { return m_inner->is_udim(h); }
    TextureHandle* resolve_udim(ustring pattern, float s, float t) override
    {
        return m_inner->resolve_udim(pattern, s, t);
    }
    TextureHandle* resolve_udim(TextureHandle* h, Perthread* pt, float s, float t) override
    {
        return m_inner->resolve_udim(h, pt, s, t);
    }
    void inventory_udim(ustring pattern, std::vector<ustring>& filenames, int& nutiles, int& nvtiles) override
    {
        m_inner->inventory_udim(pattern, filenames, nutiles, nvtiles);
    }
    void inventory_udim(TextureHandle* h, Perthread* pt, std::vector<ustring>& filenames, int& nutiles,
                        int& nvtiles) override
    {
        m_inner->inventory_udim(h, pt, filenames, nutiles, nvtiles);
    }

    // ---- cache, errors, stats: both systems ----------------------------
    void invalidate(ustring filename, bool force = true) override
    {
        m_inner->invalidate(filename, force);
        // fragtex always re-reads the named file (its own force=false test
        // is per file modification time, which invalidate_all uses).
        fragtex_texture_system_invalidate(m_fts, filename.c_str(), nullptr);
        m_generation.fetch_add(1);
    }
    void invalidate_all(bool force = false) override
    {
        m_inner->invalidate_all(force);
        fragtex_texture_system_invalidate_all(m_fts, force ? 1 : 0, nullptr);
        m_generation.fetch_add(1);
    }
    void close(ustring filename) override { m_inner->close(filename); }
    void close_all() override { m_inner->close_all(); }
    bool has_error() const override
    {
        if (m_inner->has_error()) return true;
        {
            std::lock_guard<std::mutex> lock(m_errmutex);
            if (!m_errors.empty()) return true;
        }
        size_t len = 0;
        fragtex_texture_system_errors(m_fts, nullptr, 0, &len, 0);
        return len > 0;
    }
    std::string geterror(bool clear = true) const override;
    std::string getstats(int level = 1, bool icstats = true) const override;
    void reset_stats() override
    {
        m_inner->reset_stats();
        fragtex_texture_system_reset_stats(m_fts);
        m_forwarded.store(0);
    }
    ImageCache* imagecache() const override { return m_inner->imagecache(); }

private:
    bool set_delta(float d)
    {
        if (!(d > 0.0f) || !std::isfinite(d)) {
            add_error("fragtex: fragtex:delta must be finite and > 0");
            return false;
        }
        m_delta.store(d);
        return true;
    }

    void refresh_attributes()
    {
        int v = 0;
        m_inner->getattribute("flip_t", v);
        m_flip_t.store(v != 0);
        v = 0;
        m_inner->getattribute("gray_to_rgb", v);
        m_gray_to_rgb.store(v != 0);
        std::string sp;
        if (m_inner->getattribute("searchpath", sp)) {
            std::lock_guard<std::mutex> lock(m_errmutex);
            if (sp != m_searchpath) {
                m_searchpath = sp;
                fragtex_texture_system_set_search_path(m_fts, sp.c_str());
            }
        }
    }

    void add_error(const std::string& e) const
    {
        std::lock_guard<std::mutex> lock(m_errmutex);
        if (!m_errors.empty()) m_errors += '\n';
        m_errors += e;
    }

    bool fail_fill(float fill, int nchannels, float* result, float* dresultds, float* dresultdt,
                   const std::string& why) const
    {
        for (int c = 0; c < nchannels; ++c) {
            result[c] = fill;
            if (dresultds) dresultds[c] = 0.0f;
            if (dresultdt) dresultdt[c] = 0.0f;
        }
        add_error(why);
        return false;
    }

    Resolved& resolve_key(const void* key, const char* name)
    {
        // most lookups in a row read the texture the previous one read
        if (t_last.r && t_last.key == Key{m_id, key} &&
            t_last.r->generation == m_generation.load(std::memory_order_relaxed))
            return *t_last.r;
        Resolved& r = t_resolved[Key{m_id, key}];
        t_last.key = Key{m_id, key};
        t_last.r = &r;
        uint64_t gen = m_generation.load(std::memory_order_relaxed);
        if (!r.handle || r.generation != gen) {
            FragtexTextureHandle* h = r.handle;
            if (!h) fragtex_texture_system_handle(m_fts, name, &h);
            r.handle = h;
            r.generation = gen;
            r.forward = false;
        }
        return r;
    }
    Resolved& resolve_name(ustring filename) { return resolve_key(filename.c_str(), filename.c_str()); }
    Resolved& resolve_handle(TextureHandle* h)
    {
        if (t_last.r && t_last.key == Key{m_id, h} &&
            t_last.r->generation == m_generation.load(std::memory_order_relaxed))
            return *t_last.r;
        auto it = t_resolved.find(Key{m_id, h});
        if (it != t_resolved.end() && it->second.handle &&
            it->second.generation == m_generation.load(std::memory_order_relaxed)) {
            t_last.key = Key{m_id, h};
            t_last.r = &it->second;
            return it->second;
        }
        // The inner system names its handles (a UDIM pattern's handle gives
        // the pattern back).
        ustring name = m_inner->filename_from_handle(h);
        return resolve_key(h, name.c_str());
    }

    // One point through fragtex. `name` or (`h`, `pt`) say what to forward
    // to the inner system if fragtex cannot decode the file.
    bool lookup(Resolved& r, ustring name, TextureHandle* h, Perthread* pt, TextureOpt& full, const Point& p,
                float s, float t, float dsdx, float dtdx, float dsdy, float dtdy, int nchannels, float* result,
                float* dresultds, float* dresultdt)
    {
        if (nchannels < 1) return true;
        if (p.subimage != 0 || !p.subimagename.empty()) {
            return fail_fill(p.fill, nchannels, result, dresultds, dresultdt,
                             "fragtex: only subimage 0 is supported (asked for " +
                                 (p.subimagename.empty() ? std::to_string(p.subimage)
                                                         : std::string(p.subimagename.c_str())) +
                                 ")");
        }
        if (r.forward) return forward(name, h, pt, full, s, t, dsdx, dtdx, dsdy, dtdy, nchannels, result,
                                      dresultds, dresultdt);
        FragtexTextureOpt fo = m_base_opt;
        fo.wrap_s = wrap_of(p.swrap);
        fo.wrap_t = wrap_of(p.twrap);
        fo.first_channel = (uint32_t)std::max(0, p.firstchannel);
        fo.fill = p.fill;
        fo.delta = m_delta.load(std::memory_order_relaxed);
        fo.swidth = width_of(p.swidth);
        fo.twidth = width_of(p.twidth);
        fo.sblur = std::fabs(p.sblur);
        fo.tblur = std::fabs(p.tblur);
        fo.flip_t = m_flip_t.load(std::memory_order_relaxed) ? 1 : 0;
        fo.grey_to_rgb = m_gray_to_rgb.load(std::memory_order_relaxed) ? 1 : 0;
        fo.missing_colour = p.missingcolor;
        // fragtex takes both derivative outputs or neither
        float* dds = dresultds;
        float* ddt = dresultdt;
        std::vector<float> other;
        if ((dds != nullptr) != (ddt != nullptr)) {
            other.resize((size_t)nchannels);
            (dds ? ddt : dds) = other.data();
        }
        FragtexStatus st = fragtex_texture_by_handle(m_fts, r.handle, &fo, s, t, dsdx, dtdx, dsdy, dtdy,
                                                     nchannels, result, dds, ddt);
        if (st == FRAGTEX_OK) return true;
        if (st == FRAGTEX_ERR_DECODE && m_forward_unreadable) {
            r.forward = true;
            return forward(name, h, pt, full, s, t, dsdx, dtdx, dsdy, dtdy, nchannels, result, dresultds,
                           dresultdt);
        }
        if (st == FRAGTEX_ERR_IO || st == FRAGTEX_ERR_DECODE) {
            // fragtex wrote the missing colour (or the fill) and logs the
            // file once; OpenImageIO's rule: a missingcolor makes it a success.
            if (dresultds) std::fill(dresultds, dresultds + nchannels, 0.0f);
            if (dresultdt) std::fill(dresultdt, dresultdt + nchannels, 0.0f);
            return p.missingcolor != nullptr;
        }
        return fail_fill(p.fill, nchannels, result, dresultds, dresultdt,
                         std::string("fragtex: ") + fragtex_last_error());
    }

    bool forward(ustring name, TextureHandle* h, Perthread* pt, TextureOpt& full, float s, float t, float dsdx,
                 float dtdx, float dsdy, float dtdy, int nchannels, float* result, float* dresultds,
                 float* dresultdt)
    {
        m_forwarded.fetch_add(1, std::memory_order_relaxed);
        if (h) return m_inner->texture(h, pt, full, s, t, dsdx, dtdx, dsdy, dtdy, nchannels, result, dresultds,
                                       dresultdt);
        return m_inner->texture(name, full, s, t, dsdx, dtdx, dsdy, dtdy, nchannels, result, dresultds, dresultdt);
    }

    // Batched: lanes of `mask` one by one (OpenImageIO 2.4 does the same),
    // results SOA: result[c * BatchWidth + lane].
    bool batch(Resolved& r, ustring name, TextureHandle* h, Perthread* pt, TextureOptBatch& options,
               Tex::RunMask mask, const float* s, const float* t, const float* dsdx, const float* dtdx,
               const float* dsdy, const float* dtdy, int nchannels, float* result, float* dresultds,
               float* dresultdt)
    {
        constexpr int W = Tex::BatchWidth;
        std::vector<float> one(3 * (size_t)std::max(nchannels, 1));
        float* res = one.data();
        float* ds = dresultds ? res + nchannels : nullptr;
        float* dt = dresultdt ? res + 2 * nchannels : nullptr;
        bool ok = true;
        for (int i = 0; i < W; ++i) {
            if (!(mask & (Tex::RunMask(1) << i))) continue;
            Point p = point_of(options, i);
            // only used when forwarding a file fragtex cannot decode
            TextureOpt full;
            full.firstchannel = options.firstchannel;
            full.subimage = options.subimage;
            full.subimagename = options.subimagename;
            full.swrap = (TextureOpt::Wrap)options.swrap;
            full.twrap = (TextureOpt::Wrap)options.twrap;
            full.mipmode = (TextureOpt::MipMode)options.mipmode;
            full.interpmode = (TextureOpt::InterpMode)options.interpmode;
            full.anisotropic = options.anisotropic;
            full.conservative_filter = options.conservative_filter != 0;
            full.sblur = options.sblur[i];
            full.tblur = options.tblur[i];
            full.swidth = options.swidth[i];
            full.twidth = options.twidth[i];
            full.fill = options.fill;
            full.missingcolor = options.missingcolor;
            full.rnd = options.rnd[i];
            ok &= lookup(r, name, h, pt, full, p, s[i], t[i], dsdx[i], dtdx[i], dsdy[i], dtdy[i], nchannels, res,
                         ds, dt);
            for (int c = 0; c < nchannels; ++c) {
                result[c * W + i] = res[c];
                if (dresultds) dresultds[c * W + i] = ds[c];
                if (dresultdt) dresultdt[c * W + i] = dt[c];
            }
        }
        return ok;
    }

    template <class PerPoint>
    bool runflag_loop(Runflag* runflags, int beginactive, int endactive, int nchannels, float* result,
                      float* dresultds, float* dresultdt, PerPoint per_point)
    {
        bool ok = true;
        for (int i = beginactive; i < endactive; ++i) {
            if (!runflags[i]) continue;
            ok &= per_point(i, result + (size_t)i * nchannels,
                            dresultds ? dresultds + (size_t)i * nchannels : nullptr,
                            dresultdt ? dresultdt + (size_t)i * nchannels : nullptr);
        }
        return ok;
    }

    FragtexTextureSystem* m_fts;
    OIIO::TextureSystem* m_inner;
    const uint64_t m_id;
    std::atomic<uint64_t> m_generation{1};
    std::atomic<float> m_delta;
    std::atomic<bool> m_flip_t{false}, m_gray_to_rgb{false};
    std::atomic<uint64_t> m_forwarded{0};
    const uint32_t m_magnification, m_mode, m_budget;
    FragtexTextureOpt m_base_opt;  // the per-call options' constant part
    const bool m_forward_unreadable;
    mutable std::mutex m_errmutex;
    mutable std::string m_errors;
    std::string m_searchpath;  // guarded by m_errmutex
};

std::string FragtexOiioTextureSystem::geterror(bool clear) const
{
    std::string out = m_inner->geterror(clear);
    auto append = [&out](const std::string& e) {
        if (e.empty()) return;
        if (!out.empty()) out += '\n';
        out += e;
    };
    {
        std::lock_guard<std::mutex> lock(m_errmutex);
        append(m_errors);
        if (clear) m_errors.clear();
    }
    size_t len = 0;
    fragtex_texture_system_errors(m_fts, nullptr, 0, &len, 0);
    if (len > 0) {
        std::string buf(len + 1, '\0');
        fragtex_texture_system_errors(m_fts, &buf[0], buf.size(), &len, clear ? 1 : 0);
        buf.resize(std::min(len, buf.size() - 1));
        // one line per file, each marked as fragtex's
        std::string lines = "fragtex: ";
        for (char ch : buf) {
            lines += ch;
            if (ch == '\n') lines += "fragtex: ";
        }
        append(lines);
    }
    return out;
}

std::string FragtexOiioTextureSystem::getstats(int level, bool icstats) const
{
    std::string out = m_inner->getstats(level, icstats);
    FragtexTextureSystemStats st;
    std::memset(&st, 0, sizeof st);
    st.struct_size = sizeof st;
    if (fragtex_texture_system_stats(m_fts, &st) != FRAGTEX_OK) return out;
    char line[512];
    std::snprintf(line, sizeof line,
                  "\nfragtex texture system (2D texture() lookups, delta %g):\n"
                  "  files %llu (open %llu, failed %llu), UDIM patterns %llu\n"
                  "  lookups %llu (on missing/unreadable files %llu), forwarded to OpenImageIO %llu\n"
                  "  opens %llu in %.3f s, %.1f MB resident (cap %.0f MB, not enforced)\n"
                  "  invalidations %llu\n",
                  (double)m_delta.load(), (unsigned long long)st.files, (unsigned long long)st.files_open,
                  (unsigned long long)st.files_failed, (unsigned long long)st.udim_patterns,
                  (unsigned long long)st.lookups, (unsigned long long)st.failed_lookups,
                  (unsigned long long)m_forwarded.load(), (unsigned long long)st.opens, st.open_seconds,
                  (double)st.bytes / 1048576.0, (double)st.max_memory_bytes / 1048576.0,
                  (unsigned long long)st.invalidations);
    out += line;
    if (level >= 2) {
        for (uint64_t i = 0; i < st.files; ++i) {
            FragtexTextureFileStats f;
            std::memset(&f, 0, sizeof f);
            f.struct_size = sizeof f;
            if (fragtex_texture_system_file_stats(m_fts, i, &f) != FRAGTEX_OK) break;
            std::snprintf(line, sizeof line, "    %s: %s %ux%u %u ch %s, %llu lookups (%llu failed), %.1f MB\n",
                          f.name, f.open ? "open" : (f.failed ? "FAILED" : "closed"), f.width, f.height,
                          f.channels, f.format, (unsigned long long)f.lookups,
                          (unsigned long long)f.failed_lookups, (double)f.bytes / 1048576.0);
            out += line;
        }
    }
    return out;
}

#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wdeprecated-declarations"

// Deprecated (1.8) multi-point form: results AOS, result[i * nchannels + c]
// for i in [beginactive, endactive) with runflags[i] set, each point with
// TextureOpt(options, i), as OpenImageIO 2.4 lays them out.
bool FragtexOiioTextureSystem::texture(ustring filename, TextureOptions& options, Runflag* runflags,
                                       int beginactive, int endactive, VaryingRef<float> s, VaryingRef<float> t,
                                       VaryingRef<float> dsdx, VaryingRef<float> dtdx, VaryingRef<float> dsdy,
                                       VaryingRef<float> dtdy, int nchannels, float* result, float* dresultds,
                                       float* dresultdt)
{
    return runflag_loop(runflags, beginactive, endactive, nchannels, result, dresultds, dresultdt,
                        [&](int i, float* r, float* ds, float* dt) {
                            TextureOpt opt(options, i);
                            return texture(filename, opt, s[i], t[i], dsdx[i], dtdx[i], dsdy[i], dtdy[i],
                                           nchannels, r, ds, dt);
                        });
}

bool FragtexOiioTextureSystem::texture(TextureHandle* h, Perthread* pt, TextureOptions& options,
                                       Runflag* runflags, int beginactive, int endactive, VaryingRef<float> s,
                                       VaryingRef<float> t, VaryingRef<float> dsdx, VaryingRef<float> dtdx,
                                       VaryingRef<float> dsdy, VaryingRef<float> dtdy, int nchannels,
                                       float* result, float* dresultds, float* dresultdt)
{
    return runflag_loop(runflags, beginactive, endactive, nchannels, result, dresultds, dresultdt,
                        [&](int i, float* r, float* ds, float* dt) {
                            TextureOpt opt(options, i);
                            return texture(h, pt, opt, s[i], t[i], dsdx[i], dtdx[i], dsdy[i], dtdy[i],
                                           nchannels, r, ds, dt);
                        });
}

bool FragtexOiioTextureSystem::texture3d(ustring filename, TextureOptions& options, Runflag* runflags,
                                         int beginactive, int endactive, VaryingRef<Imath::V3f> P,
                                         VaryingRef<Imath::V3f> dPdx, VaryingRef<Imath::V3f> dPdy,
                                         VaryingRef<Imath::V3f> dPdz, int nchannels, float* result,
                                         float* dresultds, float* dresultdt, float* dresultdr)
{
    return m_inner->texture3d(filename, options, runflags, beginactive, endactive, P, dPdx, dPdy, dPdz, nchannels,
                              result, dresultds, dresultdt, dresultdr);
}
bool FragtexOiioTextureSystem::texture3d(TextureHandle* h, Perthread* pt, TextureOptions& options,
                                         Runflag* runflags, int beginactive, int endactive,
                                         VaryingRef<Imath::V3f> P, VaryingRef<Imath::V3f> dPdx,
                                         VaryingRef<Imath::V3f> dPdy, VaryingRef<Imath::V3f> dPdz, int nchannels,
                                         float* result, float* dresultds, float* dresultdt, float* dresultdr)
{
    return m_inner->texture3d(h, pt, options, runflags, beginactive, endactive, P, dPdx, dPdy, dPdz, nchannels,
                              result, dresultds, dresultdt, dresultdr);
}
bool FragtexOiioTextureSystem::environment(ustring filename, TextureOptions& options, Runflag* runflags,
                                           int beginactive, int endactive, VaryingRef<Imath::V3f> R,
                                           VaryingRef<Imath::V3f> dRdx, VaryingRef<Imath::V3f> dRdy, int nchannels,
                                           float* result, float* dresultds, float* dresultdt)
{
    return m_inner->environment(filename, options, runflags, beginactive, endactive, R, dRdx, dRdy, nchannels,
                                result, dresultds, dresultdt);
}
bool FragtexOiioTextureSystem::environment(TextureHandle* h, Perthread* pt, TextureOptions& options,
                                           Runflag* runflags, int beginactive, int endactive,
                                           VaryingRef<Imath::V3f> R, VaryingRef<Imath::V3f> dRdx,
                                           VaryingRef<Imath::V3f> dRdy, int nchannels, float* result,
                                           float* dresultds, float* dresultdt)
{
    return m_inner->environment(h, pt, options, runflags, beginactive, endactive, R, dRdx, dRdy, nchannels, result,
                                dresultds, dresultdt);
}
bool FragtexOiioTextureSystem::shadow(ustring filename, TextureOptions& options, Runflag* runflags,
                                      int beginactive, int endactive, VaryingRef<Imath::V3f> P,
                                      VaryingRef<Imath::V3f> dPdx, VaryingRef<Imath::V3f> dPdy, float* result,
                                      float* dresultds, float* dresultdt)
{
    return m_inner->shadow(filename, options, runflags, beginactive, endactive, P, dPdx, dPdy, result, dresultds,
                           dresultdt);
}
bool FragtexOiioTextureSystem::shadow(TextureHandle* h, Perthread* pt, TextureOptions& options, Runflag* runflags,
                                      int beginactive, int endactive, VaryingRef<Imath::V3f> P,
                                      VaryingRef<Imath::V3f> dPdx, VaryingRef<Imath::V3f> dPdy, float* result,
                                      float* dresultds, float* dresultdt)
{
    return m_inner->shadow(h, pt, options, runflags, beginactive, endactive, P, dPdx, dPdy, result, dresultds,
                           dresultdt);
}

#pragma GCC diagnostic pop

}  // namespace

OIIO::TextureSystem* create_oiio_texture_system(const OiioOptions& o)
{
    parked().drain();
    FragtexTextureSystemOptions fo;
    fragtex_texture_system_options_default(&fo);
    fo.delta = o.delta;
    fo.max_memory_mb = o.max_memory_mb;
    fo.colour_rule = o.srgb ? FRAGTEX_COLOUR_SRGB : FRAGTEX_COLOUR_AS_STORED;
    fo.search_path = o.searchpath.empty() ? nullptr : o.searchpath.c_str();
    // OpenImageIO's rule without a missingcolor: the fill
    fo.has_missing_colour = 0;
    FragtexTextureSystem* fts = nullptr;
    if (fragtex_texture_system_new(&fo, &fts) != FRAGTEX_OK) return nullptr;
    // Check the filter options once here, not on every lookup.
    FragtexFilterOptions check;
    fragtex_filter_options_default(&check);
    check.mode = o.mode;
    check.magnification = o.magnification;
    check.budget = o.budget;
    const double unit[8] = {0, 0, 1, 0, 1, 1, 0, 1};
    float rgba[4];
    FragtexTree* probe = nullptr;
    const float one = 1.0f;
    if (fragtex_tree_from_f32(&one, 1, 1, 1, 0, nullptr, &probe) != FRAGTEX_OK ||
        fragtex_filter_footprint(probe, unit, o.delta, &check, rgba, nullptr) != FRAGTEX_OK) {
        fragtex_tree_free(probe);
        fragtex_texture_system_free(fts);
        return nullptr;
    }
    fragtex_tree_free(probe);
    OIIO::TextureSystem* inner = OIIO::TextureSystem::create(o.shared_inner, o.imagecache);
    if (!o.searchpath.empty()) inner->attribute("searchpath", o.searchpath);
    return new FragtexOiioTextureSystem(fts, inner, o);
}

void destroy_oiio_texture_system(OIIO::TextureSystem* ts)
{
    if (!ts) return;
    auto* ours = dynamic_cast<FragtexOiioTextureSystem*>(ts);
    if (!ours) {
        // not ours: OpenImageIO's own
        OIIO::TextureSystem::destroy(ts);
        return;
    }
    t_in_our_destroy = true;
    delete ours;
    t_in_our_destroy = false;
    parked().drain();
}

FragtexTextureSystem* fragtex_texture_system_of(OIIO::TextureSystem* ts)
{
    auto* ours = dynamic_cast<FragtexOiioTextureSystem*>(ts);
    return ours ? ours->fts() : nullptr;
}

bool is_fragtex_oiio_texture_system(const OIIO::TextureSystem* ts)
{
    return dynamic_cast<const FragtexOiioTextureSystem*>(ts) != nullptr;
}

namespace detail {
bool layout_ok(const OIIO::TextureSystem* ts)
{
    auto* ours = dynamic_cast<const FragtexOiioTextureSystem*>(ts);
    return ours && ours->layout_ok();
}
}  // namespace detail

}  // namespace fragtex
