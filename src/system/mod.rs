//! The texture system: textures by file name, the way hosts written against
//! OpenImageIO's `TextureSystem` ask for them.
//!
//! A [`TextureSystem`] turns names into textures once and serves lookups on
//! them from any number of threads:
//! - names: relative names through a search path, `<UDIM>`-style patterns
//!   with one texture per tile ([`names`]);
//! - [`Handle`]s: a name resolved once, for lookups without the name's hash;
//! - lookups from OpenImageIO's derivatives or a pixel's exact quad
//!   ([`PixelFootprint`]), integrated by [`crate::filter_footprint`], with
//!   OpenImageIO's wrap, channel and missing-file rules ([`footprint`]);
//! - [`TextureSystem::invalidate`] for files changed on disk, per-file and
//!   total [`stats`](TextureSystem::stats), and an error log that names each
//!   missing or unreadable file once.
//!
//! Values are "as stored" by default, as OpenImageIO returns them (8-bit
//! codes / 255, floats as stored, no colour conversion);
//! [`SystemOptions::colour_space`] = [`ColourSpace::Srgb`] decodes integer
//! colour channels from sRGB instead.
//!
//! ```no_run
//! use fragtex::system::{LookupOptions, PixelFootprint, SystemOptions, TextureSystem};
//!
//! let ts = TextureSystem::new(SystemOptions::default())?;
//! let wood = ts.handle("wood.<UDIM>.tx");
//! let at = PixelFootprint::Derivatives { s: 1.25, t: 0.5, dsdx: 0.001, dtdx: 0.0, dsdy: 0.0, dtdy: 0.002 };
//! let mut rgb = [0.0f32; 3];
//! if let Err(e) = ts.texture_handle(&wood, &LookupOptions::default(), &at, &mut rgb, None) {
//!     eprintln!("{e}"); // rgb holds the missing colour
//! }
//! # Ok::<(), fragtex::Error>(())
//! ```
//!
//! Files are read by [`TextureSystem::open`], the one place a resolved path
//! becomes a texture; each file's entry keeps what it returned until the
//! file is invalidated. (A shared, bounded texture cache can take over
//! there.)

pub mod footprint;
pub mod names;

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, RwLock};
use std::time::{Instant, SystemTime};

use crate::error::{Error, Result};
use crate::lookup::filter::{FilterOptions, Magnification, Mode, filter_footprint};
use crate::lookup::wrap::Wrap;
use crate::texture::Texture;
use crate::texture::cache::TextureCache;
use crate::texture::colour::ColourSpace;
use crate::texture::load::{FileMeta, LoadOptions};
pub use footprint::{Channels, PixelFootprint, Widen};

/// The default relative accuracy of a lookup (the paper's delta).
pub const DEFAULT_DELTA: f64 = 0.05;

/// How a texture system is set up.
#[derive(Clone, Debug, PartialEq)]
pub struct SystemOptions {
    /// Directories searched, in order, for relative names that do not exist
    /// as given (OpenImageIO's `searchpath`; [`names::parse_search_path`]
    /// splits its `dir1:dir2` form).
    pub search_path: Vec<PathBuf>,
    /// Delta of lookups that do not set their own; `> 0`.
    pub delta: f64,
    /// How integer-coded files become values: [`ColourSpace::Linear`] (the
    /// default) takes them as stored, `code / max`, as OpenImageIO does;
    /// [`ColourSpace::Srgb`] decodes colour channels from sRGB. Float files
    /// are always as stored.
    pub colour_space: ColourSpace,
    /// The result of a lookup on a missing or unreadable file (channel `c`
    /// gets `missing_colour[c]`, channels past 4 the lookup's fill), unless
    /// the lookup brings its own; `None`: every channel gets the fill.
    pub missing_colour: Option<[f32; 4]>,
    /// Cap on resident texture memory in bytes; `0` keeps the cap in force.
    /// Files are loaded through the process's one bounded texture cache
    /// ([`TextureCache::global`], 1 GiB by default), so the cap is the
    /// process's: shared with every other texture system and the renderer,
    /// the last value set wins. Below
    /// [`crate::texture::cache::MIN_MAX_BYTES`] is an error.
    pub max_memory_bytes: u64,
    /// Tree depth for SVG files; `None` is the library default.
    pub vector_depth: Option<u8>,
}

impl Default for SystemOptions {
    fn default() -> SystemOptions {
        SystemOptions {
            search_path: Vec::new(),
            delta: DEFAULT_DELTA,
            colour_space: ColourSpace::Linear,
            missing_colour: None,
            max_memory_bytes: 0,
            vector_depth: None,
        }
    }
}

/// Default texture memory cap (1 GiB): the texture cache's.
pub const DEFAULT_MAX_MEMORY_BYTES: u64 = crate::texture::cache::DEFAULT_MAX_BYTES;

/// Options of one lookup (OpenImageIO's `TextureOpt`, in fragtex terms).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LookupOptions<'a> {
    /// Wrap per axis `[s, t]`; `None` is OpenImageIO's `WrapDefault`: the
    /// file's `wrapmodes` metadata (what `maketx` wrote), black if it has
    /// none.
    pub wrap: [Option<Wrap>; 2],
    /// File channel of result channel 0, value of channels past the file's,
    /// and the grey-to-RGB rule.
    pub channels: Channels,
    /// The result on a missing or unreadable file, one value per result
    /// channel (at least as many as asked for), overriding
    /// [`SystemOptions::missing_colour`].
    pub missing_colour: Option<&'a [f32]>,
    /// Delta of this lookup; `None`: the system's.
    pub delta: Option<f64>,
    /// OpenImageIO's `swidth`/`twidth` and `sblur`/`tblur`.
    pub widen: Widen,
    /// OpenImageIO's `flip_t` attribute: `t` counts up from the bottom of
    /// each texture (of each UDIM tile, after the tile is chosen).
    pub flip_t: bool,
    pub mode: Mode,
    pub magnification: Magnification,
    /// Work budget (see [`FilterOptions::budget`]).
    pub budget: u32,
}

impl Default for LookupOptions<'_> {
    fn default() -> Self {
        let f = FilterOptions::default();
        LookupOptions {
            wrap: [None, None],
            channels: Channels {
                first: 0,
                fill: 0.0,
                grey_to_rgb: false,
            },
            missing_colour: None,
            delta: None,
            widen: Widen::default(),
            flip_t: false,
            mode: f.mode,
            magnification: f.magnification,
            budget: f.budget,
        }
    }
}

/// Output slices for a result's derivatives in `s` and `t` (one value per
/// result channel each), OpenImageIO's `dresultds`, `dresultdt`.
pub type Gradient<'a> = Option<(&'a mut [f32], &'a mut [f32])>;

/// A name resolved once: lookups by handle skip the name's hash and map.
/// Cheap to clone; valid for the life of the system that made it.
#[derive(Clone, Debug)]
pub struct Handle(Arc<Entry>);

impl Handle {
    /// The name the handle was made from.
    pub fn name(&self) -> &str {
        &self.0.name
    }

    /// Whether the name is a UDIM pattern (a texture per tile).
    pub fn is_udim(&self) -> bool {
        matches!(self.0.kind, EntryKind::Udim(_))
    }
}

/// Per-file figures of [`TextureSystem::stats`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FileStats {
    /// The name as asked (for a UDIM tile, the pattern with its tile substituted).
    pub name: String,
    /// The file it resolved to when last opened.
    pub path: Option<PathBuf>,
    /// Open now (resident)?
    pub loaded: bool,
    /// Last open failed (missing or unreadable)?
    pub failed: bool,
    /// Size and channels of the open texture (0 if not open).
    pub width: u32,
    pub height: u32,
    pub channels: u8,
    /// Format read (`"tiff"`, `"png"`, ...; `""` if not open).
    pub format: &'static str,
    /// Lookups answered from this file, and those that met a missing or
    /// unreadable file.
    pub lookups: u64,
    pub failed_lookups: u64,
    /// Times the file was opened, and the seconds it took in total.
    pub opens: u64,
    pub open_seconds: f64,
    /// Bytes the open texture holds (tree and tables).
    pub bytes: u64,
    pub invalidations: u64,
}

/// Totals of [`TextureSystem::stats`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SystemStats {
    /// Files named so far (UDIM tiles counted as files), open now, failed.
    pub files: u64,
    pub files_loaded: u64,
    pub files_failed: u64,
    /// UDIM patterns named so far.
    pub udim_patterns: u64,
    pub lookups: u64,
    pub failed_lookups: u64,
    pub opens: u64,
    pub open_seconds: f64,
    /// Bytes held by open textures.
    pub bytes: u64,
    pub invalidations: u64,
    /// The memory cap in force (bytes; see [`SystemOptions::max_memory_bytes`]).
    pub max_memory_bytes: u64,
    pub files_stats: Vec<FileStats>,
}

/// Textures by file name (see the module documentation). `Send + Sync`:
/// share one between threads by reference or `Arc`.
#[derive(Debug)]
pub struct TextureSystem {
    options: RwLock<SystemOptions>,
    /// `options.delta` as f64 bits, read by every lookup without a lock.
    delta: AtomicU64,
    entries: RwLock<Entries>,
    errors: Mutex<Vec<String>>,
    id: u64,
}

#[derive(Debug, Default)]
struct Entries {
    by_name: HashMap<String, Arc<Entry>>,
    /// Every entry in creation order (entries are never removed, so indices
    /// and handles stay valid).
    order: Vec<Arc<Entry>>,
    /// The file entries (not UDIM patterns) in creation order: the index
    /// of [`TextureSystem::file_stats`].
    files: Vec<Arc<Entry>>,
}

#[derive(Debug)]
struct Entry {
    system: u64,
    name: String,
    kind: EntryKind,
}

#[derive(Debug)]
enum EntryKind {
    File(FileSlot),
    Udim(UdimSet),
}

/// One file: opened on first use, kept until invalidated.
#[derive(Debug, Default)]
struct FileSlot {
    state: RwLock<SlotState>,
    /// Held while opening, so one thread opens and the others wait for it.
    opening: Mutex<()>,
    /// The failure has been written to the error log (once per file).
    reported: AtomicBool,
    lookups: AtomicU64,
    failed_lookups: AtomicU64,
    opens: AtomicU64,
    open_nanos: AtomicU64,
    invalidations: AtomicU64,
}

#[derive(Debug, Default)]
enum SlotState {
    #[default]
    Unopened,
    Open(Opened),
    Failed(Failure),
}

/// A file as [`TextureSystem::open`] returned it.
#[derive(Debug)]
struct Opened {
    texture: Arc<Texture>,
    meta: FileMeta,
    /// Wrap per axis when a lookup asks for the default.
    wrap: [Wrap; 2],
    path: PathBuf,
    modified: Option<SystemTime>,
}

/// Why a file could not be used: kept so each lookup can report it without
/// retrying the file.
#[derive(Clone, Debug)]
struct Failure {
    path: PathBuf,
    io: Option<std::io::ErrorKind>,
    message: String,
}

impl Failure {
    fn of(path: &Path, e: &Error) -> Failure {
        let (io, message) = match e {
            Error::Io { source, .. } => (Some(source.kind()), source.to_string()),
            Error::Decode { reason, .. } => (None, reason.clone()),
            other => (None, other.to_string()),
        };
        Failure {
            path: path.to_owned(),
            io,
            message,
        }
    }

    fn error(&self) -> Error {
        match self.io {
            Some(kind) => Error::Io {
                path: self.path.clone(),
                source: std::io::Error::new(kind, self.message.clone()),
            },
            None => Error::Decode {
                path: self.path.clone(),
                reason: self.message.clone(),
            },
        }
    }
}

/// A UDIM pattern: its tiles' entries, found once each.
#[derive(Debug, Default)]
struct UdimSet {
    tiles: RwLock<HashMap<(u32, u32), Arc<Entry>>>,
    /// A lookup outside every tile has been logged.
    reported: AtomicBool,
}

/// `OpenImageIO`'s names of wrap modes in a `wrapmodes` string; anything
/// unknown (or missing) is black, as OpenImageIO's default.
fn wrap_of_name(name: &str) -> Wrap {
    match name.trim().to_ascii_lowercase().as_str() {
        "periodic" | "periodic_pow2" | "periodic_sharedborder" | "repeat" => Wrap::Repeat,
        "clamp" => Wrap::Clamp,
        "mirror" => Wrap::Mirror,
        _ => Wrap::Black,
    }
}

/// The default wrap of a file from its `wrapmodes` metadata: `"s,t"` or one
/// mode for both; black without it.
pub fn default_wrap(wrap_modes: Option<&str>) -> [Wrap; 2] {
    match wrap_modes {
        None => [Wrap::Black; 2],
        Some(w) => match w.split_once(',') {
            Some((s, t)) => [wrap_of_name(s), wrap_of_name(t)],
            None => [wrap_of_name(w); 2],
        },
    }
}

fn next_system_id() -> u64 {
    static NEXT: AtomicU64 = AtomicU64::new(1);
    NEXT.fetch_add(1, Ordering::Relaxed)
}

fn read<T>(l: &RwLock<T>) -> std::sync::RwLockReadGuard<'_, T> {
    // A panic never happens while these are held; should one, the data
    // (maps, states) is still consistent, so carry on rather than panic.
    l.read().unwrap_or_else(|e| e.into_inner())
}

fn write<T>(l: &RwLock<T>) -> std::sync::RwLockWriteGuard<'_, T> {
    l.write().unwrap_or_else(|e| e.into_inner())
}

fn lock<T>(l: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    l.lock().unwrap_or_else(|e| e.into_inner())
}

fn check_delta(delta: f64) -> Result<()> {
    if !delta.is_finite() {
        return Err(Error::NonFinite("delta"));
    }
    if delta <= 0.0 {
        return Err(Error::InvalidArgument(format!(
            "delta must be > 0, got {delta}"
        )));
    }
    Ok(())
}

impl TextureSystem {
    /// A texture system with `options` (checked: delta finite and > 0).
    pub fn new(options: SystemOptions) -> Result<TextureSystem> {
        check_delta(options.delta)?;
        if options.max_memory_bytes != 0 {
            TextureCache::global().set_max_bytes(options.max_memory_bytes)?;
        }
        Ok(TextureSystem {
            delta: AtomicU64::new(options.delta.to_bits()),
            options: RwLock::new(options),
            entries: RwLock::new(Entries::default()),
            errors: Mutex::new(Vec::new()),
            id: next_system_id(),
        })
    }

    /// The options in force.
    pub fn options(&self) -> SystemOptions {
        read(&self.options).clone()
    }

    /// Replace the search path (for names opened from now on; invalidate
    /// to re-resolve open ones).
    pub fn set_search_path(&self, search_path: Vec<PathBuf>) {
        write(&self.options).search_path = search_path;
    }

    /// Change the default delta (`> 0`).
    pub fn set_delta(&self, delta: f64) -> Result<()> {
        check_delta(delta)?;
        write(&self.options).delta = delta;
        self.delta.store(delta.to_bits(), Ordering::Relaxed);
        Ok(())
    }

    // ------------------------------------------------------------ names

    /// Resolve `name` once: its entry, created on first use (a UDIM pattern
    /// when it holds a tile token and no file of that very name exists).
    /// Never fails: a missing file shows at lookup.
    pub fn handle(&self, name: &str) -> Handle {
        if let Some(e) = read(&self.entries).by_name.get(name) {
            return Handle(e.clone());
        }
        let kind = if names::has_udim_token(name)
            && !names::resolve(Path::new(name), &read(&self.options).search_path).exists()
        {
            EntryKind::Udim(UdimSet::default())
        } else {
            EntryKind::File(FileSlot::default())
        };
        let mut entries = write(&self.entries);
        // another thread may have made it meanwhile
        if let Some(e) = entries.by_name.get(name) {
            return Handle(e.clone());
        }
        let e = Arc::new(Entry {
            system: self.id,
            name: name.to_owned(),
            kind,
        });
        entries.by_name.insert(name.to_owned(), e.clone());
        entries.order.push(e.clone());
        if matches!(e.kind, EntryKind::File(_)) {
            entries.files.push(e.clone());
        }
        Handle(e)
    }

    /// Whether `h` was made by this system.
    pub fn owns(&self, h: &Handle) -> bool {
        h.0.system == self.id
    }

    fn tile_entry(&self, pattern: &Entry, set: &UdimSet, tile: (u32, u32)) -> Arc<Entry> {
        if let Some(e) = read(&set.tiles).get(&tile) {
            return e.clone();
        }
        let name = names::tile_name(&pattern.name, tile.0, tile.1);
        let h = self.handle(&name);
        write(&set.tiles).insert(tile, h.0.clone());
        h.0
    }

    // ------------------------------------------------------------ files

    /// The one place a resolved file becomes a texture: read and built
    /// with this system's colour rule, with the file's metadata. Every
    /// entry calls it on first use and after an invalidation.
    pub fn open(&self, path: &Path) -> Result<(Arc<Texture>, FileMeta)> {
        let o = read(&self.options);
        let load = LoadOptions {
            colour_space: o.colour_space,
            vector_depth: o.vector_depth,
        };
        drop(o);
        TextureCache::global().get_with_meta(path, &load)
    }

    /// Open `slot` (named `name`) unless it already is; the open state is
    /// then read under the slot's lock by `use_it`.
    fn with_file<R>(
        &self,
        name: &str,
        slot: &FileSlot,
        use_it: impl FnOnce(&Opened) -> R,
    ) -> std::result::Result<R, Failure> {
        {
            let st = read(&slot.state);
            match &*st {
                SlotState::Open(o) => return Ok(use_it(o)),
                SlotState::Failed(f) => return Err(f.clone()),
                SlotState::Unopened => {}
            }
        }
        let _opening = lock(&slot.opening);
        if matches!(*read(&slot.state), SlotState::Unopened) {
            let path = names::resolve(Path::new(name), &read(&self.options).search_path);
            let t0 = Instant::now();
            let r = self.open(&path);
            slot.opens.fetch_add(1, Ordering::Relaxed);
            slot.open_nanos
                .fetch_add(t0.elapsed().as_nanos() as u64, Ordering::Relaxed);
            let state = match r {
                Ok((texture, meta)) => {
                    let modified = std::fs::metadata(&path).and_then(|m| m.modified()).ok();
                    SlotState::Open(Opened {
                        wrap: default_wrap(meta.wrap_modes.as_deref()),
                        texture,
                        meta,
                        path,
                        modified,
                    })
                }
                Err(e) => SlotState::Failed(Failure::of(&path, &e)),
            };
            *write(&slot.state) = state;
        }
        let st = read(&slot.state);
        match &*st {
            SlotState::Open(o) => Ok(use_it(o)),
            SlotState::Failed(f) => Err(f.clone()),
            // invalidated between the two locks: report it as not open
            SlotState::Unopened => Err(Failure {
                path: PathBuf::from(name),
                io: Some(std::io::ErrorKind::Interrupted),
                message: "invalidated while opening".into(),
            }),
        }
    }

    fn log_once(&self, flag: &AtomicBool, message: impl FnOnce() -> String) {
        if !flag.swap(true, Ordering::Relaxed) {
            lock(&self.errors).push(message());
        }
    }

    // ------------------------------------------------------------ lookups

    /// Look `name` up (see [`TextureSystem::texture_handle`]).
    pub fn texture(
        &self,
        name: &str,
        options: &LookupOptions<'_>,
        at: &PixelFootprint,
        out: &mut [f32],
        gradient: Gradient<'_>,
    ) -> Result<()> {
        let h = self.handle(name);
        self.texture_handle(&h, options, at, out, gradient)
    }

    /// Filter the texture behind `handle` over the footprint `at`: the mean
    /// of the texture over the footprint (linear in its values, alpha
    /// premultiplied as stored), to the lookup's delta, into `out` (one
    /// value per channel asked for: file channel `first + c`, the fill past
    /// the file's). With `gradient`, also the result's derivatives in `s`
    /// and `t` (central differences of the same filter moved by half the
    /// footprint's extent, or half a texel if smaller: 4 more lookups).
    ///
    /// Errors (and what `out` then holds):
    /// - a missing or unreadable file, or a UDIM tile that does not exist or
    ///   a centre outside every tile: `Error::Io` / `Error::Decode`, `out` =
    ///   the missing colour (the lookup's, else the system's, else the
    ///   fill); each file is named once in [`TextureSystem::errors`];
    /// - non-finite coordinates or delta, delta <= 0, a zero budget, a
    ///   handle of another system: `out` = the fill.
    ///
    /// Gradients are 0 on failure.
    pub fn texture_handle(
        &self,
        handle: &Handle,
        options: &LookupOptions<'_>,
        at: &PixelFootprint,
        out: &mut [f32],
        mut gradient: Gradient<'_>,
    ) -> Result<()> {
        if let Some((ds, dt)) = gradient.as_mut() {
            ds.fill(0.0);
            dt.fill(0.0);
        }
        let fail_fill = |out: &mut [f32], e: Error| {
            out.fill(options.channels.fill);
            Err(e)
        };
        if !self.owns(handle) {
            return fail_fill(
                out,
                Error::InvalidArgument("the handle belongs to another texture system".into()),
            );
        }
        let delta = match options.delta {
            Some(d) => d,
            None => f64::from_bits(self.delta.load(Ordering::Relaxed)),
        };
        if let Err(e) = check_delta(delta) {
            return fail_fill(out, e);
        }
        let entry = &handle.0;
        // a UDIM tile's entry, kept alive for the lookup (a plain file needs
        // no reference count of its own: the handle holds it)
        let tile: Arc<Entry>;
        let (file, at): (&Entry, PixelFootprint) = match &entry.kind {
            EntryKind::File(_) => (entry, *at),
            EntryKind::Udim(set) => match footprint::localise(at) {
                Some((t, local)) => {
                    tile = self.tile_entry(entry, set, t);
                    (&tile, local)
                }
                None => {
                    let c = at.centre();
                    if !c[0].is_finite() || !c[1].is_finite() {
                        return fail_fill(out, Error::NonFinite("lookup coordinates"));
                    }
                    self.log_once(&set.reported, || {
                        format!(
                            "{}: lookups outside every UDIM tile (e.g. s = {}, t = {})",
                            entry.name, c[0], c[1]
                        )
                    });
                    let e = Error::Io {
                        path: PathBuf::from(&entry.name),
                        source: std::io::Error::new(
                            std::io::ErrorKind::NotFound,
                            format!(
                                "no UDIM tile at s = {}, t = {} (u must be 0..10)",
                                c[0], c[1]
                            ),
                        ),
                    };
                    self.write_missing(options, out);
                    return Err(e);
                }
            },
        };
        let EntryKind::File(slot) = &file.kind else {
            // tile names hold no tokens, so a tile is always a file
            return fail_fill(out, Error::InvalidArgument("UDIM tile is a pattern".into()));
        };
        slot.lookups.fetch_add(1, Ordering::Relaxed);
        let at = if options.flip_t { at.flipped_t() } else { at };
        let filter = |o: &Opened, fp: &PixelFootprint, out: &mut [f32]| -> Result<()> {
            let quad = footprint::to_quad(fp, &options.widen);
            let f = filter_footprint(
                &quad,
                &o.texture,
                delta,
                &FilterOptions {
                    wrap: [
                        options.wrap[0].unwrap_or(o.wrap[0]),
                        options.wrap[1].unwrap_or(o.wrap[1]),
                    ],
                    mode: options.mode,
                    magnification: options.magnification,
                    budget: options.budget,
                    // a derivative footprint is a parallelogram: affine,
                    // its projective weight is constant
                    weighting: crate::lookup::weighting::Weighting::Uniform,
                },
            )?;
            let n = usize::from(o.texture.tree().channels());
            footprint::write_channels(&f.colour, n, &options.channels, out);
            Ok(())
        };
        let want_gradient = gradient.is_some();
        let r = self.with_file(&file.name, slot, |o| -> Result<Option<[Vec<f32>; 2]>> {
            filter(o, &at, out)?;
            if !want_gradient {
                return Ok(None);
            }
            let tree = o.texture.tree();
            let steps = footprint::gradient_steps(
                &footprint::to_quad(&at, &options.widen),
                [tree.width(), tree.height()],
            );
            let n = out.len();
            let (mut a, mut b) = (vec![0.0f32; n], vec![0.0f32; n]);
            let mut grad = [vec![0.0f32; n], vec![0.0f32; n]];
            for (axis, d) in grad.iter_mut().enumerate() {
                let h = steps[axis];
                let step = |k: f64| {
                    if axis == 0 {
                        at.translated(k * h, 0.0)
                    } else {
                        at.translated(0.0, k * h)
                    }
                };
                filter(o, &step(1.0), &mut a)?;
                filter(o, &step(-1.0), &mut b)?;
                // the lookup's t is the file's 1 - t under flip_t
                let sign = if axis == 1 && options.flip_t {
                    -1.0
                } else {
                    1.0
                };
                for (i, v) in d.iter_mut().enumerate() {
                    if !source_is_fill(options, o, i) {
                        *v = (sign * f64::from(a[i] - b[i]) / (2.0 * h)) as f32;
                    }
                }
            }
            Ok(Some(grad))
        });
        let r = r.map(|g| {
            g.map(|g| {
                if let (Some((ds, dt)), Some([gs, gt])) = (gradient, g) {
                    // extra slots stay 0; missing ones are simply not written
                    ds.iter_mut().zip(&gs).for_each(|(d, g)| *d = *g);
                    dt.iter_mut().zip(&gt).for_each(|(d, g)| *d = *g);
                }
            })
        });
        match r {
            Ok(Ok(())) => Ok(()),
            Ok(Err(e)) => fail_fill(out, e),
            Err(f) => {
                slot.failed_lookups.fetch_add(1, Ordering::Relaxed);
                self.log_once(&slot.reported, || format!("{}: {}", file.name, f.error()));
                self.write_missing(options, out);
                Err(f.error())
            }
        }
    }

    fn write_missing(&self, options: &LookupOptions<'_>, out: &mut [f32]) {
        let sys = read(&self.options).missing_colour;
        for (c, o) in out.iter_mut().enumerate() {
            *o = match (options.missing_colour, sys) {
                (Some(m), _) => m.get(c).copied().unwrap_or(options.channels.fill),
                (None, Some(m)) => m.get(c).copied().unwrap_or(options.channels.fill),
                (None, None) => options.channels.fill,
            };
        }
    }

    // ------------------------------------------------------------ cache

    /// Forget what was read of `name` (a file, a UDIM pattern's tiles, or
    /// an entry whose resolved path is `name`), so the next lookup reads it
    /// again; with `force` false only if the file changed on disk since
    /// (its modification time) or failed. Handles stay valid. Returns the
    /// number of files invalidated.
    pub fn invalidate(&self, name: &str, force: bool) -> usize {
        let entries: Vec<Arc<Entry>> = read(&self.entries).order.clone();
        let mut n = 0;
        for e in &entries {
            match &e.kind {
                EntryKind::File(slot) => {
                    let hit =
                        e.name == name || slot_path(slot).is_some_and(|p| p == Path::new(name));
                    if hit && invalidate_slot(slot, force) {
                        n += 1;
                    }
                }
                EntryKind::Udim(set) if e.name == name => {
                    for t in read(&set.tiles).values() {
                        if let EntryKind::File(slot) = &t.kind
                            && invalidate_slot(slot, force)
                        {
                            n += 1;
                        }
                    }
                    set.reported.store(false, Ordering::Relaxed);
                }
                EntryKind::Udim(_) => {}
            }
        }
        n
    }

    /// [`TextureSystem::invalidate`] for every file.
    pub fn invalidate_all(&self, force: bool) -> usize {
        let entries: Vec<Arc<Entry>> = read(&self.entries).order.clone();
        let mut n = 0;
        for e in &entries {
            match &e.kind {
                EntryKind::File(slot) => {
                    if invalidate_slot(slot, force) {
                        n += 1;
                    }
                }
                EntryKind::Udim(set) => set.reported.store(false, Ordering::Relaxed),
            }
        }
        n
    }

    // ------------------------------------------------------------ reports

    /// The error log: one line per missing or unreadable file (and per UDIM
    /// pattern looked up outside its tiles), in the order met; `clear`
    /// empties it.
    pub fn errors(&self, clear: bool) -> Vec<String> {
        let mut e = lock(&self.errors);
        if clear {
            std::mem::take(&mut *e)
        } else {
            e.clone()
        }
    }

    /// Remove the first `n` lines of the error log (those a caller has read
    /// with [`TextureSystem::errors`]`(false)`), keeping any logged since.
    pub fn drain_errors(&self, n: usize) {
        let mut e = lock(&self.errors);
        let n = n.min(e.len());
        e.drain(..n);
    }

    /// Whether the error log holds anything.
    pub fn has_errors(&self) -> bool {
        !lock(&self.errors).is_empty()
    }

    /// Figures per file and in total.
    pub fn stats(&self) -> SystemStats {
        let (files, patterns) = {
            let e = read(&self.entries);
            (e.files.clone(), (e.order.len() - e.files.len()) as u64)
        };
        let mut s = SystemStats {
            max_memory_bytes: self.max_memory_bytes(),
            udim_patterns: patterns,
            ..SystemStats::default()
        };
        for e in &files {
            let f = file_stats_of(e);
            s.files += 1;
            s.files_loaded += u64::from(f.loaded);
            s.files_failed += u64::from(f.failed);
            s.lookups += f.lookups;
            s.failed_lookups += f.failed_lookups;
            s.opens += f.opens;
            s.open_seconds += f.open_seconds;
            s.bytes += f.bytes;
            s.invalidations += f.invalidations;
            s.files_stats.push(f);
        }
        s
    }

    /// Figures of file `index` (files in the order they were first named,
    /// UDIM tiles included, patterns not), `None` past the last.
    pub fn file_stats(&self, index: usize) -> Option<FileStats> {
        let e = read(&self.entries).files.get(index)?.clone();
        Some(file_stats_of(&e))
    }

    /// The memory cap in force, in bytes (see [`SystemOptions::max_memory_bytes`]).
    pub fn max_memory_bytes(&self) -> u64 {
        TextureCache::global().max_bytes()
    }

    /// Zero the lookup and open counters (files stay open).
    pub fn reset_stats(&self) {
        for e in read(&self.entries).order.iter() {
            if let EntryKind::File(slot) = &e.kind {
                for c in [
                    &slot.lookups,
                    &slot.failed_lookups,
                    &slot.opens,
                    &slot.open_nanos,
                    &slot.invalidations,
                ] {
                    c.store(0, Ordering::Relaxed);
                }
            }
        }
    }
}

/// Whether result channel `i` of a lookup is a fill channel of this file
/// (its derivative is 0).
fn source_is_fill(options: &LookupOptions<'_>, o: &Opened, i: usize) -> bool {
    footprint::source_channel(
        &options.channels,
        usize::from(o.texture.tree().channels()),
        i,
    )
    .is_none()
}

fn file_stats_of(e: &Entry) -> FileStats {
    let mut f = FileStats {
        name: e.name.clone(),
        ..FileStats::default()
    };
    let EntryKind::File(slot) = &e.kind else {
        return f;
    };
    f.lookups = slot.lookups.load(Ordering::Relaxed);
    f.failed_lookups = slot.failed_lookups.load(Ordering::Relaxed);
    f.opens = slot.opens.load(Ordering::Relaxed);
    f.open_seconds = slot.open_nanos.load(Ordering::Relaxed) as f64 * 1e-9;
    f.invalidations = slot.invalidations.load(Ordering::Relaxed);
    match &*read(&slot.state) {
        SlotState::Open(o) => {
            let t = o.texture.tree();
            f.loaded = true;
            f.path = Some(o.path.clone());
            (f.width, f.height, f.channels) = (t.width(), t.height(), t.channels());
            f.format = o.meta.format;
            f.bytes = o.texture.bytes() as u64;
        }
        SlotState::Failed(x) => {
            f.failed = true;
            f.path = Some(x.path.clone());
        }
        SlotState::Unopened => {}
    }
    f
}

fn slot_path(slot: &FileSlot) -> Option<PathBuf> {
    match &*read(&slot.state) {
        SlotState::Open(o) => Some(o.path.clone()),
        SlotState::Failed(f) => Some(f.path.clone()),
        SlotState::Unopened => None,
    }
}

/// Drop what `slot` holds (see [`TextureSystem::invalidate`]); whether it did.
fn invalidate_slot(slot: &FileSlot, force: bool) -> bool {
    let mut st = write(&slot.state);
    let go = match &*st {
        SlotState::Unopened => false,
        SlotState::Failed(_) => true,
        SlotState::Open(o) => {
            force || {
                let now = std::fs::metadata(&o.path).and_then(|m| m.modified()).ok();
                now.is_none() || now != o.modified
            }
        }
    };
    if go {
        if let SlotState::Open(o) = &*st {
            TextureCache::global().invalidate(&o.path);
        }
        *st = SlotState::Unopened;
        slot.reported.store(false, Ordering::Relaxed);
        slot.invalidations.fetch_add(1, Ordering::Relaxed);
    }
    go
}
