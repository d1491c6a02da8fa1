/**
 * @file fragtex_oiio.hpp
 * @brief An OpenImageIO 2.4 `OIIO::TextureSystem` whose 2D texture lookups
 * are answered by fragtex: the one-line swap for OpenImageIO hosts.
 *
 * @code
 *   // before
 *   OIIO::TextureSystem* ts = OIIO::TextureSystem::create(false);
 *   // after
 *   OIIO::TextureSystem* ts = fragtex::create_oiio_texture_system();
 *   ...
 *   ts->texture(ustring("wood.tx"), opt, s, t, dsdx, dtdx, dsdy, dtdy, 3, rgb);  // unchanged
 *   ...
 *   fragtex::destroy_oiio_texture_system(ts);   // or OIIO::TextureSystem::destroy(ts)
 * @endcode
 *
 * Build: `c++ -std=c++17 host.cpp $(pkg-config --cflags --libs fragtex-oiio)`
 * (after `ffi/install.sh PREFIX`; the .pc pulls in OpenImageIO and libfragtex).
 *
 * What fragtex answers: the six 2D `texture()` overloads (by name and by
 * handle; single point, batched `TextureOptBatch` and the deprecated
 * `TextureOptions`/`Runflag` forms). Each filters the pixel footprint the
 * derivatives span, the parallelogram `(s,t) ± ½(dsdx,dtdx) ± ½(dsdy,dtdy)`,
 * exactly (the fragment method) to the relative accuracy `delta`.
 * Everything else (`texture3d`, `shadow`, `environment`, `get_texture_info`,
 * `get_imagespec`, `imagespec`, `get_texels`, attributes, handles,
 * `Perthread`, UDIM queries, `resolve_filename`, `imagecache()`) is
 * forwarded to an inner OpenImageIO TextureSystem, so a host loses nothing.
 * Handles are the inner system's (so forwarded by-handle calls work).
 *
 * Values are as OpenImageIO returns them: no colour conversion (8-bit codes
 * / 255, floats as stored, alpha as the file stores it, which for `maketx`
 * files is premultiplied), so swapping the `TextureSystem*` changes the
 * filtering and nothing else.
 *
 * `TextureOpt` fields:
 * - honoured as OpenImageIO does: `swrap`/`twrap` (default = the file's
 *   `wrapmodes` metadata, black, clamp, periodic (also `periodic_pow2`,
 *   `periodic_sharedborder`), mirror), `firstchannel`, `fill`,
 *   `missingcolor` (given: a missing file returns it and the call succeeds;
 *   NULL: it returns `fill` and fails), `swidth`/`twidth` (scale the
 *   derivatives), `sblur`/`tblur` (widen the footprint by that fraction of
 *   the texture along s / t); the `flip_t` and `gray_to_rgb` attributes and
 *   `searchpath`;
 * - `subimage`: only subimage 0 (and an empty `subimagename`); anything
 *   else fails with an error instead of reaching OpenImageIO (whose 2.4
 *   release build aborts on an out-of-range subimage);
 * - replaced by fragtex's filter, hence ignored: `mipmode`, `interpmode`,
 *   `anisotropic`, `conservative_filter`, `rnd`/`bias`, `samples`, `time`
 *   (there is no MIP level, probe count or anisotropy clamp to choose: the
 *   integral over the footprint's exact shape is the answer). Footprints
 *   about a texel or smaller use fragtex's magnification rule
 *   (`OiioOptions::magnification`: box by default, exact bilinear optional),
 *   not OpenImageIO's bicubic.
 * - `dresultds`/`dresultdt` (when non-NULL): the derivatives of fragtex's
 *   filtered result, by central differences of the same filter moved by half
 *   the footprint's extent along s and t (4 more lookups; negated in t under
 *   `flip_t`, as OpenImageIO does); 0 for fill channels.
 *
 * Files fragtex reads: PNG, JPEG, OpenEXR, TIFF (including `maketx` `.tx`:
 * the full-resolution level is the texture), SVG, `.ftree`; 1-4 channels.
 * With `OiioOptions::forward_unreadable` (default), a file fragtex cannot
 * decode (another format, more than 4 channels, ...) is looked up through
 * the inner OpenImageIO system instead, and counted in the stats. Missing
 * files follow OpenImageIO's rules above; fragtex names each missing or
 * unreadable file once in `geterror()`.
 *
 * Errors and stats: `has_error()`/`geterror()` merge the inner system's,
 * the adapter's and fragtex's error logs; `getstats()` appends fragtex's
 * figures (per file at level >= 2); `reset_stats()`, `invalidate()` and
 * `invalidate_all()` act on both.
 *
 * Attributes of its own: `"fragtex:delta"` (float, > 0) sets the default
 * delta; `"fragtex:forwarded_lookups"` (int, read-only) counts lookups sent
 * to OpenImageIO by `forward_unreadable`.
 *
 * Thread-safe like OpenImageIO's: any number of threads may call `texture()`
 * at once. Lifetime: destroy with `destroy_oiio_texture_system` or with
 * `OIIO::TextureSystem::destroy` (both are safe).
 */
#ifndef FRAGTEX_OIIO_HPP
#define FRAGTEX_OIIO_HPP

#include <OpenImageIO/texture.h>

#include <cstdint>
#include <string>

#include "fragtex.h"

namespace fragtex {

/// How `create_oiio_texture_system` sets up the adapter. The defaults are
/// what a drop-in wants.
struct OiioOptions {
    /// Relative accuracy of fragtex's lookups (> 0); the paper's delta.
    float delta = 0.05f;
    /// Texture memory cap of fragtex's side in MB (0 = 1024). Stored and
    /// reported; not enforced yet (fragtex keeps every opened file until
    /// invalidated). The inner system keeps its own `max_memory_MB`.
    uint64_t max_memory_mb = 0;
    /// Search path for relative names (`"dir1:dir2"`), set on both systems;
    /// the `"searchpath"` attribute changes it later.
    std::string searchpath;
    /// Decode integer colour channels from sRGB (fragtex's choice, not
    /// OpenImageIO's); default false: values as stored, as OpenImageIO.
    bool srgb = false;
    /// A `FragtexMagnification` for footprints about a texel or smaller:
    /// `FRAGTEX_MAGNIFICATION_BOX` (the stored texels, exactly) or
    /// `FRAGTEX_MAGNIFICATION_BILINEAR` (the exact bilinear integral).
    uint32_t magnification = FRAGTEX_MAGNIFICATION_BOX;
    /// A `FragtexMode` (adaptive, strips, descent) and the work budget (0 =
    /// the default), as `FragtexFilterOptions`.
    uint32_t mode = FRAGTEX_MODE_ADAPTIVE;
    uint32_t budget = 0;
    /// Files fragtex cannot decode are looked up through OpenImageIO.
    bool forward_unreadable = true;
    /// The inner system: `OIIO::TextureSystem::create(shared_inner,
    /// imagecache)`. Default: a private system with its own cache.
    bool shared_inner = false;
    OIIO::ImageCache* imagecache = nullptr;
};

/// A new `OIIO::TextureSystem` answered by fragtex (see the file comment),
/// or nullptr if the options are invalid (the reason is in
/// `fragtex_last_error()` on this thread).
OIIO::TextureSystem* create_oiio_texture_system(const OiioOptions& options = {});

/// Destroy what `create_oiio_texture_system` returned (nullptr is a no-op).
/// `OIIO::TextureSystem::destroy(ts)` works too.
void destroy_oiio_texture_system(OIIO::TextureSystem* ts);

/// The fragtex texture system behind an adapter (for its stats and error
/// log through `fragtex.h`), or nullptr if `ts` is not one.
FragtexTextureSystem* fragtex_texture_system_of(OIIO::TextureSystem* ts);

/// Whether `ts` came from `create_oiio_texture_system`.
bool is_fragtex_oiio_texture_system(const OIIO::TextureSystem* ts);

namespace detail {
/// Self-check for the tests: the adapter's first data members sit where
/// OpenImageIO 2.4's `TextureSystem::destroy` reads its own class's image
/// cache pointer and owner flag (offsets 8 and 16), so that path is safe.
bool layout_ok(const OIIO::TextureSystem* ts);
}  // namespace detail

}  // namespace fragtex

#endif  // FRAGTEX_OIIO_HPP
