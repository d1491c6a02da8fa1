//! Where a tree's node records live: bytes owned in memory, or a range of a
//! read-only memory map. Both hold the same little-endian record layout
//! ([`crate::texture::tree::record_size`]), so lookups read either in place
//! through one code path. What the bytes mean is the tree's business, how
//! a file is laid out the packed format's ([`crate::texture::packed`]);
//! this module only keeps the bytes alive and tells the kernel which pages
//! are no longer needed.

use std::sync::Arc;

/// The bytes of a tree's records.
#[derive(Clone)]
pub(crate) enum Storage {
    /// Records in memory (built here, or read from bytes).
    Owned(Vec<u8>),
    /// Records read in place from a memory-mapped file.
    Mapped(Mapped),
}

impl Storage {
    #[inline]
    pub(crate) fn bytes(&self) -> &[u8] {
        match self {
            Storage::Owned(v) => v,
            Storage::Mapped(m) => m.bytes(),
        }
    }
}

impl std::fmt::Debug for Storage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Storage::Owned(v) => write!(f, "Owned({} bytes)", v.len()),
            Storage::Mapped(m) => write!(f, "Mapped({} bytes)", m.bytes().len()),
        }
    }
}

/// A byte range `offset..` of a read-only memory map, shared by the clones
/// of a tree (the map lives as long as its last user).
#[derive(Clone)]
pub(crate) struct Mapped {
    map: Arc<memmap2::Mmap>,
    offset: usize,
}

impl Mapped {
    /// The bytes from `offset` to the end of `map` (`offset <= map.len()`,
    /// or the range is empty).
    pub(crate) fn new(map: Arc<memmap2::Mmap>, offset: usize) -> Mapped {
        let offset = offset.min(map.len());
        Mapped { map, offset }
    }

    /// The range, in place.
    #[inline]
    pub(crate) fn bytes(&self) -> &[u8] {
        &self.map[self.offset..]
    }

    /// Drop `len` bytes from `offset` (relative to the range) out of this
    /// process's resident set; the next access faults them back in.
    pub(crate) fn release(&self, offset: usize, len: usize) {
        #[cfg(unix)]
        {
            let start = self.offset.saturating_add(offset).min(self.map.len());
            let len = len.min(self.map.len() - start);
            // SAFETY: MADV_DONTNEED on a read-only, file-backed (not private
            // writable) mapping only unmaps the pages from this process: the
            // next access faults them in again from the page cache with the
            // same contents, so no reference into the map observes a change.
            // The range was clamped into the map above. A failure only costs
            // memory, so it is ignored.
            let _ = unsafe {
                self.map
                    .unchecked_advise_range(memmap2::UncheckedAdvice::DontNeed, start, len)
            };
        }
        #[cfg(not(unix))]
        let _ = (offset, len);
    }

    /// Tell the kernel accesses jump around: no read-ahead beyond the page
    /// a lookup needs.
    pub(crate) fn advise_random(&self) {
        #[cfg(unix)]
        {
            let _ = self.map.advise(memmap2::Advice::Random);
        }
    }
}
