//! Packed tree files (`.ftree`): write a [`Tree`] to disk and open it again
//! without unpacking, reading the node records in place from a memory map.
//!
//! The format is specified in `docs/format.md`: a 64-byte little-endian
//! header (magic, version, channels, depth, source kind, colour encoding,
//! grid size, flags, record size, node count, node offset, CRC-32 of the
//! node array, CRC-32 of the header) followed by the node array in exactly
//! the layout a [`Tree`] holds in memory ([`crate::texture::tree::record_size`] bytes
//! per node: the first child's index, then `channels` means).
//!
//! # Hostile input
//! Everything is checked before a tree is handed out: header checksum and
//! fields, the file length against the claimed node count (so no size in
//! the file can make us allocate or read more than the file holds), the
//! node-array checksum, and then the tree invariants of
//! [`Tree::from_parts`] (every child block in bounds, allocated depth-first
//! after its parent, every node reached once, finite means, one-cell nodes
//! are leaves). A bad file is an [`Error::Decode`] with a one-line reason.
//!
//! # Memory
//! [`open`] maps the file read-only. Validation reads every page once; the
//! pages it has checked are dropped from the resident set as it goes
//! (`MADV_DONTNEED`, harmless on a read-only file mapping: they fault back
//! in from the page cache on the next access), so after opening a lookup
//! makes resident only the pages it touches. Several processes opening the
//! same file share its page cache.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use crate::error::{Error, Result};
use crate::texture::storage::{Mapped, Storage};
use crate::texture::tree::{Source, Tree, depth_for, record_size};

/// The first 8 bytes of every packed tree file. The `\r\n` and `\x1a` catch
/// text-mode transfers that rewrite line ends, like PNG's signature.
pub const MAGIC: [u8; 8] = *b"FTREE\r\n\x1a";
/// Major version written and the only one read; a reader rejects others.
pub const VERSION_MAJOR: u16 = 1;
/// Minor version written; readers of the same major version ignore it.
pub const VERSION_MINOR: u16 = 0;
/// Bytes of the header; the node array starts right after it in version 1.
pub const HEADER_SIZE: usize = 64;
/// Flag bit 0: the last channel is premultiplied alpha (set exactly when
/// `channels` is 2 or 4). Other bits are reserved and must be 0.
pub const FLAG_ALPHA: u32 = 1;

/// How the texture's integer samples were decoded before the tree was built
/// (informational: the stored means are always linear, premultiplied).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Encoding {
    /// Not recorded.
    Unknown = 0,
    /// Integer samples taken as linear data (`--raw`).
    Linear = 1,
    /// Integer samples decoded from sRGB.
    Srgb = 2,
    /// Float samples (EXR), linear.
    Float = 3,
}

impl Encoding {
    fn from_u8(v: u8) -> Option<Self> {
        Some(match v {
            0 => Encoding::Unknown,
            1 => Encoding::Linear,
            2 => Encoding::Srgb,
            3 => Encoding::Float,
            _ => return None,
        })
    }

    /// Lower-case name as `fragtex inspect` prints it.
    pub fn name(self) -> &'static str {
        match self {
            Encoding::Unknown => "unknown",
            Encoding::Linear => "linear",
            Encoding::Srgb => "srgb",
            Encoding::Float => "float",
        }
    }
}

/// A decoded, checked header (see `docs/format.md` for the byte layout).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Header {
    pub version_major: u16,
    pub version_minor: u16,
    pub channels: u8,
    /// `ceil(log2(max(width, height)))`, checked against the grid.
    pub depth: u8,
    pub source: Source,
    pub encoding: Encoding,
    /// Grid size in cells (texels for a raster tree).
    pub width: u32,
    pub height: u32,
    pub flags: u32,
    /// Bytes per node record: `4 * (channels + 1)`.
    pub record_size: u32,
    pub node_count: u64,
    /// Byte offset of the node array (64 in version 1).
    pub node_offset: u64,
    /// CRC-32 (IEEE) of the node array.
    pub node_crc: u32,
    /// CRC-32 (IEEE) of header bytes 0..60.
    pub header_crc: u32,
}

impl Header {
    /// Total file length this header implies.
    pub fn file_len(&self) -> u64 {
        self.node_offset + self.node_count * u64::from(self.record_size)
    }

    fn for_tree(tree: &Tree, encoding: Encoding) -> Self {
        let channels = tree.channels();
        Header {
            version_major: VERSION_MAJOR,
            version_minor: VERSION_MINOR,
            channels,
            depth: tree.depth(),
            source: *tree.source(),
            encoding,
            width: tree.width(),
            height: tree.height(),
            flags: if tree.has_alpha() { FLAG_ALPHA } else { 0 },
            record_size: record_size(channels) as u32,
            node_count: tree.node_count() as u64,
            node_offset: HEADER_SIZE as u64,
            node_crc: crc32fast::hash(tree.node_bytes()),
            header_crc: 0,
        }
    }

    /// The 64 header bytes, with `header_crc` computed.
    pub fn to_bytes(&self) -> [u8; HEADER_SIZE] {
        let mut b = [0u8; HEADER_SIZE];
        b[0..8].copy_from_slice(&MAGIC);
        b[8..10].copy_from_slice(&self.version_major.to_le_bytes());
        b[10..12].copy_from_slice(&self.version_minor.to_le_bytes());
        b[12..16].copy_from_slice(&(self.node_offset as u32).to_le_bytes());
        b[16] = self.channels;
        b[17] = self.depth;
        b[18] = match self.source {
            Source::Raster => 0,
            Source::Vector => 1,
        };
        b[19] = self.encoding as u8;
        b[20..24].copy_from_slice(&self.width.to_le_bytes());
        b[24..28].copy_from_slice(&self.height.to_le_bytes());
        b[28..32].copy_from_slice(&self.flags.to_le_bytes());
        b[32..36].copy_from_slice(&self.record_size.to_le_bytes());
        // 36..40 reserved, 0
        b[40..48].copy_from_slice(&self.node_count.to_le_bytes());
        b[48..52].copy_from_slice(&self.node_crc.to_le_bytes());
        // 52..60 reserved, 0
        let crc = crc32fast::hash(&b[..60]);
        b[60..64].copy_from_slice(&crc.to_le_bytes());
        b
    }

    /// Decode and check a header against the length of the whole file.
    /// Checks everything that does not need the node array.
    pub fn parse(bytes: &[u8], file_len: u64) -> Result<Self, String> {
        if bytes.len() < HEADER_SIZE {
            return Err(format!(
                "truncated: {} bytes, the header alone is {HEADER_SIZE}",
                bytes.len()
            ));
        }
        let b = &bytes[..HEADER_SIZE];
        if b[0..8] != MAGIC {
            return Err("not a packed tree (bad magic)".into());
        }
        let u16_at = |o: usize| u16::from_le_bytes([b[o], b[o + 1]]);
        let u32_at = |o: usize| u32::from_le_bytes([b[o], b[o + 1], b[o + 2], b[o + 3]]);
        let u64_at = |o: usize| u64::from(u32_at(o)) | (u64::from(u32_at(o + 4)) << 32);
        let version_major = u16_at(8);
        if version_major != VERSION_MAJOR {
            return Err(format!(
                "format version {version_major} (this reader knows {VERSION_MAJOR})"
            ));
        }
        let header_crc = u32_at(60);
        let crc = crc32fast::hash(&b[..60]);
        if crc != header_crc {
            return Err(format!(
                "header checksum mismatch (stored {header_crc:08x}, computed {crc:08x})"
            ));
        }
        let node_offset = u64::from(u32_at(12));
        if node_offset != HEADER_SIZE as u64 {
            return Err(format!(
                "node array at byte {node_offset}, version 1 puts it at {HEADER_SIZE}"
            ));
        }
        let channels = b[16];
        if !(1..=4).contains(&channels) {
            return Err(format!("{channels} channels (1 to 4 allowed)"));
        }
        let source = match b[18] {
            0 => Source::Raster,
            1 => Source::Vector,
            k => return Err(format!("unknown source kind {k}")),
        };
        let encoding =
            Encoding::from_u8(b[19]).ok_or_else(|| format!("unknown colour encoding {}", b[19]))?;
        let (width, height) = (u32_at(20), u32_at(24));
        let max = crate::texture::tree::MAX_GRID_SIDE;
        if width == 0 || height == 0 || width > max || height > max {
            return Err(format!("grid {width} x {height} outside 1..={max}"));
        }
        let depth = b[17];
        if depth != depth_for(width, height) {
            return Err(format!(
                "depth {depth} does not match the {width} x {height} grid ({})",
                depth_for(width, height)
            ));
        }
        if source == Source::Vector && (width != height || !width.is_power_of_two()) {
            return Err(format!(
                "vector tree grid {width} x {height} is not a power-of-two square"
            ));
        }
        let flags = u32_at(28);
        if flags & !FLAG_ALPHA != 0 {
            return Err(format!("unknown flags {flags:#x}"));
        }
        let alpha = channels == 2 || channels == 4;
        if (flags & FLAG_ALPHA != 0) != alpha {
            return Err(format!(
                "alpha flag disagrees with {channels} channels (alpha is channel 2 or 4)"
            ));
        }
        let rs = u32_at(32);
        if rs as usize != record_size(channels) {
            return Err(format!(
                "record size {rs} for {channels} channels (must be {})",
                record_size(channels)
            ));
        }
        if u32_at(36) != 0 || u32_at(52) != 0 || u32_at(56) != 0 {
            return Err("reserved header bytes are not zero".into());
        }
        let node_count = u64_at(40);
        if node_count == 0 || node_count > u64::from(u32::MAX) {
            return Err(format!("node count {node_count} outside 1..=2^32-1"));
        }
        // node_count < 2^32 and rs <= 20: no overflow.
        let want = node_offset + node_count * u64::from(rs);
        if file_len != want {
            return Err(format!(
                "file is {file_len} bytes but the header implies {want} ({node_count} nodes of {rs} bytes{})",
                if file_len < want { ": truncated" } else { "" }
            ));
        }
        Ok(Header {
            version_major,
            version_minor: u16_at(10),
            channels,
            depth,
            source,
            encoding,
            width,
            height,
            flags,
            record_size: rs,
            node_count,
            node_offset,
            node_crc: u32_at(48),
            header_crc,
        })
    }
}

fn decode_err(path: &Path, reason: impl std::fmt::Display) -> Error {
    Error::Decode {
        path: path.to_owned(),
        reason: reason.to_string(),
    }
}

/// Write `tree` in the packed format (`encoding` is recorded in the header).
pub fn write(tree: &Tree, encoding: Encoding, out: &mut impl Write) -> std::io::Result<()> {
    let h = Header::for_tree(tree, encoding);
    out.write_all(&h.to_bytes())?;
    out.write_all(tree.node_bytes())?;
    out.flush()
}

/// Write `tree` to the file `path` (created or replaced).
pub fn save(tree: &Tree, encoding: Encoding, path: &Path) -> Result<()> {
    let io = |source| Error::Io {
        path: path.to_owned(),
        source,
    };
    let f = std::fs::File::create(path).map_err(io)?;
    let mut w = std::io::BufWriter::with_capacity(1 << 20, f);
    write(tree, encoding, &mut w).map_err(io)?;
    w.into_inner()
        .map_err(|e| io(e.into_error()))?
        .sync_all()
        .map_err(io)
}

/// Check the node-array checksum over `nodes`, calling `release(offset, len)`
/// after each chunk (relative to `nodes`).
fn check_crc(
    h: &Header,
    nodes: &[u8],
    release: &mut dyn FnMut(usize, usize),
) -> Result<(), String> {
    const CHUNK: usize = 16 << 20;
    let mut crc = crc32fast::Hasher::new();
    for (i, c) in nodes.chunks(CHUNK).enumerate() {
        crc.update(c);
        release(i * CHUNK, c.len());
    }
    let got = crc.finalize();
    if got != h.node_crc {
        return Err(format!(
            "node array checksum mismatch (stored {:08x}, computed {got:08x})",
            h.node_crc
        ));
    }
    Ok(())
}

/// Decode and validate a packed tree held in memory (the nodes are copied
/// once; nothing larger than `bytes` is allocated). `name` labels errors.
pub fn from_bytes(bytes: &[u8], name: &Path) -> Result<(Tree, Header)> {
    let h = Header::parse(bytes, bytes.len() as u64).map_err(|r| decode_err(name, r))?;
    let nodes = &bytes[HEADER_SIZE..];
    check_crc(&h, nodes, &mut |_, _| {}).map_err(|r| decode_err(name, r))?;
    let tree = Tree::from_storage(
        h.channels,
        h.width,
        h.height,
        Storage::Owned(nodes.to_vec()),
        h.source,
        &mut |_| {},
    )
    .map_err(|e| decode_err(name, e))?;
    Ok((tree, h))
}

/// Open a packed tree file and validate it, reading the nodes in place from
/// a read-only memory map (see the module docs for what resident memory
/// that costs). The file must not be modified or truncated while the tree
/// is alive (as with any memory-mapped file: a truncation would fault).
pub fn open(path: &Path) -> Result<Tree> {
    open_with_header(path).map(|(t, _)| t)
}

/// [`open`], also returning the decoded header.
pub fn open_with_header(path: &Path) -> Result<(Tree, Header)> {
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
    let map = unsafe { memmap2::Mmap::map(&file) }.map_err(io)?;
    let h = Header::parse(&map, map.len() as u64).map_err(|r| decode_err(path, r))?;
    let mapping = Mapped::new(Arc::new(map), HEADER_SIZE);
    let node_len = mapping.bytes().len();
    check_crc(&h, mapping.bytes(), &mut |o, n| mapping.release(o, n))
        .map_err(|r| decode_err(path, r))?;
    let m2 = mapping.clone();
    let tree = Tree::from_storage(
        h.channels,
        h.width,
        h.height,
        Storage::Mapped(mapping.clone()),
        h.source,
        // The depth-first walk moves forward through the array; dropping the
        // whole mapping now and then keeps only its recent pages resident
        // (the few it still needs fault back in).
        &mut |_| m2.release(0, node_len),
    )
    .map_err(|e| decode_err(path, e))?;
    mapping.release(0, node_len);
    mapping.advise_random();
    Ok((tree, h))
}

/// Read a packed file whole into memory (no map) and validate it: for
/// hosts that cannot promise the file stays unchanged while in use.
pub fn read(path: &Path) -> Result<(Tree, Header)> {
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

/// Whether `path` names a packed tree file (extension `.ftree`).
pub fn is_packed_path(path: &Path) -> bool {
    path.extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("ftree"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::texture::raster::{Texels, build_tree};

    fn tree() -> Tree {
        let px: Vec<f32> = (0..35).map(|i| (i % 7) as f32 / 7.0).collect();
        build_tree(&Texels::from_f32(&px, 7, 5, 1, 7).unwrap(), None).unwrap()
    }

    #[test]
    fn header_round_trips_and_detects_each_field() {
        let t = tree();
        let h = Header::for_tree(&t, Encoding::Linear);
        let b = h.to_bytes();
        let mut want = h.clone();
        want.header_crc = u32::from_le_bytes([b[60], b[61], b[62], b[63]]);
        assert_eq!(Header::parse(&b, h.file_len()).unwrap(), want);
        assert!(Header::parse(&b, h.file_len() - 1).is_err());
        for i in 0..HEADER_SIZE {
            let mut c = b;
            c[i] ^= 0x10;
            assert!(Header::parse(&c, h.file_len()).is_err(), "byte {i}");
        }
    }

    #[test]
    fn bytes_round_trip() {
        let t = tree();
        let mut v = Vec::new();
        write(&t, Encoding::Srgb, &mut v).unwrap();
        let (u, h) = from_bytes(&v, Path::new("mem")).unwrap();
        assert_eq!(h.encoding, Encoding::Srgb);
        assert_eq!(u.node_bytes(), t.node_bytes());
        assert!(!u.is_mapped());
    }
}
