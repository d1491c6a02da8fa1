//! Packed texture files (`.ftree`): write a [`Texture`] (its tree and its
//! prefix tables) to disk and open it again without unpacking, reading
//! everything in place from a memory map.
//!
//! The format is specified in `docs/format.md`. Version 3: a 64-byte
//! little-endian header (magic, version, channels, depth, source kind,
//! colour encoding, grid size, flags, section count, file length, CRC-32 of
//! the section table, CRC-32 of the header), a table of sections (kind,
//! offset, length, CRC-32 each) and the sections, each 64-byte aligned, in
//! exactly the layout a [`Tree`] and its [`PrefixTables`] hold in memory:
//! the record layout's node array, or the dense layout's means and leaf
//! bits; then the prefix tables. Version 1 files (a header and a node
//! array) still open, as record-layout trees without tables, and version 2
//! files (checkpoints stored strip by strip) open as they are.
//!
//! # Hostile input
//! Everything is checked before a texture is handed out: header checksum
//! and fields, every section inside the file, in order, aligned, of the
//! length its kind must have for the grid (so no size in the file can make
//! us allocate or read more than the file holds), every section's
//! checksum, then the content: the record layout's invariants
//! ([`Tree::from_parts`]: child blocks in bounds, depth-first, every node
//! reached once, finite means), the dense layout's (every coarser square's
//! mean and leaf bit exactly as computed from its children, padding zero),
//! and the prefix tables recomputed from the means and compared bit for
//! bit. A bad file is an [`Error::Decode`] with a one-line reason.
//!
//! # Threads
//! Validation runs on the thread that opens the file unless the host asks
//! for more ([`set_open_threads`], process-wide; C
//! `fragtex_texture_cache_set_open_threads`; `fragtex --open-threads`): a
//! library starts no threads of its own accord. With several, the
//! checksums, the dense layout's texels and levels and the prefix tables
//! are checked in contiguous chunks at once (`std::thread::scope`, threads
//! started for the one open and joined before it returns); the record
//! layout's walk stays on one thread (each block must follow the last
//! one). The checks are the same and so is the error: the first failure in
//! the order one thread checks, whatever the thread count.
//!
//! # Memory
//! [`open`] maps the file read-only. Validation reads every page, in file
//! order under sequential read-ahead (`MADV_SEQUENTIAL`: a file not in the
//! page cache is read in large requests, not a page a fault; several
//! threads each read a neighbouring chunk, so the reads still move through
//! the file together); then the map is advised random (`MADV_RANDOM`), so
//! a lookup's fault reads only its page. The pages validation has checked
//! are dropped from the resident set as it goes (`MADV_DONTNEED`, harmless
//! on a read-only file mapping: they fault back in from the page cache on
//! the next access; each thread drops them every 32 MiB it reads), so
//! after opening a lookup makes resident only the pages it touches.
//! Several processes opening the same file share its page cache.

mod header;
mod v1;

pub use header::{
    ALIGN, Encoding, FLAG_ALPHA, FLAG_DENSE, FLAG_TABLES, HEADER_SIZE, Header, MAGIC, MAX_SECTIONS,
    SECTION_ENTRY, Section, SectionKind, VERSION_MAJOR, VERSION_MAJOR_STRIP_ORDER, VERSION_MINOR,
};
pub use v1::write as write_v1;

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicU32, Ordering::Relaxed};

use crate::error::{Error, Result};
use crate::texture::Texture;
use crate::texture::dense::Dense;
use crate::texture::parallel;
use crate::texture::prefix_tables::{BLOCK_STRIPS, PrefixTables};
use crate::texture::storage::{Mapped, Storage};
use crate::texture::tree::{Source, Tree};

/// Most threads one open validates a file on: [`set_open_threads`] caps
/// what it is given here.
pub const MAX_OPEN_THREADS: u32 = 64;

/// The process's setting (see [`set_open_threads`]).
static OPEN_THREADS: AtomicU32 = AtomicU32::new(1);

/// Set how many threads validate a packed file while it opens, for the
/// whole process (every [`open`], [`read`] and [`from_bytes`], and so every
/// `.ftree` file the texture cache, a texture system or a render loads):
/// `1` (the default) validates on the calling thread and starts none; `0`
/// uses one thread per available core
/// (`std::thread::available_parallelism`); `n` at most `n` threads. Values
/// past [`MAX_OPEN_THREADS`] count as it. Opens already running keep the
/// count they started with; the last value set wins.
pub fn set_open_threads(n: u32) {
    OPEN_THREADS.store(n.min(MAX_OPEN_THREADS), Relaxed);
}

/// The setting [`set_open_threads`] last made (`0`: all cores), 1 unless
/// set.
pub fn open_threads() -> u32 {
    OPEN_THREADS.load(Relaxed)
}

/// The threads an open started now validates on: [`open_threads`] with
/// `0` resolved to the available cores, `1..=`[`MAX_OPEN_THREADS`].
pub fn open_thread_count() -> usize {
    thread_count(open_threads())
}

/// Threads for a thread setting (`0`: the available cores), at least 1,
/// at most [`MAX_OPEN_THREADS`].
fn thread_count(setting: u32) -> usize {
    let n = match setting {
        0 => std::thread::available_parallelism().map_or(1, |n| n.get()),
        n => n as usize,
    };
    n.clamp(1, MAX_OPEN_THREADS as usize)
}

fn decode_err(path: &Path, reason: impl std::fmt::Display) -> Error {
    Error::Decode {
        path: path.to_owned(),
        reason: reason.to_string(),
    }
}

/// The sections of `texture`, in file order, as `(kind, bytes)`.
fn sections(texture: &Texture) -> Vec<(SectionKind, std::borrow::Cow<'_, [u8]>)> {
    use std::borrow::Cow;
    let tree = texture.tree();
    let mut v: Vec<(SectionKind, Cow<'_, [u8]>)> = match (tree.records(), tree.dense()) {
        (Some(r), _) => vec![(SectionKind::Records, Cow::Borrowed(r))],
        (None, Some(d)) => vec![
            (SectionKind::Means, Cow::Borrowed(d.mean_bytes())),
            (SectionKind::Leaves, Cow::Borrowed(d.leaf_bytes())),
        ],
        (None, None) => unreachable!("a tree has one of the two layouts"),
    };
    if let Some(t) = texture.prefix_tables() {
        v.push((SectionKind::Tables, Cow::Owned(t.section_bytes())));
        if let Some(own) = t.own_bytes() {
            v.push((SectionKind::TableMeans, Cow::Borrowed(own)));
        }
    }
    v
}

/// Write `texture` (tree and prefix tables) in the packed format, version
/// 2 (`encoding` is recorded in the header).
pub fn write(texture: &Texture, encoding: Encoding, out: &mut impl Write) -> std::io::Result<()> {
    let tree = texture.tree();
    let parts = sections(texture);
    let mut flags = if tree.has_alpha() { FLAG_ALPHA } else { 0 };
    if tree.is_dense() {
        flags |= FLAG_DENSE;
    }
    if texture.prefix_tables().is_some() {
        flags |= FLAG_TABLES;
    }
    let mut at = (HEADER_SIZE + parts.len() * header::SECTION_ENTRY) as u64;
    let mut table = Vec::with_capacity(parts.len());
    for (kind, bytes) in &parts {
        at = at.next_multiple_of(ALIGN);
        table.push(Section {
            kind: *kind,
            offset: at,
            len: bytes.len() as u64,
            crc: crc32fast::hash(bytes),
        });
        at += bytes.len() as u64;
    }
    let h = Header {
        version_major: VERSION_MAJOR,
        version_minor: VERSION_MINOR,
        channels: tree.channels(),
        depth: tree.depth(),
        source: *tree.source(),
        encoding,
        width: tree.width(),
        height: tree.height(),
        flags,
        sections: table,
        file_len: at,
        header_crc: 0,
    };
    let head = h.to_bytes();
    out.write_all(&head)?;
    let mut pos = head.len() as u64;
    for ((_, bytes), s) in parts.iter().zip(&h.sections) {
        out.write_all(&vec![0u8; (s.offset - pos) as usize])?;
        out.write_all(bytes)?;
        pos = s.offset + s.len;
    }
    out.flush()
}

/// Write `texture` to the file `path` (created or replaced).
pub fn save(texture: &Texture, encoding: Encoding, path: &Path) -> Result<()> {
    let io = |source| Error::Io {
        path: path.to_owned(),
        source,
    };
    let f = std::fs::File::create(path).map_err(io)?;
    let mut w = std::io::BufWriter::with_capacity(1 << 20, f);
    write(texture, encoding, &mut w).map_err(io)?;
    w.into_inner()
        .map_err(|e| io(e.into_error()))?
        .sync_all()
        .map_err(io)
}

/// Check a section's checksum over its bytes, releasing mapped pages as it
/// goes; on `threads` threads, the bytes in 16 MiB chunks.
fn check_crc(s: &Section, storage: &Storage, threads: usize) -> std::result::Result<(), String> {
    const CHUNK: usize = 16 << 20;
    let bytes = storage.bytes();
    let got = if threads <= 1 {
        let mut crc = crc32fast::Hasher::new();
        for (i, c) in bytes.chunks(CHUNK).enumerate() {
            crc.update(c);
            storage.release_range(i * CHUNK, c.len());
        }
        crc.finalize()
    } else {
        // each chunk's checksum alone, joined in file order: CRC-32 of a
        // concatenation follows exactly from its parts' (and lengths)
        let parts = parallel::map(threads, bytes.len().div_ceil(CHUNK), |i| {
            let c = &bytes[i * CHUNK..bytes.len().min((i + 1) * CHUNK)];
            let mut crc = crc32fast::Hasher::new();
            crc.update(c);
            storage.release_range(i * CHUNK, c.len());
            crc
        });
        let mut crc = crc32fast::Hasher::new();
        for p in &parts {
            crc.combine(p);
        }
        crc.finalize()
    };
    if got != s.crc {
        return Err(format!(
            "{} section checksum mismatch (stored {:08x}, computed {got:08x})",
            s.kind.name(),
            s.crc
        ));
    }
    Ok(())
}

/// Build and validate the texture a checked header describes, its sections
/// read from `whole` (the file's bytes, owned or mapped), on up to
/// `threads` threads.
fn assemble(h: &Header, whole: &Storage, threads: usize) -> std::result::Result<Texture, String> {
    // Alignment padding is zero, so that a file has one spelling.
    let mut end = HEADER_SIZE + h.sections.len() * header::SECTION_ENTRY;
    if h.version_major == 1 {
        end = HEADER_SIZE;
    }
    for s in &h.sections {
        let gap = whole.slice(end, s.offset as usize - end);
        if gap.bytes().iter().any(|&b| b != 0) {
            return Err(format!(
                "padding before the {} section is not zero",
                s.kind.name()
            ));
        }
        end = (s.offset + s.len) as usize;
    }
    let part = |kind: SectionKind| -> std::result::Result<Option<Storage>, String> {
        let Some(s) = h.section(kind) else {
            return Ok(None);
        };
        let st = whole.slice(s.offset as usize, s.len as usize);
        check_crc(s, &st, threads)?;
        Ok(Some(st))
    };
    let records = part(SectionKind::Records)?;
    let means = part(SectionKind::Means)?;
    let leaves = part(SectionKind::Leaves)?;
    let tables = part(SectionKind::Tables)?;
    let table_means = part(SectionKind::TableMeans)?;
    let tree = match (records, means, leaves) {
        (Some(r), None, None) => {
            let len = r.bytes().len();
            let release = r.clone();
            let tree = Tree::from_storage(
                h.channels,
                h.width,
                h.height,
                r,
                h.source,
                // The depth-first walk moves forward through the array;
                // dropping the whole range now and then keeps only its
                // recent pages resident (the few it still needs fault back).
                &mut |_| release.release_range(0, len),
            )
            .map_err(|e| e.to_string())?;
            release.release();
            tree
        }
        (None, Some(m), Some(l)) => {
            let d = Dense::from_parts(h.width, h.height, h.channels, m, l)?;
            d.validate(threads)?;
            Tree::from_dense(h.channels, h.width, h.height, d, Source::Raster)
                .map_err(|e| e.to_string())?
        }
        _ => return Err("sections do not match the layout flag".into()),
    };
    let tables = match tables {
        Some(t) => {
            // version 2 stored the checkpoints strip by strip
            let block = if h.version_major == header::VERSION_MAJOR_STRIP_ORDER {
                1
            } else {
                BLOCK_STRIPS
            };
            let p = PrefixTables::from_section(&tree, t, table_means, block)?;
            p.validate(&tree, threads)?;
            p.release();
            Some(p)
        }
        None => None,
    };
    Ok(Texture::from_parts(tree, tables))
}

/// Decode and validate a packed texture held in memory (the sections are
/// copied once; nothing larger than `bytes` is allocated). `name` labels
/// errors. Validates on [`open_threads`] threads.
pub fn from_bytes(bytes: &[u8], name: &Path) -> Result<(Texture, Header)> {
    from_bytes_with_threads(bytes, name, open_threads())
}

/// [`from_bytes`] on `threads` threads (as [`set_open_threads`] counts
/// them: `0` all cores), whatever the process's setting.
pub fn from_bytes_with_threads(
    bytes: &[u8],
    name: &Path,
    threads: u32,
) -> Result<(Texture, Header)> {
    let h = Header::parse(bytes, bytes.len() as u64).map_err(|r| decode_err(name, r))?;
    let whole = Storage::Owned(bytes.to_vec());
    let t = assemble(&h, &whole, thread_count(threads)).map_err(|r| decode_err(name, r))?;
    Ok((t, h))
}

/// Open a packed texture file and validate it, reading everything in place
/// from a read-only memory map (see the module docs for what resident
/// memory that costs), on [`open_threads`] threads. The file must not be
/// modified or truncated while the texture is alive (as with any
/// memory-mapped file: a truncation would fault).
pub fn open(path: &Path) -> Result<Texture> {
    open_with_header(path).map(|(t, _)| t)
}

/// [`open`], also returning the decoded header.
pub fn open_with_header(path: &Path) -> Result<(Texture, Header)> {
    open_with_threads(path, open_threads())
}

/// [`open_with_header`] validating on `threads` threads (as
/// [`set_open_threads`] counts them: `0` all cores), whatever the
/// process's setting.
pub fn open_with_threads(path: &Path, threads: u32) -> Result<(Texture, Header)> {
    open_map(path, thread_count(threads)).map(|(t, h, _)| (t, h))
}

/// [`open`], also returning the whole file's map (for the texture cache to
/// drop pages of).
pub(crate) fn open_mapped(path: &Path) -> Result<(Texture, Mapped)> {
    open_map(path, open_thread_count()).map(|(t, _, m)| (t, m))
}

fn open_map(path: &Path, threads: usize) -> Result<(Texture, Header, Mapped)> {
    let io = |source| Error::Io {
        path: path.to_owned(),
        source,
    };
    let file = std::fs::File::open(path).map_err(io)?;
    let len = file.metadata().map_err(io)?.len();
    if len < HEADER_SIZE as u64 {
        return Err(decode_err(
            path,
            format!("truncated: {len} bytes, the header alone is {HEADER_SIZE}"),
        ));
    }
    // SAFETY: the map is read-only and every access to it is a bounds-checked
    // byte read, so whatever the file holds cannot cause undefined behaviour
    // through our code; the documented contract is that the file is not
    // modified or truncated while mapped (the same contract as every mmap
    // reader). The length was checked to be non-zero above.
    let map = Arc::new(unsafe { memmap2::Mmap::map(&file) }.map_err(io)?);
    let h = Header::parse(&map, map.len() as u64).map_err(|r| decode_err(path, r))?;
    let mapped = Mapped::new(map, 0);
    // validation reads every section in file order (several threads each
    // a neighbouring run of it); lookups afterwards read a page here and
    // there
    mapped.advise_sequential();
    let whole = Storage::Mapped(mapped.clone());
    let t = assemble(&h, &whole, threads).map_err(|r| decode_err(path, r))?;
    whole.release();
    mapped.advise_random();
    Ok((t, h, mapped))
}

/// Read a packed file whole into memory (no map) and validate it (on
/// [`open_threads`] threads): for hosts that cannot promise the file stays
/// unchanged while in use.
pub fn read(path: &Path) -> Result<(Texture, Header)> {
    let io = |source| Error::Io {
        path: PathBuf::from(path),
        source,
    };
    // a device or FIFO would read without end: regular files only
    if !std::fs::metadata(path).map_err(io)?.is_file() {
        return Err(io(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "not a regular file",
        )));
    }
    let bytes = std::fs::read(path).map_err(io)?;
    from_bytes(&bytes, path)
}

/// Whether `path` names a packed texture file (extension `.ftree`).
pub fn is_packed_path(path: &Path) -> bool {
    path.extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("ftree"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::texture::raster::{Texels, build_texture, build_tree};

    /// Detailed enough for the dense layout and tables.
    fn texture() -> Texture {
        let px: Vec<f32> = (0..128 * 128)
            .map(|i| ((i * 37) % 101) as f32 / 100.0)
            .collect();
        let t = build_texture(&Texels::from_f32(&px, 128, 128, 1, 128).unwrap(), None).unwrap();
        assert!(t.tree().is_dense() && t.prefix_tables().is_some());
        t
    }

    #[test]
    fn header_round_trips_and_detects_each_field() {
        let t = texture();
        let mut v = Vec::new();
        write(&t, Encoding::Linear, &mut v).unwrap();
        let h = Header::parse(&v, v.len() as u64).unwrap();
        assert_eq!(h.version_major, VERSION_MAJOR);
        assert!(h.is_dense() && h.has_tables());
        assert_eq!(h.to_bytes(), v[..h.to_bytes().len()]);
        assert!(Header::parse(&v, v.len() as u64 - 1).is_err());
        for i in 0..h.to_bytes().len() {
            let mut c = v.clone();
            c[i] ^= 0x10;
            assert!(Header::parse(&c, c.len() as u64).is_err(), "byte {i}");
        }
    }

    #[test]
    fn bytes_round_trip() {
        for t in [
            texture(),
            Texture::new(texture().tree().to_records().unwrap()),
        ] {
            let mut v = Vec::new();
            write(&t, Encoding::Srgb, &mut v).unwrap();
            let (u, h) = from_bytes(&v, Path::new("mem")).unwrap();
            assert_eq!(h.encoding, Encoding::Srgb);
            assert_eq!(u.tree().is_dense(), t.tree().is_dense());
            assert_eq!(u.bytes(), t.bytes());
            let mut again = Vec::new();
            write(&u, Encoding::Srgb, &mut again).unwrap();
            assert_eq!(again, v);
            assert!(!u.tree().is_mapped());
        }
    }

    #[test]
    fn version_1_files_still_open() {
        let t = build_tree(
            &Texels::from_f32(&[0.1, 0.2, 0.3, 0.4], 2, 2, 1, 2).unwrap(),
            None,
        )
        .unwrap();
        let mut v = Vec::new();
        write_v1(&t, Encoding::Linear, &mut v).unwrap();
        let (u, h) = from_bytes(&v, Path::new("v1")).unwrap();
        assert_eq!(h.version_major, 1);
        assert!(u.prefix_tables().is_none());
        assert_eq!(u.tree().records(), t.to_records().unwrap().records());
    }
}
