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

    /// Drop this storage's pages from the resident set, if it is mapped
    /// (the next access faults them back in); owned bytes stay.
    pub(crate) fn release(&self) {
        self.release_range(0, usize::MAX);
    }

    /// [`Storage::release`] for `len` bytes from `offset`.
    pub(crate) fn release_range(&self, offset: usize, len: usize) {
        if let Storage::Mapped(m) = self {
            m.release(offset, len);
        }
    }

    /// The `len` bytes from `offset` as a storage of their own: a range of
    /// the same map, or a copy of owned bytes. Clamped into the bytes.
    pub(crate) fn slice(&self, offset: usize, len: usize) -> Storage {
        match self {
            Storage::Mapped(m) => Storage::Mapped(m.sub(offset, len)),
            Storage::Owned(v) => {
                let a = offset.min(v.len());
                let b = a.saturating_add(len).min(v.len());
                Storage::Owned(v[a..b].to_vec())
            }
        }
    }
}

/// The `i`-th little-endian f64 of `bytes`.
#[inline]
pub(crate) fn f64_at(bytes: &[u8], i: usize) -> f64 {
    let w = &bytes[8 * i..8 * i + 8];
    f64::from_le_bytes([w[0], w[1], w[2], w[3], w[4], w[5], w[6], w[7]])
}

/// `values` as little-endian bytes.
pub(crate) fn f64_bytes(values: &[f64]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

impl std::fmt::Debug for Storage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Storage::Owned(v) => write!(f, "Owned({} bytes)", v.len()),
            Storage::Mapped(m) => write!(f, "Mapped({} bytes)", m.bytes().len()),
        }
    }
}

/// A byte range of a read-only memory map, shared by the clones of a tree
/// (the map lives as long as its last user).
#[derive(Clone)]
pub(crate) struct Mapped {
    map: Arc<memmap2::Mmap>,
    offset: usize,
    len: usize,
}

impl Mapped {
    /// The bytes from `offset` to the end of `map` (clamped into the map).
    pub(crate) fn new(map: Arc<memmap2::Mmap>, offset: usize) -> Mapped {
        let len = map.len().saturating_sub(offset);
        Mapped::range(map, offset, len)
    }

    /// The `len` bytes from `offset` of `map` (clamped into the map).
    pub(crate) fn range(map: Arc<memmap2::Mmap>, offset: usize, len: usize) -> Mapped {
        let offset = offset.min(map.len());
        let len = len.min(map.len() - offset);
        Mapped { map, offset, len }
    }

    /// The range, in place.
    #[inline]
    pub(crate) fn bytes(&self) -> &[u8] {
        &self.map[self.offset..self.offset + self.len]
    }

    /// The `len` bytes from `offset` of this range (clamped into it).
    pub(crate) fn sub(&self, offset: usize, len: usize) -> Mapped {
        let offset = offset.min(self.len);
        Mapped {
            map: self.map.clone(),
            offset: self.offset + offset,
            len: len.min(self.len - offset),
        }
    }

    /// Drop `len` bytes from `offset` (relative to the range) out of this
    /// process's resident set; the next access faults them back in.
    pub(crate) fn release(&self, offset: usize, len: usize) {
        #[cfg(unix)]
        {
            let start = self.offset.saturating_add(offset.min(self.len));
            let len = len.min(self.offset + self.len - start);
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

    /// Tell the kernel the map is about to be read in order (validation):
    /// read ahead generously. Under [`Mapped::advise_random`] a cold file
    /// (not in the page cache) is read a 4 KiB page per fault: opening a
    /// 2.9 GB file took 723,266 major faults and 71 s against 18 s warm.
    pub(crate) fn advise_sequential(&self) {
        #[cfg(unix)]
        {
            let _ = self.map.advise(memmap2::Advice::Sequential);
        }
    }
}
