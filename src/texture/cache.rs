//! One bounded texture cache for a process: every texture a renderer or a
//! texture system uses, loaded once by file name and held under one byte
//! cap on resident texture memory, like OpenImageIO's `max_memory_MB`.
//!
//! # How memory stays bounded
//! Every texture the cache holds is read in place from a memory-mapped
//! packed file ([`crate::texture::packed`]): `.ftree` files are mapped as
//! they are, other images are built once and **spilled** to a packed file
//! in a spill directory (unlinked at once: the map keeps it alive, nothing
//! is left on disk when the process ends). So all tree and table data is
//! file-backed, paged in by the kernel on first touch, a 4 KiB page at a
//! time (a dense tile of 64 x 64 squares is 16 KiB a channel), and can be
//! dropped at any moment and read back bit for bit.
//!
//! The **resident texture bytes** are the process's file-backed resident
//! pages (`/proc/self/statm`, "shared") minus those it had when the cache
//! was made (its own code and libraries). A trimmer, run after every miss,
//! by lookups (below) and by a background thread every [`TRIM_INTERVAL`],
//! keeps them under
//! the cap: past it, it drops pages (`madvise(MADV_DONTNEED)`) of the least
//! recently used textures first, 2 MiB at a time from a cursor that moves
//! on through each texture's file, until they are 1/8 below the cap.
//! Lookups record use with one relaxed atomic load (and a store at most
//! once per trim and texture), never a lock, and every thread also trims
//! after each [`TRIM_EVERY`] lookups of its own; once resident bytes pass
//! half the cap, after fewer: one lookup per [`PRESSED_BYTES`] of room left
//! under the cap, down to every lookup next to it.
//!
//! Between two trims lookups may fault in more than the cap allows: the
//! overshoot is what the lookups since the last trim touch (measured in
//! `docs/benchmarks.md`, "Texture cache"). Loading is one file at a time:
//! opening a packed file reads all of it once to validate it (releasing
//! the pages level by level as it goes; on as many threads as the
//! process's setting, [`packed::set_open_threads`], 1 by default), and
//! building a texture from an image holds its texels and tree in memory
//! until it is spilled.
//!
//! Linux only for the bound: elsewhere the cache still shares textures but
//! does not trim (the resident count is unknown).

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering::Relaxed};
use std::sync::{Arc, Mutex, OnceLock, Weak};
use std::time::{Duration, Instant, SystemTime};

use crate::error::{Error, Result};
use crate::texture::Texture;
use crate::texture::colour::ColourSpace;
use crate::texture::load::{FileMeta, LoadOptions, load_texture_with_meta};
use crate::texture::packed::{self, Encoding};
use crate::texture::storage::Mapped;

/// Default cap on resident texture bytes: 1 GiB.
pub const DEFAULT_MAX_BYTES: u64 = 1 << 30;
/// Smallest cap accepted: room for a tile of every level a lookup may
/// touch in a deep texture (24 levels x 64 KiB of means and tables), and
/// 2 MiB steps to trim by.
pub const MIN_MAX_BYTES: u64 = 4 << 20;
/// Period of the background trimmer.
pub const TRIM_INTERVAL: Duration = Duration::from_millis(5);
/// Pages are dropped this many bytes at a time.
const CHUNK: usize = 2 << 20;

/// Incremented by every trim: the "time" of a texture's last use.
static EPOCH: AtomicU64 = AtomicU64::new(1);

/// Each thread checks the cap every this many lookups of cached textures
/// while resident texture bytes are under half the cap ...
pub const TRIM_EVERY: u32 = 256;
/// ... and past half of it, once a lookup for each this many bytes of room
/// left under the cap: what a few threads' lookups may fault in between
/// two checks, with room to spare (a horizon lookup touches well under
/// 1 MiB, fault-around included). A check every lookup at a 1 GiB cap
/// cost 40% of a 16384^2 frame in `/proc` reads.
pub const PRESSED_BYTES: u64 = 4 << 20;
/// The period in force (see [`period`]).
static EVERY: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(TRIM_EVERY);

/// Lookups a thread makes between two checks of the cap, with `now`
/// resident texture bytes under a cap of `cap`.
fn period(now: u64, cap: u64) -> u32 {
    if now <= cap / 2 {
        return TRIM_EVERY;
    }
    (cap.saturating_sub(now) / PRESSED_BYTES).clamp(1, u64::from(TRIM_EVERY)) as u32
}

/// When a texture was last looked up, in trims ([`EPOCH`]), and the cache
/// to trim.
#[derive(Debug)]
pub(crate) struct Usage {
    last: AtomicU64,
    cache: Weak<Inner>,
}

impl Usage {
    /// Record a use now (called by every lookup once it has read what it
    /// needs, so a use is never older than the pages it brought back);
    /// every [`TRIM_EVERY`]-th lookup of a thread (more often near the cap,
    /// see [`period`]) trims, so lookups between two trims are bounded
    /// whatever the background thread's schedule.
    #[inline]
    pub(crate) fn touch(&self) {
        let now = EPOCH.load(Relaxed);
        if self.last.load(Relaxed) != now {
            self.last.store(now, Relaxed);
        }
        thread_local!(static LOOKUPS: std::cell::Cell<u32> = const { std::cell::Cell::new(0) });
        let due = LOOKUPS.with(|c| {
            let n = c.get().wrapping_add(1);
            c.set(n);
            n.is_multiple_of(EVERY.load(Relaxed))
        });
        if due && let Some(inner) = self.cache.upgrade() {
            trim(&inner);
        }
    }
}

/// Options of a [`TextureCache`].
#[derive(Clone, Debug)]
pub struct CacheOptions {
    /// Cap on resident texture bytes, at least [`MIN_MAX_BYTES`].
    pub max_bytes: u64,
    /// Where built textures are spilled (default: the system's temporary
    /// directory).
    pub spill_dir: Option<PathBuf>,
    /// Run the background trimmer (else only misses and [`TextureCache::trim`]
    /// trim).
    pub background: bool,
}

impl Default for CacheOptions {
    fn default() -> Self {
        CacheOptions {
            max_bytes: DEFAULT_MAX_BYTES,
            spill_dir: None,
            background: true,
        }
    }
}

/// What a cache has done, since it was made.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CacheStats {
    /// The cap, bytes.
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
    /// Most resident texture bytes any trim saw.
    pub peak_resident_bytes: u64,
    /// Seconds spent loading, building and spilling textures (the loads'
    /// own time, not threads' waits for one).
    pub load_seconds: f64,
    /// Textures that could not be spilled and stay in memory (not evictable).
    pub pinned: u64,
}

/// A texture file as loaded: identity of the file and how it was decoded.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
struct Key {
    path: PathBuf,
    linear: bool,
    vector_depth: Option<u8>,
}

/// The file's length and modification time when loaded: a rewritten file
/// is loaded again.
type Stamp = (u64, Option<SystemTime>);

struct Entry {
    texture: Arc<Texture>,
    meta: FileMeta,
    stamp: Stamp,
    /// The file's map to drop pages from (`None`: in memory, pinned).
    map: Option<Mapped>,
    usage: Arc<Usage>,
    /// Where the next drop starts, bytes into the map.
    cursor: usize,
    /// The trim ([`EPOCH`]) that last dropped all of the map: while the
    /// texture is not used after it, nothing of it is resident to drop.
    clean_at: u64,
}

#[derive(Default)]
struct Counters {
    hits: AtomicU64,
    misses: AtomicU64,
    evictions: AtomicU64,
    evicted_bytes: AtomicU64,
    resident: AtomicU64,
    peak: AtomicU64,
    load_nanos: AtomicU64,
}

struct Inner {
    max_bytes: AtomicU64,
    spill_dir: PathBuf,
    /// File-backed resident bytes of the process when the cache was made.
    base: u64,
    /// One slot per key; a slot's lock is held while its file loads, so
    /// threads asking for one file wait for one load.
    slots: Mutex<HashMap<Key, Arc<Mutex<Option<Entry>>>>>,
    /// One load (open and validate, or build and spill) at a time: bounded
    /// transient memory.
    build: Mutex<()>,
    trimming: Mutex<()>,
    counters: Counters,
    spilled: AtomicU64,
    stop: AtomicBool,
}

/// A bounded, shared, thread-safe texture cache. See the module docs.
#[derive(Clone)]
pub struct TextureCache {
    inner: Arc<Inner>,
}

impl std::fmt::Debug for TextureCache {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TextureCache")
            .field("stats", &self.stats())
            .finish()
    }
}

fn check_cap(max_bytes: u64) -> Result<()> {
    if max_bytes < MIN_MAX_BYTES {
        return Err(Error::InvalidArgument(format!(
            "texture cache cap of {max_bytes} bytes is below the minimum {} MiB \
             (a tile of every level a lookup may touch)",
            MIN_MAX_BYTES >> 20
        )));
    }
    Ok(())
}

impl TextureCache {
    /// A cache with its own cap (an error below [`MIN_MAX_BYTES`]).
    pub fn new(options: CacheOptions) -> Result<TextureCache> {
        check_cap(options.max_bytes)?;
        let inner = Arc::new(Inner {
            max_bytes: AtomicU64::new(options.max_bytes),
            spill_dir: options.spill_dir.unwrap_or_else(std::env::temp_dir),
            base: file_resident_bytes().unwrap_or(0),
            slots: Mutex::new(HashMap::new()),
            build: Mutex::new(()),
            trimming: Mutex::new(()),
            counters: Counters::default(),
            spilled: AtomicU64::new(0),
            stop: AtomicBool::new(false),
        });
        if options.background && file_resident_bytes().is_some() {
            let weak = Arc::downgrade(&inner);
            // A thread that cannot start leaves trimming to misses.
            let _ = std::thread::Builder::new()
                .name("fragtex-cache-trim".into())
                .spawn(move || background(weak));
        }
        Ok(TextureCache { inner })
    }

    /// The process's cache (1 GiB by default), made on first use. The
    /// renderer and the C ABI load through it.
    pub fn global() -> &'static TextureCache {
        static GLOBAL: OnceLock<TextureCache> = OnceLock::new();
        GLOBAL.get_or_init(|| {
            TextureCache::new(CacheOptions::default()).expect("the default cap is valid")
        })
    }

    /// Change the cap (an error below [`MIN_MAX_BYTES`]); trims at once.
    pub fn set_max_bytes(&self, max_bytes: u64) -> Result<()> {
        check_cap(max_bytes)?;
        self.inner.max_bytes.store(max_bytes, Relaxed);
        self.trim();
        Ok(())
    }

    /// The cap, bytes.
    pub fn max_bytes(&self) -> u64 {
        self.inner.max_bytes.load(Relaxed)
    }

    /// The texture of file `path` decoded with `options`, loaded on first
    /// request (and again when the file's length or modification time
    /// changed) and shared after that. Errors are not cached: a file that
    /// failed is tried again on the next request.
    pub fn get(&self, path: &Path, options: &LoadOptions) -> Result<Arc<Texture>> {
        self.get_with_meta(path, options).map(|(t, _)| t)
    }

    /// [`TextureCache::get`], also returning what the file says about
    /// itself.
    pub fn get_with_meta(
        &self,
        path: &Path,
        options: &LoadOptions,
    ) -> Result<(Arc<Texture>, FileMeta)> {
        let io = |source| Error::Io {
            path: path.to_owned(),
            source,
        };
        let meta = std::fs::metadata(path).map_err(io)?;
        let stamp = (meta.len(), meta.modified().ok());
        let key = Key {
            path: std::fs::canonicalize(path).map_err(io)?,
            linear: options.colour_space == ColourSpace::Linear,
            vector_depth: options.vector_depth,
        };
        let slot = {
            let mut slots = self.inner.slots.lock().unwrap_or_else(|e| e.into_inner());
            slots.entry(key).or_default().clone()
        };
        let mut entry = slot.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(e) = entry.as_ref().filter(|e| e.stamp == stamp) {
            self.inner.counters.hits.fetch_add(1, Relaxed);
            let (texture, meta, usage) = (e.texture.clone(), e.meta.clone(), e.usage.clone());
            // the slot is free again before touch() may trim
            drop(entry);
            usage.touch();
            return Ok((texture, meta));
        }
        self.inner.counters.misses.fetch_add(1, Relaxed);
        let (texture, meta, map) = self.load(path, options)?;
        let usage = Arc::new(Usage {
            last: AtomicU64::new(EPOCH.load(Relaxed)),
            cache: Arc::downgrade(&self.inner),
        });
        let texture = Arc::new(texture.with_usage(usage.clone()));
        *entry = Some(Entry {
            texture: texture.clone(),
            meta: meta.clone(),
            stamp,
            map,
            usage,
            cursor: 0,
            clean_at: 0,
        });
        drop(entry);
        self.trim();
        Ok((texture, meta))
    }

    /// Load a file as a mapped texture: `.ftree` files in place, others
    /// built and spilled.
    #[allow(clippy::type_complexity)]
    fn load(
        &self,
        path: &Path,
        options: &LoadOptions,
    ) -> Result<(Texture, FileMeta, Option<Mapped>)> {
        // One load at a time: opening validates the whole file (and a
        // build holds texels and tree), pages the cap does not see until
        // they are released.
        let _one = self.inner.build.lock().unwrap_or_else(|e| e.into_inner());
        // the load's own time, not the wait for the lock
        let t0 = Instant::now();
        let _timed = Timed(&self.inner.counters.load_nanos, t0);
        if packed::is_packed_path(path) {
            let (t, map) = packed::open_mapped(path)?;
            let meta = FileMeta {
                format: "ftree",
                wrap_modes: None,
            };
            return Ok((t, meta, Some(map)));
        }
        let (built, meta) = load_texture_with_meta(path, options, None)?;
        let n = self.inner.spilled.fetch_add(1, Relaxed);
        let spill = self
            .inner
            .spill_dir
            .join(format!("fragtex-cache-{}-{n}.ftree", std::process::id()));
        let spilled = packed::save(&built, Encoding::Unknown, &spill)
            .and_then(|()| packed::open_mapped(&spill));
        // unlinked now: the map keeps the file's pages until it is dropped
        let _ = std::fs::remove_file(&spill);
        match spilled {
            Ok((t, map)) => Ok((t, meta, Some(map))),
            // an unwritable spill directory costs the bound, not the texture
            Err(_) => Ok((built, meta, None)),
        }
    }

    /// Forget the texture of `path` (all decodings): the next request loads
    /// the file again. Textures already handed out stay valid.
    pub fn invalidate(&self, path: &Path) {
        let canon = std::fs::canonicalize(path).unwrap_or_else(|_| path.to_owned());
        let mut slots = self.inner.slots.lock().unwrap_or_else(|e| e.into_inner());
        slots.retain(|k, _| k.path != canon);
    }

    /// Bring resident texture bytes under the cap now (see the module
    /// docs). Returns the resident texture bytes it left.
    pub fn trim(&self) -> u64 {
        trim(&self.inner)
    }

    /// Counters and sizes.
    pub fn stats(&self) -> CacheStats {
        let c = &self.inner.counters;
        let (mut textures, mut pinned) = (0, 0);
        let slots: Vec<_> = self
            .inner
            .slots
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .values()
            .cloned()
            .collect();
        for s in slots {
            if let Ok(e) = s.try_lock()
                && let Some(e) = e.as_ref()
            {
                textures += 1;
                pinned += u64::from(e.map.is_none());
            }
        }
        CacheStats {
            max_bytes: self.max_bytes(),
            textures,
            hits: c.hits.load(Relaxed),
            misses: c.misses.load(Relaxed),
            evictions: c.evictions.load(Relaxed),
            evicted_bytes: c.evicted_bytes.load(Relaxed),
            resident_bytes: c.resident.load(Relaxed),
            peak_resident_bytes: c.peak.load(Relaxed),
            load_seconds: c.load_nanos.load(Relaxed) as f64 * 1e-9,
            pinned,
        }
    }
}

impl Drop for Inner {
    fn drop(&mut self) {
        self.stop.store(true, Relaxed);
    }
}

fn background(cache: Weak<Inner>) {
    loop {
        std::thread::sleep(TRIM_INTERVAL);
        let Some(inner) = cache.upgrade() else { return };
        if inner.stop.load(Relaxed) {
            return;
        }
        trim(&inner);
    }
}

/// Resident texture bytes of `inner`'s process now.
fn resident(inner: &Inner) -> Option<u64> {
    file_resident_bytes().map(|b| b.saturating_sub(inner.base))
}

fn trim(inner: &Inner) -> u64 {
    EPOCH.fetch_add(1, Relaxed);
    let Some(mut now) = resident(inner) else {
        return 0;
    };
    let c = &inner.counters;
    c.resident.store(now, Relaxed);
    c.peak.fetch_max(now, Relaxed);
    let cap = inner.max_bytes.load(Relaxed);
    EVERY.store(period(now, cap), Relaxed);
    if now <= cap {
        return now;
    }
    // One trimmer at a time, and the others wait for it: a thread that
    // found the cap exceeded faults in no more pages until it is met again
    // (the back-pressure that bounds the overshoot).
    let _one = inner.trimming.lock().unwrap_or_else(|e| e.into_inner());
    now = resident(inner).unwrap_or(0);
    if now <= cap {
        return now;
    }
    let low = cap - cap / 8;
    let slots: Vec<_> = inner
        .slots
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .values()
        .cloned()
        .collect();
    // least recently used first; slots being loaded are skipped
    let mut order: Vec<(u64, Arc<Mutex<Option<Entry>>>)> = slots
        .into_iter()
        .filter_map(|s| {
            let used = s.try_lock().ok()?.as_ref()?.usage.last.load(Relaxed);
            Some((used, s))
        })
        .collect();
    order.sort_by_key(|(used, _)| *used);
    for (_, slot) in order {
        let Ok(mut guard) = slot.try_lock() else {
            continue;
        };
        let Some(e) = guard.as_mut() else { continue };
        let Some(map) = e.map.clone() else { continue };
        let size = map.bytes().len();
        if e.clean_at > e.usage.last.load(Relaxed) {
            continue;
        }
        // the epoch before the first page is dropped: a lookup during the
        // sweep (other threads' trims move the epoch on) records at least
        // this, so the texture is not skipped while it has pages back
        let sweep = EPOCH.load(Relaxed);
        let mut dropped = 0;
        while dropped < size {
            if e.cursor >= size {
                e.cursor = 0;
            }
            let len = CHUNK.min(size - e.cursor);
            map.release(e.cursor, len);
            e.cursor += len;
            dropped += len;
            c.evictions.fetch_add(1, Relaxed);
            c.evicted_bytes.fetch_add(len as u64, Relaxed);
            now = resident(inner).unwrap_or(0);
            if now <= low {
                c.resident.store(now, Relaxed);
                return now;
            }
        }
        e.clean_at = sweep;
    }
    c.resident.store(now, Relaxed);
    now
}

/// Adds the time since `.1` to `.0` when dropped (on every way out).
struct Timed<'a>(&'a AtomicU64, Instant);

impl Drop for Timed<'_> {
    fn drop(&mut self) {
        self.0
            .fetch_add(self.1.elapsed().as_nanos() as u64, Relaxed);
    }
}

/// File-backed resident bytes of this process (`/proc/self/statm`, field
/// 3, in pages), where the kernel reports them.
///
/// Read through one descriptor kept open: a read is a `getpid` and one
/// `pread`, not an open, `statx`, read and close (trims near the cap run
/// every few lookups). A process forked after it was opened reads its own
/// file the slow way (`/proc/self` named the parent).
fn file_resident_bytes() -> Option<u64> {
    use std::os::unix::fs::FileExt;
    static STATM: OnceLock<Option<(u32, std::fs::File)>> = OnceLock::new();
    match STATM.get_or_init(|| {
        let f = std::fs::File::open("/proc/self/statm").ok()?;
        Some((std::process::id(), f))
    }) {
        Some((pid, f)) if *pid == std::process::id() => {
            let mut buf = [0u8; 256];
            let n = f.read_at(&mut buf, 0).ok()?;
            statm_file_bytes(std::str::from_utf8(&buf[..n]).ok()?)
        }
        _ => statm_file_bytes(&std::fs::read_to_string("/proc/self/statm").ok()?),
    }
}

/// The file-backed resident bytes in a `/proc/<pid>/statm` text: field 3,
/// in pages.
fn statm_file_bytes(text: &str) -> Option<u64> {
    let pages: u64 = text.split_whitespace().nth(2)?.parse().ok()?;
    Some(pages * page_size())
}

fn page_size() -> u64 {
    static SIZE: OnceLock<u64> = OnceLock::new();
    *SIZE.get_or_init(|| {
        // SAFETY: sysconf has no preconditions.
        let p = unsafe { libc::sysconf(libc::_SC_PAGESIZE) };
        u64::try_from(p).ok().filter(|&p| p > 0).unwrap_or(4096)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn checks_come_closer_as_the_cap_nears() {
        let cap = 1 << 30;
        assert_eq!(period(0, cap), TRIM_EVERY);
        assert_eq!(period(cap / 2, cap), TRIM_EVERY);
        // 1/8 below the cap, where a trim leaves it: 128 MiB of room
        assert_eq!(period(cap - cap / 8, cap), 32);
        assert_eq!(period(cap - 5 * PRESSED_BYTES, cap), 5);
        assert_eq!(period(cap - 1, cap), 1);
        assert_eq!(period(2 * cap, cap), 1);
        // a small cap is checked every lookup once half full
        assert_eq!(period(5 << 20, 8 << 20), 1);
    }

    /// The kept-open read agrees with a fresh read of the file, and follows
    /// pages faulted in between two reads.
    #[cfg(target_os = "linux")]
    #[test]
    fn resident_bytes_read_through_the_open_descriptor_are_current() {
        let fresh =
            || statm_file_bytes(&std::fs::read_to_string("/proc/self/statm").unwrap()).unwrap();
        let a = file_resident_bytes().unwrap();
        let b = fresh();
        let c = file_resident_bytes().unwrap();
        // other test threads may map files meanwhile
        assert!(
            a.min(c) <= b + (64 << 20) && b <= a.max(c) + (64 << 20),
            "{a} {b} {c}"
        );
        // 8 MiB of a file mapped and read: the count grows by about that
        // (a few tries: other tests' threads may drop pages meanwhile)
        let path = std::env::temp_dir().join(format!("fragtex-statm-{}", std::process::id()));
        std::fs::write(&path, vec![1u8; 8 << 20]).unwrap();
        let file = std::fs::File::open(&path).unwrap();
        let grew = (0..5).any(|_| {
            // SAFETY: the file is ours and is not changed while mapped.
            let map = unsafe { memmap2::Mmap::map(&file) }.unwrap();
            let before = file_resident_bytes().unwrap();
            let sum: u64 = map.iter().step_by(4096).map(|&b| u64::from(b)).sum();
            assert_eq!(sum, 2048);
            let after = file_resident_bytes().unwrap();
            after >= before + (6 << 20)
        });
        std::fs::remove_file(&path).unwrap();
        assert!(grew, "8 MiB read through a map never showed in the count");
    }
}
