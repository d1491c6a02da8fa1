//! Version 1 of the packed format: a 64-byte header and the record
//! layout's node array right after it, nothing else (`docs/format.md`,
//! "Version 1"). Files of this version still open (as record-layout trees
//! without tables); [`write`] makes them for tools and tests that need one.

use std::io::Write;

use crate::texture::tree::{Tree, record_size};

use super::header::{
    Encoding, FLAG_ALPHA, HEADER_SIZE, Header, MAGIC, Section, SectionKind, check_alpha,
    grid_fields, source_byte, u16_at, u32_at, u64_at,
};

/// Decode and check a version-1 header against the file's length.
pub(crate) fn parse(bytes: &[u8], file_len: u64) -> Result<Header, String> {
    let b = &bytes[..HEADER_SIZE];
    let header_crc = u32_at(b, 60);
    let crc = crc32fast::hash(&b[..60]);
    if crc != header_crc {
        return Err(format!(
            "header checksum mismatch (stored {header_crc:08x}, computed {crc:08x})"
        ));
    }
    let node_offset = u64::from(u32_at(b, 12));
    if node_offset != HEADER_SIZE as u64 {
        return Err(format!(
            "node array at byte {node_offset}, version 1 puts it at {HEADER_SIZE}"
        ));
    }
    let (channels, depth, source, encoding, width, height) = grid_fields(b)?;
    let flags = u32_at(b, 28);
    if flags & !FLAG_ALPHA != 0 {
        return Err(format!("unknown flags {flags:#x}"));
    }
    check_alpha(flags, channels)?;
    let rs = u32_at(b, 32);
    if rs as usize != record_size(channels) {
        return Err(format!(
            "record size {rs} for {channels} channels (must be {})",
            record_size(channels)
        ));
    }
    if u32_at(b, 36) != 0 || u32_at(b, 52) != 0 || u32_at(b, 56) != 0 {
        return Err("reserved header bytes are not zero".into());
    }
    let node_count = u64_at(b, 40);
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
        version_major: 1,
        version_minor: u16_at(b, 10),
        channels,
        depth,
        source,
        encoding,
        width,
        height,
        flags,
        sections: vec![Section {
            kind: SectionKind::Records,
            offset: node_offset,
            len: node_count * u64::from(rs),
            crc: u32_at(b, 48),
        }],
        file_len,
        header_crc,
    })
}

/// Write `tree` (its records: a dense tree is converted) in version 1.
pub fn write(tree: &Tree, encoding: Encoding, out: &mut impl Write) -> std::io::Result<()> {
    let converted;
    let tree = match tree.records() {
        Some(_) => tree,
        None => {
            converted = tree.to_records().map_err(std::io::Error::other)?;
            &converted
        }
    };
    let nodes = tree.records().unwrap_or_default();
    let channels = tree.channels();
    let mut b = [0u8; HEADER_SIZE];
    b[0..8].copy_from_slice(&MAGIC);
    b[8..10].copy_from_slice(&1u16.to_le_bytes());
    b[12..16].copy_from_slice(&(HEADER_SIZE as u32).to_le_bytes());
    b[16] = channels;
    b[17] = tree.depth();
    b[18] = source_byte(*tree.source());
    b[19] = encoding as u8;
    b[20..24].copy_from_slice(&tree.width().to_le_bytes());
    b[24..28].copy_from_slice(&tree.height().to_le_bytes());
    let flags = if tree.has_alpha() { FLAG_ALPHA } else { 0 };
    b[28..32].copy_from_slice(&flags.to_le_bytes());
    b[32..36].copy_from_slice(&(record_size(channels) as u32).to_le_bytes());
    b[40..48].copy_from_slice(&(tree.node_count() as u64).to_le_bytes());
    b[48..52].copy_from_slice(&crc32fast::hash(nodes).to_le_bytes());
    let crc = crc32fast::hash(&b[..60]);
    b[60..64].copy_from_slice(&crc.to_le_bytes());
    out.write_all(&b)?;
    out.write_all(nodes)?;
    out.flush()
}
