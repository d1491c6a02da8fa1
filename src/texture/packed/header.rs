//! The packed file's header and section table (`docs/format.md`): decoded
//! and checked against the file's length before anything else is read.

use crate::texture::tree::{MAX_GRID_SIDE, Source, depth_for, record_size};

use super::v1;

/// The first 8 bytes of every packed tree file. The `\r\n` and `\x1a` catch
/// text-mode transfers that rewrite line ends, like PNG's signature.
pub const MAGIC: [u8; 8] = *b"FTREE\r\n\x1a";
/// Major version written. Readers accept this one, version 2 (the same
/// sections, the tables' checkpoints strip by strip instead of in blocks
/// of strips) and version 1.
pub const VERSION_MAJOR: u16 = 3;
/// The previous major version, still read: its layout is this one's but
/// for the tables' checkpoint order.
pub const VERSION_MAJOR_STRIP_ORDER: u16 = 2;
/// Minor version written; readers of the same major version ignore it.
pub const VERSION_MINOR: u16 = 0;
/// Bytes of the header.
pub const HEADER_SIZE: usize = 64;
/// Bytes of one section-table entry.
pub const SECTION_ENTRY: usize = 32;
/// Sections start at multiples of this (so mapped arrays are aligned and
/// pages of one section are not shared with the next).
pub const ALIGN: u64 = 64;
/// At most this many sections (versions 2 and 3 write at most four).
pub const MAX_SECTIONS: u32 = 16;

/// Flag bit 0: the last channel is premultiplied alpha (set exactly when
/// `channels` is 2 or 4).
pub const FLAG_ALPHA: u32 = 1;
/// Flag bit 1: the tree has the dense layout (sections means and leaves),
/// else the record layout (section records).
pub const FLAG_DENSE: u32 = 2;
/// Flag bit 2: the file carries prefix tables (section tables; with the
/// record layout also section table means).
pub const FLAG_TABLES: u32 = 4;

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
    pub(crate) fn from_u8(v: u8) -> Option<Self> {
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

/// What a section holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SectionKind {
    /// The record layout's node array ([`record_size`] bytes a node).
    Records = 1,
    /// The dense layout's means: `channels` f32 per flat square.
    Means = 2,
    /// The dense layout's leaf bits.
    Leaves = 3,
    /// Prefix tables: checkpoints and totals per level and family.
    Tables = 4,
    /// With the record layout: the tabled levels' means in dense order.
    TableMeans = 5,
}

impl SectionKind {
    fn from_u32(v: u32) -> Option<Self> {
        Some(match v {
            1 => SectionKind::Records,
            2 => SectionKind::Means,
            3 => SectionKind::Leaves,
            4 => SectionKind::Tables,
            5 => SectionKind::TableMeans,
            _ => return None,
        })
    }

    /// Lower-case name as `fragtex inspect` prints it.
    pub fn name(self) -> &'static str {
        match self {
            SectionKind::Records => "records",
            SectionKind::Means => "means",
            SectionKind::Leaves => "leaves",
            SectionKind::Tables => "tables",
            SectionKind::TableMeans => "table means",
        }
    }
}

/// One entry of the section table.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Section {
    pub kind: SectionKind,
    /// Byte offset in the file (a multiple of [`ALIGN`]).
    pub offset: u64,
    pub len: u64,
    /// CRC-32 (IEEE) of the section's bytes.
    pub crc: u32,
}

/// A decoded, checked header: version 3 or 2, or version 1 (which holds one
/// records section right after the header).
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
    /// The sections, in file order.
    pub sections: Vec<Section>,
    /// Total file length.
    pub file_len: u64,
    /// CRC-32 (IEEE) of header bytes 0..60.
    pub header_crc: u32,
}

impl Header {
    /// Whether the tree has the dense layout.
    pub fn is_dense(&self) -> bool {
        self.flags & FLAG_DENSE != 0
    }

    /// Whether the file carries prefix tables.
    pub fn has_tables(&self) -> bool {
        self.flags & FLAG_TABLES != 0
    }

    /// The section of `kind`, if present.
    pub fn section(&self, kind: SectionKind) -> Option<&Section> {
        self.sections.iter().find(|s| s.kind == kind)
    }

    /// Nodes in the records section (the record layout), else 0.
    pub fn record_count(&self) -> u64 {
        self.section(SectionKind::Records)
            .map_or(0, |s| s.len / record_size(self.channels) as u64)
    }

    /// The header and section table bytes (version 3), checksums computed.
    pub(crate) fn to_bytes(&self) -> Vec<u8> {
        let mut b = vec![0u8; HEADER_SIZE + self.sections.len() * SECTION_ENTRY];
        for (i, s) in self.sections.iter().enumerate() {
            let e = &mut b[HEADER_SIZE + i * SECTION_ENTRY..HEADER_SIZE + (i + 1) * SECTION_ENTRY];
            e[0..4].copy_from_slice(&(s.kind as u32).to_le_bytes());
            e[8..16].copy_from_slice(&s.offset.to_le_bytes());
            e[16..24].copy_from_slice(&s.len.to_le_bytes());
            e[24..28].copy_from_slice(&s.crc.to_le_bytes());
        }
        let table_crc = crc32fast::hash(&b[HEADER_SIZE..]);
        b[0..8].copy_from_slice(&MAGIC);
        b[8..10].copy_from_slice(&self.version_major.to_le_bytes());
        b[10..12].copy_from_slice(&self.version_minor.to_le_bytes());
        b[12..16].copy_from_slice(&(HEADER_SIZE as u32).to_le_bytes());
        b[16] = self.channels;
        b[17] = self.depth;
        b[18] = source_byte(self.source);
        b[19] = self.encoding as u8;
        b[20..24].copy_from_slice(&self.width.to_le_bytes());
        b[24..28].copy_from_slice(&self.height.to_le_bytes());
        b[28..32].copy_from_slice(&self.flags.to_le_bytes());
        b[32..36].copy_from_slice(&(self.sections.len() as u32).to_le_bytes());
        b[40..48].copy_from_slice(&self.file_len.to_le_bytes());
        b[48..52].copy_from_slice(&table_crc.to_le_bytes());
        let crc = crc32fast::hash(&b[..60]);
        b[60..64].copy_from_slice(&crc.to_le_bytes());
        b
    }

    /// Decode and check a header (and section table) against the length of
    /// the whole file: `bytes` holds at least the file's first bytes.
    /// Checks everything that does not need the sections' content: every
    /// section lies inside the file, in order, aligned, without overlap,
    /// with the length its kind must have for this grid.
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
        let version_major = u16_at(b, 8);
        if version_major == 1 {
            return v1::parse(bytes, file_len);
        }
        if version_major != VERSION_MAJOR && version_major != VERSION_MAJOR_STRIP_ORDER {
            return Err(format!(
                "format version {version_major} (this reader knows 1, \
                 {VERSION_MAJOR_STRIP_ORDER} and {VERSION_MAJOR})"
            ));
        }
        let header_crc = u32_at(b, 60);
        let crc = crc32fast::hash(&b[..60]);
        if crc != header_crc {
            return Err(format!(
                "header checksum mismatch (stored {header_crc:08x}, computed {crc:08x})"
            ));
        }
        if u32_at(b, 12) != HEADER_SIZE as u32 {
            return Err(format!(
                "section table at byte {}, version {version_major} puts it at {HEADER_SIZE}",
                u32_at(b, 12)
            ));
        }
        let (channels, depth, source, encoding, width, height) = grid_fields(b)?;
        let flags = u32_at(b, 28);
        if flags & !(FLAG_ALPHA | FLAG_DENSE | FLAG_TABLES) != 0 {
            return Err(format!("unknown flags {flags:#x}"));
        }
        check_alpha(flags, channels)?;
        if flags & FLAG_DENSE != 0 && source == Source::Vector {
            return Err("a vector tree in the dense layout".into());
        }
        if u32_at(b, 36) != 0 || u32_at(b, 52) != 0 || u32_at(b, 56) != 0 {
            return Err("reserved header bytes are not zero".into());
        }
        let stored_len = u64_at(b, 40);
        if stored_len != file_len {
            return Err(format!(
                "file is {file_len} bytes but the header says {stored_len}{}",
                if file_len < stored_len {
                    ": truncated"
                } else {
                    ""
                }
            ));
        }
        let count = u32_at(b, 32);
        if count == 0 || count > MAX_SECTIONS {
            return Err(format!("{count} sections (1 to {MAX_SECTIONS} allowed)"));
        }
        let table_end = HEADER_SIZE + count as usize * SECTION_ENTRY;
        if bytes.len() < table_end {
            return Err(format!(
                "truncated: {} bytes, the section table ends at {table_end}",
                bytes.len()
            ));
        }
        let table = &bytes[HEADER_SIZE..table_end];
        let table_crc = u32_at(b, 48);
        if crc32fast::hash(table) != table_crc {
            return Err("section table checksum mismatch".into());
        }
        let mut h = Header {
            version_major,
            version_minor: u16_at(b, 10),
            channels,
            depth,
            source,
            encoding,
            width,
            height,
            flags,
            sections: Vec::with_capacity(count as usize),
            file_len,
            header_crc,
        };
        let mut end = table_end as u64;
        for e in table.chunks_exact(SECTION_ENTRY) {
            let kind = SectionKind::from_u32(u32_at(e, 0))
                .ok_or_else(|| format!("unknown section kind {}", u32_at(e, 0)))?;
            if u32_at(e, 4) != 0 || u32_at(e, 28) != 0 {
                return Err(format!(
                    "reserved bytes of the {} section are not zero",
                    kind.name()
                ));
            }
            let (offset, len) = (u64_at(e, 8), u64_at(e, 16));
            if h.section(kind).is_some() {
                return Err(format!("two {} sections", kind.name()));
            }
            if !offset.is_multiple_of(ALIGN) || offset < end {
                return Err(format!(
                    "{} section at byte {offset}: sections follow each other in order, \
                     {ALIGN}-byte aligned",
                    kind.name()
                ));
            }
            end = offset
                .checked_add(len)
                .filter(|&e| e <= file_len)
                .ok_or_else(|| {
                    format!(
                        "{} section of {len} bytes at {offset} ends past the file ({file_len} bytes): truncated",
                        kind.name()
                    )
                })?;
            h.sections.push(Section {
                kind,
                offset,
                len,
                crc: u32_at(e, 24),
            });
        }
        if end != file_len {
            return Err(format!("{} bytes after the last section", file_len - end));
        }
        h.check_sections()?;
        Ok(h)
    }

    /// The sections present are exactly those the flags call for, each of
    /// the length this grid needs (so nothing read later can run past one).
    fn check_sections(&self) -> Result<(), String> {
        use SectionKind as K;
        let dense = self.is_dense();
        let tables = self.has_tables();
        let want: &[K] = match (dense, tables) {
            (false, false) => &[K::Records],
            (false, true) => &[K::Records, K::Tables, K::TableMeans],
            (true, false) => &[K::Means, K::Leaves],
            (true, true) => &[K::Means, K::Leaves, K::Tables],
        };
        let have: Vec<K> = self.sections.iter().map(|s| s.kind).collect();
        if have != want {
            return Err(format!(
                "sections {:?} where the flags call for {:?}",
                have.iter().map(|k| k.name()).collect::<Vec<_>>(),
                want.iter().map(|k| k.name()).collect::<Vec<_>>()
            ));
        }
        for s in &self.sections {
            match s.kind {
                K::Records => {
                    let rs = record_size(self.channels) as u64;
                    let n = s.len / rs;
                    if !s.len.is_multiple_of(rs) || n == 0 || n > u64::from(u32::MAX) {
                        return Err(format!(
                            "records section of {} bytes: 1 to 2^32-1 records of {rs} bytes",
                            s.len
                        ));
                    }
                }
                K::Means | K::Leaves => {
                    let (m, l) = crate::texture::dense::Dense::lengths_for(
                        self.width,
                        self.height,
                        self.channels,
                    )?;
                    let want = if s.kind == K::Means { m } else { l };
                    if s.len != want as u64 {
                        return Err(format!(
                            "{} section of {} bytes, the {} x {} grid needs {want}",
                            s.kind.name(),
                            s.len,
                            self.width,
                            self.height
                        ));
                    }
                }
                // their lengths follow from the levels tabled, which the
                // tables section's first word says: checked when decoded
                K::Tables | K::TableMeans => {}
            }
        }
        Ok(())
    }
}

pub(crate) fn source_byte(s: Source) -> u8 {
    match s {
        Source::Raster => 0,
        Source::Vector => 1,
    }
}

pub(crate) fn u16_at(b: &[u8], o: usize) -> u16 {
    u16::from_le_bytes([b[o], b[o + 1]])
}

pub(crate) fn u32_at(b: &[u8], o: usize) -> u32 {
    u32::from_le_bytes([b[o], b[o + 1], b[o + 2], b[o + 3]])
}

pub(crate) fn u64_at(b: &[u8], o: usize) -> u64 {
    u64::from(u32_at(b, o)) | (u64::from(u32_at(b, o + 4)) << 32)
}

/// Bytes 16..28, shared by both versions: channels, depth, source kind,
/// colour encoding, width, height, each checked.
pub(crate) fn grid_fields(b: &[u8]) -> Result<(u8, u8, Source, Encoding, u32, u32), String> {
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
    let (width, height) = (u32_at(b, 20), u32_at(b, 24));
    if width == 0 || height == 0 || width > MAX_GRID_SIDE || height > MAX_GRID_SIDE {
        return Err(format!(
            "grid {width} x {height} outside 1..={MAX_GRID_SIDE}"
        ));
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
    Ok((channels, depth, source, encoding, width, height))
}

/// The alpha flag is set exactly when the last channel is alpha.
pub(crate) fn check_alpha(flags: u32, channels: u8) -> Result<(), String> {
    let alpha = channels == 2 || channels == 4;
    if (flags & FLAG_ALPHA != 0) != alpha {
        return Err(format!(
            "alpha flag disagrees with {channels} channels (alpha is channel 2 or 4)"
        ));
    }
    Ok(())
}
