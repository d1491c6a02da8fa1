//! The process's texture cache through the C ABI: its cap, the threads
//! that validate a file it opens, and its stats. Every texture a
//! `FragtexTextureSystem` or a render loads by file name goes through it
//! (`fragtex::texture::cache::TextureCache::global`).

use fragtex_core::packed;
use fragtex_core::texture::cache::{CacheStats, TextureCache};

use crate::error::{Fail, FragtexStatus};
use crate::panic::guard;
use crate::ptr::{non_null_aligned, null, out_struct_size, write_out_prefix};

/// What the process's texture cache has done (`fragtex_texture_cache_stats`).
/// The caller sets `struct_size = sizeof(FragtexCacheStats)`.
/// "Resident" bytes are the process's file-backed resident pages beyond
/// those it had when the cache was made: the pages of the textures'
/// mapped files (see `docs/c-abi.md`, "Texture cache").
#[repr(C)]
#[derive(Clone, Copy, Debug, Default)]
pub struct FragtexCacheStats {
    pub struct_size: u32,
    /// Reserved, written 0.
    pub reserved: u32,
    /// The cap on resident texture bytes.
    pub max_bytes: u64,
    /// Textures held.
    pub textures: u64,
    /// Requests answered from the cache.
    pub hits: u64,
    /// Requests that loaded (or failed to load) a file.
    pub misses: u64,
    /// Page ranges dropped to stay under the cap.
    pub evictions: u64,
    /// Bytes of address range those drops covered.
    pub evicted_bytes: u64,
    /// Resident texture bytes at the last trim.
    pub resident_bytes: u64,
    /// Most resident texture bytes a trim saw.
    pub peak_resident_bytes: u64,
    /// Textures kept in memory because they could not be spilled to a
    /// file (not evictable).
    pub pinned: u64,
    /// Seconds spent loading, building and spilling textures.
    pub load_seconds: f64,
}

/// Set the cap on the process's resident texture memory, in MiB (default
/// 1024). Shared by every texture system and render in the process; the
/// last value set wins, and the cache trims to it at once. Below 4 MiB
/// gives `FRAGTEX_ERR_INVALID_ARGUMENT` with the minimum in
/// `fragtex_last_error()`.
#[unsafe(no_mangle)]
pub extern "C" fn fragtex_texture_cache_set_max_memory_mb(mb: u64) -> FragtexStatus {
    guard(|| {
        TextureCache::global().set_max_bytes(mb.saturating_mul(1 << 20))?;
        Ok(())
    })
}

/// Set how many threads validate a packed `.ftree` file while it opens,
/// for the whole process: the texture cache's loads (texture systems,
/// renders), `fragtex_tree_open_packed` and `fragtex_tree_from_file`. 1
/// (the default) validates on the calling thread and starts no thread; 0
/// uses one thread per available core; `n` at most `n` threads, values
/// past 64 count as 64. The threads are started for one open and joined
/// before it returns; the checks and any error are the same whatever the
/// count. The last value set wins; opens already running keep theirs.
/// Always `FRAGTEX_OK`.
#[unsafe(no_mangle)]
pub extern "C" fn fragtex_texture_cache_set_open_threads(n: u32) -> FragtexStatus {
    guard(|| {
        packed::set_open_threads(n);
        Ok::<(), Fail>(())
    })
}

/// The setting `fragtex_texture_cache_set_open_threads` made (0: all cores;
/// capped at 64), 1 unless set, into `*out_threads`.
///
/// # Safety
/// `out_threads` NULL or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fragtex_texture_cache_open_threads(
    out_threads: *mut u32,
) -> FragtexStatus {
    guard(|| {
        non_null_aligned(out_threads, "out_threads")?;
        // SAFETY: non-NULL, aligned, writable per the contract.
        unsafe { out_threads.write(packed::open_threads()) };
        Ok(())
    })
}

/// Copy the process's texture cache counters into `*out_stats` (its
/// `struct_size` set by the caller).
///
/// # Safety
/// `out_stats` NULL or a writable `FragtexCacheStats` with `struct_size`
/// set.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fragtex_texture_cache_stats(
    out_stats: *mut FragtexCacheStats,
) -> FragtexStatus {
    guard(|| {
        // SAFETY: forwarded contract.
        let Some(size) = (unsafe { out_struct_size(out_stats, "FragtexCacheStats")? }) else {
            return Err(null("out_stats"));
        };
        let s: CacheStats = TextureCache::global().stats();
        let v = FragtexCacheStats {
            struct_size: size,
            reserved: 0,
            max_bytes: s.max_bytes,
            textures: s.textures,
            hits: s.hits,
            misses: s.misses,
            evictions: s.evictions,
            evicted_bytes: s.evicted_bytes,
            resident_bytes: s.resident_bytes,
            peak_resident_bytes: s.peak_resident_bytes,
            pinned: s.pinned,
            load_seconds: s.load_seconds,
        };
        // SAFETY: checked non-NULL and aligned above; the struct has no
        // padding (2 u32 then u64/f64 fields).
        unsafe { write_out_prefix(out_stats, &v, size) };
        Ok::<(), Fail>(())
    })
}

const _: () = assert!(size_of::<FragtexCacheStats>() == 8 + 10 * 8);
