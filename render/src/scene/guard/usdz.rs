//! Packages (`.usdz`): a zip archive whose entries are all **stored**
//! (uncompressed), as the USDZ specification requires and Pixar's reader
//! assumes. openusd 0.6 inflates deflated entries with no bound on the
//! output (a 103 KB package expanded to 105 MB; the same ratio at 10 MB is
//! 20 GB), so a deflated entry is refused here, and with stored entries
//! nothing read from a package is larger than the package.

use std::io::{Cursor, Read};

use zip::{CompressionMethod, ZipArchive};

type R<T> = Result<T, String>;

/// A package's archive, reading from its bytes in memory.
pub type Package<'a> = ZipArchive<Cursor<&'a [u8]>>;

/// The package's entries, checked: every entry stored, its data inside the
/// file. Returns the archive and its entry names, in archive order.
pub fn open(bytes: &[u8]) -> R<(Package<'_>, Vec<String>)> {
    let mut z =
        ZipArchive::new(Cursor::new(bytes)).map_err(|e| format!("not a zip archive: {e}"))?;
    let len = bytes.len() as u64;
    let mut names = Vec::new();
    for i in 0..z.len() {
        let f = z
            .by_index_raw(i)
            .map_err(|e| format!("zip entry {i}: {e}"))?;
        let name = f.name().to_string();
        if f.compression() != CompressionMethod::Stored {
            return Err(format!(
                "entry {name:?} is compressed ({}); USDZ entries must be stored uncompressed",
                f.compression()
            ));
        }
        let start = f.data_start().unwrap_or(u64::MAX);
        if f.size() != f.compressed_size() || start > len || f.size() > len - start {
            return Err(format!(
                "entry {name:?}: {} bytes at offset {start} do not fit the {len}-byte package",
                f.size()
            ));
        }
        names.push(name);
    }
    Ok((z, names))
}

/// The bytes of entry `name` of a package that passed [`open`].
pub fn entry(z: &mut Package<'_>, name: &str) -> R<Vec<u8>> {
    let mut f = z
        .by_name(name)
        .map_err(|e| format!("entry {name:?}: {e}"))?;
    let mut out = Vec::new();
    out.try_reserve_exact(f.size() as usize)
        .map_err(|_| format!("entry {name:?}: cannot allocate {} bytes", f.size()))?;
    f.read_to_end(&mut out)
        .map_err(|e| format!("entry {name:?}: {e}"))?;
    Ok(out)
}
