//! Checks a `.usdc` crate file's bytes against everything openusd 0.6.0's
//! reader (`usdc/reader.rs`, `usdc/coding.rs`) trusts, before openusd sees
//! them.
//!
//! The checks follow the reader's own order. Every count read from the file
//! is compared with the bytes that could hold it **before** anything of that
//! size is allocated, here or in openusd:
//! - bootstrap, table of contents, and every section inside the file;
//! - every LZ4 block: its compressed size inside its section, one chunk
//!   (openusd `todo!()`s on chunked blocks), and the size openusd allocates
//!   for its output at most what LZ4 can produce from it ([`lz4_max_out`]);
//!   the block is decompressed and integer-coded arrays are decoded, so a
//!   block that lies about its contents is caught here;
//! - table indices (tokens, strings, fields, fieldsets, paths) in range;
//! - the PATHS tree: every entry visited exactly once (a jump DAG would
//!   make openusd revisit subtrees exponentially often), namespace depth at
//!   most [`super::Limits::max_depth`], and every element a valid prim name,
//!   property name or variant selection (a name like `M}` makes a path its
//!   own parent, and openusd's composition then walks `parent()` forever);
//! - every field's value, decoded the way `CrateFile::value` would: array
//!   counts against the bytes left, lookup tables and their indices, list
//!   ops, references and dictionaries (whose recursive offsets must jump
//!   forward: a backward one makes openusd re-read one entry up to 2^64
//!   times), nesting at most [`MAX_VALUE_DEPTH`], no value containing
//!   itself, and no value expanding (through shared payloads) beyond
//!   [`max_expansion`].
//!
//! What this guarantees, for openusd `=0.6.0` only (re-derive it on an
//! upgrade): no single allocation openusd makes while opening the layer or
//! decoding a field is larger than about 8.2 K times the LZ4 block it comes
//! from (integer-coded arrays: 2 code bits per element, 8-byte output) or
//! than the bytes left in the file (raw arrays); no loop runs longer than
//! the file's bytes allow; value recursion is bounded. It does not bound
//! composition (see [`super::composition`]) nor the sum over all queries.
//!
//! Unknown value types are accepted: openusd returns an error for them
//! without allocating.

use std::collections::HashMap;

/// LZ4 block format: one input byte yields at most 255 output bytes (a
/// match-length extension byte); the block's fixed parts add a little.
pub fn lz4_max_out(n: u64) -> u64 {
    n.saturating_mul(255).saturating_add(64)
}

/// Deepest nesting of values (dictionaries in dictionaries, time samples of
/// dictionaries...). openusd recurses once per level.
pub const MAX_VALUE_DEPTH: u32 = 32;

/// The most one field's value may decode to, counting every shared payload
/// each time it is reached (openusd decodes it each time): 8 K times the
/// file (what integer coding allows one block) plus 256 MiB.
pub fn max_expansion(file_len: u64) -> u64 {
    file_len.saturating_mul(8 * 1024).saturating_add(256 << 20)
}

/// What a file that passed holds.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Report {
    /// Crate version `(major, minor, patch)`.
    pub version: (u8, u8, u8),
    pub tokens: usize,
    pub fields: usize,
    pub paths: usize,
    pub specs: usize,
    /// LZ4 blocks decompressed.
    pub blocks: usize,
    /// Largest single allocation openusd makes for this file (bytes).
    pub max_alloc: u64,
}

type R<T> = Result<T, String>;

const INT: u8 = b'i';
const FLOAT: u8 = b'f';
const OTHER: u8 = b'o';

/// Reads one list of a list op at a position and value depth: the
/// position after it and the bytes it decodes to.
type ReadItems<'a> = dyn Fn(&mut Crate<'a>, u64, u32) -> R<(u64, u64)>;

struct Crate<'a> {
    d: &'a [u8],
    max_depth: usize,
    minor: u8,
    sections: Vec<(String, u64, u64)>,
    tokens: Vec<String>,
    strings: usize,
    paths: usize,
    rep: Report,
    /// Payload offsets on the current value-recursion stack.
    stack: Vec<u64>,
    /// Expanded size of each value rep already checked.
    seen: HashMap<u64, u64>,
}

/// Check a usdc file's bytes; `max_depth` bounds the namespace depth.
pub fn check(d: &[u8], max_depth: usize) -> R<Report> {
    let mut c = Crate {
        d,
        max_depth,
        minor: 0,
        sections: Vec::new(),
        tokens: Vec::new(),
        strings: 0,
        paths: 0,
        rep: Report::default(),
        stack: Vec::new(),
        seen: HashMap::new(),
    };
    c.structure()?;
    Ok(c.rep)
}

/// A zeroed buffer of `n` bytes, or an error if it cannot be had (instead
/// of aborting the process).
fn buffer(n: u64, what: &str) -> R<Vec<u8>> {
    let n = usize::try_from(n).map_err(|_| format!("{what}: {n} bytes do not fit in memory"))?;
    let mut v = Vec::new();
    v.try_reserve_exact(n)
        .map_err(|_| format!("{what}: cannot allocate {n} bytes"))?;
    v.resize(n, 0);
    Ok(v)
}

fn mul(a: u64, b: u64, what: &str) -> R<u64> {
    a.checked_mul(b)
        .ok_or_else(|| format!("{what}: {a} x {b} bytes overflows"))
}

impl<'a> Crate<'a> {
    fn len(&self) -> u64 {
        self.d.len() as u64
    }

    fn need(&self, pos: u64, n: u64, what: &str) -> R<()> {
        if pos > self.len() || n > self.len() - pos {
            return Err(format!(
                "{what}: {n} bytes at offset {pos} run past the end of the file ({} bytes)",
                self.len()
            ));
        }
        Ok(())
    }

    fn bytes<const N: usize>(&self, pos: u64, what: &str) -> R<[u8; N]> {
        self.need(pos, N as u64, what)?;
        let p = pos as usize;
        let mut b = [0u8; N];
        b.copy_from_slice(&self.d[p..p + N]);
        Ok(b)
    }

    fn u64(&self, pos: u64, what: &str) -> R<u64> {
        Ok(u64::from_le_bytes(self.bytes(pos, what)?))
    }

    fn u32(&self, pos: u64, what: &str) -> R<u32> {
        Ok(u32::from_le_bytes(self.bytes(pos, what)?))
    }

    fn u8(&self, pos: u64, what: &str) -> R<u8> {
        Ok(self.bytes::<1>(pos, what)?[0])
    }

    fn alloc(&mut self, bytes: u64) {
        self.rep.max_alloc = self.rep.max_alloc.max(bytes);
    }

    fn at_least(&self, minor: u8) -> bool {
        self.minor >= minor
    }

    /// `count` records of `size` bytes at `pos` (openusd `read_vec`
    /// allocates `count * size` before reading). Returns the end.
    fn raw(&mut self, pos: u64, count: u64, size: u64, what: &str) -> R<u64> {
        let n = mul(count, size, what)?;
        self.need(pos, n, what)?;
        self.alloc(n);
        Ok(pos + n)
    }

    /// openusd `read_compressed(estimated)`: u64 compressed size, one chunk
    /// byte (0: a single LZ4 block), the block; `out_bytes` is the output
    /// buffer openusd allocates. With `exact` the block must fill it.
    /// Returns the decompressed bytes and the position after the block.
    fn block(
        &mut self,
        pos: u64,
        end: u64,
        out_bytes: u64,
        exact: bool,
        what: &str,
    ) -> R<(Vec<u8>, u64)> {
        let n = self.u64(pos, what)?;
        let start = pos + 8;
        if n == 0 || n > end.saturating_sub(start) {
            return Err(format!(
                "{what}: compressed size {n} at offset {pos} does not fit its section (ends at {end})"
            ));
        }
        let max = lz4_max_out(n - 1);
        if out_bytes > max {
            return Err(format!(
                "{what}: claims {out_bytes} decompressed bytes from a {n}-byte block (LZ4 gives at most {max})"
            ));
        }
        let chunks = self.d[start as usize];
        if chunks != 0 {
            return Err(format!(
                "{what}: chunked LZ4 ({chunks} chunks) is not supported by openusd 0.6"
            ));
        }
        self.alloc(n);
        self.alloc(out_bytes);
        self.rep.blocks += 1;
        let mut out = buffer(out_bytes, what)?;
        let src = &self.d[start as usize + 1..(start + n) as usize];
        let got = lz4_flex::block::decompress_into(src, &mut out)
            .map_err(|e| format!("{what}: corrupt LZ4 block: {e}"))?;
        if exact && got as u64 != out_bytes {
            return Err(format!(
                "{what}: block holds {got} bytes, {out_bytes} claimed"
            ));
        }
        out.truncate(got);
        Ok((out, start + n))
    }

    /// openusd `read_encoded_ints(count)` (`coding::decode_ints`): allocates
    /// `encoded_buffer_size::<u32>(count)` bytes, then `count` integers.
    /// Returns the decoded integers (sign-extended) and the end.
    fn ints(
        &mut self,
        pos: u64,
        end: u64,
        count: u64,
        wide: bool,
        what: &str,
    ) -> R<(Vec<i64>, u64)> {
        if count == 0 {
            // openusd still reads a block, into a buffer of size 0
            let (_, next) = self.block(pos, end, 0, false, what)?;
            return Ok((Vec::new(), next));
        }
        let sz: u64 = if wide { 8 } else { 4 };
        // the common value and 2 code bits per integer must fit the output
        let codes = count.div_ceil(4);
        let n = self.u64(pos, what)?;
        let max = lz4_max_out(n.saturating_sub(1));
        if codes.saturating_add(sz) > max {
            return Err(format!(
                "{what}: {count} integers need {codes} code bytes, a {n}-byte block holds at most {max}"
            ));
        }
        // openusd's estimate: 4 + codes + 4 * count (no overflow: count <= 4 * max)
        let estimate = 4 + codes + 4 * count;
        let (buf, next) = self.block(pos, end, estimate.min(max), false, what)?;
        self.alloc(estimate);
        self.alloc(count * sz);
        if (buf.len() as u64) < sz + codes {
            return Err(format!(
                "{what}: {count} integers, but the block holds only {} bytes",
                buf.len()
            ));
        }
        let common = if wide {
            i64::from_le_bytes(buf[0..8].try_into().unwrap_or_default())
        } else {
            i64::from(i32::from_le_bytes(buf[0..4].try_into().unwrap_or_default()))
        };
        let mut out = Vec::new();
        out.try_reserve_exact(count as usize)
            .map_err(|_| format!("{what}: cannot allocate {count} integers"))?;
        let code_at = sz as usize;
        let mut p = (sz + codes) as usize;
        let mut prev = 0i64;
        for k in 0..count as usize {
            let code = (buf[code_at + k / 4] >> (2 * (k % 4))) & 3;
            let w = match (code, wide) {
                (0, _) => 0,
                (1, false) => 1,
                (1, true) | (2, false) => 2,
                (2, true) | (3, false) => 4,
                _ => 8,
            };
            let Some(b) = buf.get(p..p + w) else {
                return Err(format!(
                    "{what}: integer {k} of {count} runs past its block"
                ));
            };
            let delta = match w {
                0 => common,
                1 => i64::from(b[0] as i8),
                2 => i64::from(i16::from_le_bytes([b[0], b[1]])),
                4 => i64::from(i32::from_le_bytes([b[0], b[1], b[2], b[3]])),
                _ => i64::from_le_bytes(b.try_into().unwrap_or_default()),
            };
            p += w;
            prev = prev.wrapping_add(delta);
            out.push(if wide { prev } else { i64::from(prev as i32) });
        }
        Ok((out, next))
    }

    fn section(&self, name: &str) -> Option<(u64, u64)> {
        self.sections
            .iter()
            .find(|s| s.0 == name)
            .map(|s| (s.1, s.1 + s.2))
    }

    fn structure(&mut self) -> R<()> {
        let d = self.d;
        if d.len() < 24 || &d[0..8] != b"PXR-USDC" {
            return Err("not a usdc file (no PXR-USDC bootstrap)".into());
        }
        let (major, minor, patch) = (d[8], d[9], d[10]);
        self.rep.version = (major, minor, patch);
        if major != 0 || minor > 12 {
            return Err(format!(
                "crate version {major}.{minor}.{patch} is not readable by openusd 0.6"
            ));
        }
        if minor < 4 {
            return Err(format!(
                "crate version {major}.{minor}.{patch} is older than 0.4.0, which openusd 0.6 cannot read"
            ));
        }
        self.minor = minor;
        let toc = self.u64(16, "table of contents offset")?;
        if toc == 0 {
            return Err("table of contents offset is 0".into());
        }
        let count = self.u64(toc, "table of contents")?;
        if count == 0 || count >= 64 {
            return Err(format!("table of contents claims {count} sections"));
        }
        self.need(toc + 8, count * 32, "table of contents")?;
        for i in 0..count {
            let o = toc + 8 + 32 * i;
            let name: String = d[o as usize..o as usize + 16]
                .iter()
                .take_while(|b| **b != 0)
                .map(|b| char::from(*b))
                .collect();
            let start = self.u64(o + 16, "section start")?;
            let size = self.u64(o + 24, "section size")?;
            self.need(start, size, &format!("section {name}"))?;
            self.sections.push((name, start, size));
        }
        self.tokens()?;
        self.strings()?;
        let fields = self.fields()?;
        let fieldsets = self.fieldsets(fields.len())?;
        self.path_tree()?;
        self.specs(fieldsets)?;
        self.rep.tokens = self.tokens.len();
        self.rep.fields = fields.len();
        self.rep.paths = self.paths;
        let limit = max_expansion(self.len());
        for (k, rep) in fields.iter().enumerate() {
            let size = self.value(*rep, 0).map_err(|e| format!("field {k}: {e}"))?;
            if size > limit {
                return Err(format!(
                    "field {k}: its value decodes to {size} bytes (shared payloads counted each time), over {limit}"
                ));
            }
        }
        Ok(())
    }

    fn tokens(&mut self) -> R<()> {
        let Some((s, e)) = self.section("TOKENS") else {
            return Ok(());
        };
        let count = self.u64(s, "TOKENS count")?;
        let size = self.u64(s + 8, "TOKENS size")?;
        let (buf, _) = self.block(s + 16, e, size, true, "TOKENS")?;
        if buf.is_empty() {
            if count != 0 {
                return Err(format!("TOKENS: {count} tokens claimed, none stored"));
            }
            return Ok(());
        }
        if buf.last() != Some(&0) {
            return Err("TOKENS: not NUL-terminated".into());
        }
        let toks = buf[..buf.len() - 1]
            .split(|c| *c == 0)
            .map(|t| String::from_utf8(t.to_vec()))
            .collect::<Result<Vec<_>, _>>()
            .map_err(|_| "TOKENS: not UTF-8".to_string())?;
        if toks.len() as u64 != count {
            return Err(format!(
                "TOKENS: {count} tokens claimed, {} stored",
                toks.len()
            ));
        }
        self.alloc(count * 24);
        self.tokens = toks;
        Ok(())
    }

    fn strings(&mut self) -> R<()> {
        let Some((s, e)) = self.section("STRINGS") else {
            return Ok(());
        };
        let count = self.u64(s, "STRINGS count")?;
        let room = e.saturating_sub(s + 8) / 4;
        if count > room {
            return Err(format!(
                "STRINGS: {count} entries claimed, its section holds {room}"
            ));
        }
        self.raw(s + 8, count, 4, "STRINGS")?;
        for i in 0..count {
            let t = self.u32(s + 8 + 4 * i, "STRINGS")?;
            if t as usize >= self.tokens.len() {
                return Err(format!(
                    "STRINGS: string {i} names token {t} of {}",
                    self.tokens.len()
                ));
            }
        }
        self.strings = count as usize;
        Ok(())
    }

    /// The value reps of the FIELDS table.
    fn fields(&mut self) -> R<Vec<u64>> {
        let Some((s, e)) = self.section("FIELDS") else {
            return Ok(Vec::new());
        };
        let count = self.u64(s, "FIELDS count")?;
        let (idx, next) = self.ints(s + 8, e, count, false, "FIELDS tokens")?;
        let bytes = mul(count, 8, "FIELDS value reps")?;
        let (reps, _) = self.block(next, e, bytes, true, "FIELDS value reps")?;
        let mut fields = Vec::with_capacity(idx.len());
        for (k, t) in idx.iter().enumerate() {
            if *t < 0 || *t as usize >= self.tokens.len() {
                return Err(format!("FIELDS: field {k} names token {t}"));
            }
            let r = &reps[8 * k..8 * k + 8];
            fields.push(u64::from_le_bytes(r.try_into().unwrap_or_default()));
        }
        Ok(fields)
    }

    fn fieldsets(&mut self, fields: usize) -> R<usize> {
        let Some((s, e)) = self.section("FIELDSETS") else {
            return Ok(0);
        };
        let count = self.u64(s, "FIELDSETS count")?;
        let (sets, _) = self.ints(s + 8, e, count, false, "FIELDSETS")?;
        for (k, f) in sets.iter().enumerate() {
            let f = *f as u32;
            if f != u32::MAX && f as usize >= fields {
                return Err(format!("FIELDSETS: entry {k} names field {f} of {fields}"));
            }
        }
        Ok(sets.len())
    }

    /// PATHS, walked the way `build_compressed_paths` walks it.
    fn path_tree(&mut self) -> R<()> {
        let Some((s, e)) = self.section("PATHS") else {
            return Ok(());
        };
        let path_count = self.u64(s, "PATHS count")?;
        let count = self.u64(s + 8, "PATHS encoded count")?;
        // openusd: vec![Path::default(); path_count] (24 bytes each), then
        // three encoded arrays of `count`, writing paths[path_indexes[i]]
        if path_count != count {
            return Err(format!("PATHS: {path_count} paths, {count} encoded"));
        }
        let (pi, n1) = self.ints(s + 16, e, count, false, "PATHS indexes")?;
        let (ti, n2) = self.ints(n1, e, count, false, "PATHS element tokens")?;
        let (ju, _) = self.ints(n2, e, count, false, "PATHS jumps")?;
        self.alloc(path_count * 24);
        let n = count as usize;
        if n == 0 {
            return Ok(());
        }
        let mut seen = vec![false; n];
        // (entry, its namespace depth); the first entry is the root
        let mut pending = vec![(0usize, 0usize)];
        while let Some((mut cur, mut depth)) = pending.pop() {
            loop {
                let i = cur;
                cur += 1;
                if i >= n {
                    return Err(format!("PATHS: entry {i} of {n}"));
                }
                if seen[i] {
                    return Err(format!("PATHS: entry {i} is reached twice"));
                }
                seen[i] = true;
                if pi[i] < 0 || pi[i] as u64 >= path_count {
                    return Err(format!("PATHS: index {} of {path_count}", pi[i]));
                }
                if i > 0 {
                    let t = ti[i].unsigned_abs() as usize;
                    let Some(tok) = self.tokens.get(t) else {
                        return Err(format!("PATHS: element token {t} of {}", self.tokens.len()));
                    };
                    if !element_ok(tok, ti[i] < 0) {
                        return Err(format!(
                            "PATHS: element {:?} is not a prim name, property name or variant selection",
                            super::head(tok)
                        ));
                    }
                    if depth > self.max_depth {
                        return Err(format!(
                            "PATHS: namespace deeper than {} levels",
                            self.max_depth
                        ));
                    }
                }
                let j = ju[i];
                let has_child = j > 0 || j == -1;
                let has_sibling = j >= 0;
                if has_child && has_sibling {
                    match i.checked_add(j as usize).filter(|s| *s < n) {
                        Some(sib) => pending.push((sib, depth)),
                        None => return Err(format!("PATHS: jump {j} from entry {i} of {n}")),
                    }
                }
                if has_child {
                    depth += 1;
                }
                if !has_child && !has_sibling {
                    break;
                }
            }
        }
        self.paths = path_count as usize;
        Ok(())
    }

    fn specs(&mut self, fieldsets: usize) -> R<()> {
        let Some((s, e)) = self.section("SPECS") else {
            return Ok(());
        };
        let count = self.u64(s, "SPECS count")?;
        let (p, n1) = self.ints(s + 8, e, count, false, "SPECS paths")?;
        let (f, n2) = self.ints(n1, e, count, false, "SPECS fieldsets")?;
        let (t, _) = self.ints(n2, e, count, false, "SPECS types")?;
        for k in 0..count as usize {
            if p[k] as u32 as usize >= self.paths {
                return Err(format!(
                    "SPECS: spec {k} names path {} of {}",
                    p[k], self.paths
                ));
            }
            if f[k] as u32 as usize >= fieldsets {
                return Err(format!(
                    "SPECS: spec {k} names fieldset {} of {fieldsets}",
                    f[k]
                ));
            }
            if !(1..=11).contains(&(t[k] as u32)) {
                return Err(format!("SPECS: spec {k} has type {}", t[k]));
            }
        }
        self.rep.specs = count as usize;
        Ok(())
    }

    fn tok(&self, i: u64, what: &str) -> R<()> {
        if i >= self.tokens.len() as u64 {
            return Err(format!("{what}: token {i} of {}", self.tokens.len()));
        }
        Ok(())
    }

    fn string(&self, i: u32, what: &str) -> R<()> {
        if i as usize >= self.strings {
            return Err(format!("{what}: string {i} of {}", self.strings));
        }
        Ok(())
    }

    fn path(&self, i: u32, what: &str) -> R<()> {
        if i as usize >= self.paths {
            return Err(format!("{what}: path {i} of {}", self.paths));
        }
        Ok(())
    }

    /// openusd `unpack_array_len`: (count, compressed, data position).
    fn array_len(&self, rep: u64, kind: u8) -> R<(u64, bool, u64)> {
        let payload = rep & ((1 << 48) - 1);
        if payload == 0 {
            return Ok((0, false, 0));
        }
        let mut pos = payload;
        if !self.at_least(5) {
            pos += 4;
        }
        let flagged = rep & (1 << 61) != 0;
        let mut compressed = match kind {
            INT => self.at_least(5) && flagged,
            FLOAT => self.at_least(6) && flagged,
            _ => false,
        };
        let count = if self.at_least(7) {
            let c = self.u64(pos, "array count")?;
            pos += 8;
            c
        } else {
            let c = u64::from(self.u32(pos, "array count")?);
            pos += 4;
            c
        };
        if count < 4 {
            compressed = false;
        }
        Ok((count, compressed, pos))
    }

    /// A count-prefixed vector of u32 indices into `table` (`s` strings,
    /// `t` tokens, `p` paths). Returns the end.
    fn index_vec(&mut self, pos: u64, what: &str, table: u8) -> R<u64> {
        let count = self.u64(pos, what)?;
        let next = self.raw(pos + 8, count, 4, what)?;
        for i in 0..count {
            let x = self.u32(pos + 8 + 4 * i, what)?;
            match table {
                b's' => self.string(x, what)?,
                b't' => self.tok(u64::from(x), what)?,
                _ => self.path(x, what)?,
            }
        }
        Ok(next)
    }

    /// `count` entries claimed at `pos`, each at least `min_size` bytes:
    /// openusd calls `with_capacity(count)` before reading them.
    fn counted(&self, pos: u64, min_size: u64, what: &str) -> R<u64> {
        let count = self.u64(pos, what)?;
        let room = self.len().saturating_sub(pos + 8) / min_size;
        if count > room {
            return Err(format!(
                "{what}: {count} entries claimed at offset {pos}, the file holds at most {room}"
            ));
        }
        Ok(count)
    }

    /// A dictionary at `pos` (`read_custom_data`). Returns (end, expanded size).
    fn dict(&mut self, mut pos: u64, depth: u32) -> R<(u64, u64)> {
        // each entry: key (4) + offset (8) + value rep (8), offsets forward
        let count = self.counted(pos, 20, "dictionary")?;
        pos += 8;
        let mut size = 8 + count * 20;
        for _ in 0..count {
            let k = self.u32(pos, "dictionary key")?;
            self.string(k, "dictionary key")?;
            let off_pos = pos + 4;
            let off = self.u64(off_pos, "dictionary offset")? as i64;
            // openusd seeks to off_pos + off; only a forward jump makes the
            // entry loop progress
            if off < 8 {
                return Err(format!(
                    "dictionary: offset {off} at {off_pos} is not a forward jump"
                ));
            }
            let rep_pos = off_pos
                .checked_add(off as u64)
                .ok_or("dictionary: offset overflows")?;
            let rep = self.u64(rep_pos, "dictionary value")?;
            size = size.saturating_add(self.value(rep, depth + 1)?);
            pos = rep_pos + 8;
        }
        Ok((pos, size))
    }

    /// The six item lists of a list op at `pos`, each read by `item`
    /// (which returns where the list ends and what it decodes to).
    fn list_op(&mut self, pos: u64, depth: u32, item: &ReadItems<'a>) -> R<u64> {
        let h = self.u8(pos, "list op header")?;
        let mut p = pos + 1;
        let mut size = 1u64;
        // openusd's read order: explicit, added, prepended, appended,
        // deleted, ordered
        for bit in [1u8, 2, 5, 6, 3, 4] {
            if h & (1 << bit) != 0 {
                let (next, s) = item(self, p, depth)?;
                p = next;
                size = size.saturating_add(s);
            }
        }
        Ok(size)
    }

    fn reference(&mut self, p: u64, depth: u32) -> R<(u64, u64)> {
        let s = self.u32(p, "reference asset")?;
        self.string(s, "reference asset")?;
        let pa = self.u32(p + 4, "reference path")?;
        self.path(pa, "reference path")?;
        self.need(p + 8, 16, "reference layer offset")?;
        let (end, size) = self.dict(p + 24, depth + 1)?;
        Ok((end, size.saturating_add(120)))
    }

    fn payload(&mut self, p: u64) -> R<u64> {
        let s = self.u32(p, "payload asset")?;
        self.string(s, "payload asset")?;
        let pa = self.u32(p + 4, "payload path")?;
        self.path(pa, "payload path")?;
        let mut n = p + 8;
        if self.at_least(8) {
            self.need(n, 16, "payload layer offset")?;
            n += 16;
        }
        Ok(n)
    }

    /// Check one value rep; returns what decoding it costs (bytes, shared
    /// payloads counted each time they are reached).
    fn value(&mut self, rep: u64, depth: u32) -> R<u64> {
        if depth > MAX_VALUE_DEPTH {
            return Err(format!(
                "values nested deeper than {MAX_VALUE_DEPTH} levels"
            ));
        }
        if let Some(&size) = self.seen.get(&rep) {
            return Ok(size);
        }
        let inlined = rep & (1 << 62) != 0;
        let payload = rep & ((1 << 48) - 1);
        let tracked = payload != 0 && !inlined;
        if tracked {
            if self.stack.contains(&payload) {
                return Err(format!("value at offset {payload} contains itself"));
            }
            self.stack.push(payload);
        }
        let r = self.value_inner(rep, depth);
        if tracked {
            self.stack.pop();
        }
        let size = r?;
        self.seen.insert(rep, size);
        Ok(size)
    }

    fn value_inner(&mut self, rep: u64, depth: u32) -> R<u64> {
        let ty = ((rep >> 48) & 0xff) as u32;
        let array = rep & (1 << 63) != 0;
        let inlined = rep & (1 << 62) != 0;
        let payload = rep & ((1 << 48) - 1);
        if ty == 0 || ty > 58 {
            // openusd: an error when the field is read (no allocation)
            return Ok(8);
        }
        let ints = matches!(ty, 3..=6);
        let floats = matches!(ty, 7 | 8 | 9 | 56);
        if (array && elem_size(ty).is_some()) || ty == 48 {
            if inlined {
                return Err("an array value is marked inlined".into());
            }
            let t = if ty == 48 { 9 } else { ty };
            let kind = if ints {
                INT
            } else if floats || ty == 48 {
                FLOAT
            } else {
                OTHER
            };
            let (count, compressed, pos) = self.array_len(rep, kind)?;
            if count == 0 {
                return Ok(8);
            }
            let size = elem_size(t).unwrap_or(8);
            let bytes = mul(count, size, "array")?;
            if !compressed {
                self.raw(pos, count, size, "array")?;
                return Ok(bytes);
            }
            let end = self.len();
            if kind == INT {
                self.ints(pos, end, count, size == 8, "int array")?;
                return Ok(bytes);
            }
            match self.u8(pos, "float array code")? {
                b'i' => {
                    self.ints(pos + 1, end, count, false, "float array (integers)")?;
                }
                b't' => {
                    let lut = u64::from(self.u32(pos + 1, "float array table size")?);
                    let next = self.raw(pos + 5, lut, size, "float array table")?;
                    let (idx, _) = self.ints(next, end, count, false, "float array indexes")?;
                    if idx.iter().any(|i| *i as u32 as u64 >= lut) {
                        return Err(format!(
                            "float array: an index is outside its {lut}-entry table"
                        ));
                    }
                    self.alloc(bytes);
                }
                code => return Err(format!("float array: compression code {code}")),
            }
            return Ok(bytes);
        }
        let size = match ty {
            // scalars: inlined, or one POD at the payload
            1..=9 | 13..=30 | 42..=44 | 56 if !array => {
                if !inlined {
                    let size = elem_size(ty).unwrap_or(4);
                    self.need(payload, size, "scalar")?;
                }
                8
            }
            10 | 12 | 57 if !array => {
                let i = if inlined {
                    (payload & 0xffff_ffff) as u32
                } else {
                    self.u32(payload, "string")?
                };
                if ty == 10 || !inlined {
                    self.string(i, "string")?;
                } else {
                    self.tok(u64::from(i), "asset path")?;
                }
                8
            }
            11 | 53 if !array || ty == 53 => {
                let i = if inlined {
                    payload & 0xffff_ffff
                } else {
                    self.u64(payload, "token")?
                };
                self.tok(i, "token")?;
                8
            }
            11 => {
                let (count, _, pos) = self.array_len(rep, OTHER)?;
                self.raw(pos, count, 4, "token array")?;
                for i in 0..count {
                    let t = self.u32(pos + 4 * i, "token array")?;
                    self.tok(u64::from(t), "token array")?;
                }
                count.saturating_mul(24)
            }
            50 | 10 | 12 | 57 => {
                if inlined {
                    return Err("a string vector is marked inlined".into());
                }
                let end = self.index_vec(payload, "string vector", b's')?;
                (end - payload).saturating_mul(6)
            }
            41 | 40 => {
                let table = if ty == 41 { b't' } else { b'p' };
                let end = self.index_vec(payload, "vector", table)?;
                (end - payload).saturating_mul(6)
            }
            32 | 33 | 34 | 54 => {
                if inlined {
                    return Err("a list op is marked inlined".into());
                }
                let table = match ty {
                    32 => b't',
                    34 => b'p',
                    _ => b's',
                };
                self.list_op(payload, depth, &move |c: &mut Self, p, _| {
                    let end = c.index_vec(p, "list op", table)?;
                    Ok((end, (end - p).saturating_mul(6)))
                })?
            }
            36..=39 => {
                let size = if ty == 36 || ty == 38 { 4 } else { 8 };
                self.list_op(payload, depth, &move |c: &mut Self, p, _| {
                    let count = c.u64(p, "integer list op")?;
                    let end = c.raw(p + 8, count, size, "integer list op")?;
                    Ok((end, end - p))
                })?
            }
            35 => self.list_op(payload, depth, &|c: &mut Self, p, d| {
                // Vec::with_capacity(count) of sdf::Reference (~120 bytes)
                let count = c.counted(p, 32, "reference list")?;
                c.alloc(count * 120);
                let mut q = p + 8;
                let mut size = 8u64;
                for _ in 0..count {
                    let (next, s) = c.reference(q, d)?;
                    q = next;
                    size = size.saturating_add(s);
                }
                Ok((q, size))
            })?,
            55 => self.list_op(payload, depth, &|c: &mut Self, p, _| {
                let count = c.counted(p, 8, "payload list")?;
                c.alloc(count * 80);
                let mut q = p + 8;
                for _ in 0..count {
                    q = c.payload(q)?;
                }
                Ok((q, count.saturating_mul(80)))
            })?,
            47 => {
                self.payload(payload)?;
                80
            }
            45 => {
                let count = self.counted(payload, 8, "variant selections")?;
                self.alloc(count * 64);
                for i in 0..count {
                    let a = self.u32(payload + 8 + 8 * i, "variant selection")?;
                    let b = self.u32(payload + 12 + 8 * i, "variant selection")?;
                    self.string(a, "variant selection")?;
                    self.string(b, "variant selection")?;
                }
                count.saturating_mul(64)
            }
            58 => {
                let count = self.counted(payload, 8, "relocates")?;
                self.alloc(count * 48);
                for i in 0..count {
                    let a = self.u32(payload + 8 + 8 * i, "relocate")?;
                    let b = self.u32(payload + 12 + 8 * i, "relocate")?;
                    self.path(a, "relocate")?;
                    self.path(b, "relocate")?;
                }
                count.saturating_mul(48)
            }
            49 => {
                let count = self.u64(payload, "layer offsets")?;
                let end = self.raw(payload + 8, count, 16, "layer offsets")?;
                end - payload
            }
            31 if inlined => 8,
            31 => self.dict(payload, depth)?.1,
            46 => self.time_samples(payload, depth)?,
            // value blocks, opaque values; anything else openusd refuses
            // without allocating
            _ => 8,
        };
        Ok(size)
    }

    /// Time samples at `payload`: offset, the times' rep, offset, count,
    /// the values' reps.
    fn time_samples(&mut self, payload: u64, depth: u32) -> R<u64> {
        let off = self.u64(payload, "time samples offset")? as i64;
        if off < 8 {
            return Err("time samples: the offset does not jump forward".into());
        }
        let trep_pos = payload
            .checked_add(off as u64)
            .ok_or("time samples: offset overflows")?;
        let trep = self.u64(trep_pos, "time samples times")?;
        let tty = ((trep >> 48) & 0xff) as u32;
        if !(tty == 48 || (tty == 9 && trep & (1 << 63) != 0)) {
            return Err("time samples: the times are not doubles".into());
        }
        let mut size = self.value(trep, depth + 1)?;
        let (ntimes, _, _) = self.array_len(trep, FLOAT)?;
        let off2_pos = trep_pos + 8;
        let off2 = self.u64(off2_pos, "time samples offset")? as i64;
        if off2 < 8 {
            return Err("time samples: the offset does not jump forward".into());
        }
        let cpos = off2_pos
            .checked_add(off2 as u64)
            .ok_or("time samples: offset overflows")?;
        let count = self.u64(cpos, "time samples count")?;
        if count != ntimes {
            return Err(format!("time samples: {count} values for {ntimes} times"));
        }
        self.raw(cpos + 8, count, 8, "time sample values")?;
        for i in 0..count {
            let r = self.u64(cpos + 8 + 8 * i, "time sample value")?;
            size = size.saturating_add(self.value(r, depth + 1)?);
        }
        Ok(size)
    }
}

/// Bytes per element of the POD array types (`usdc/layout.rs` `Type`).
fn elem_size(t: u32) -> Option<u64> {
    Some(match t {
        1 | 2 => 1,
        7 => 2,
        3 | 4 | 8 => 4,
        5 | 6 | 9 | 56 => 8,
        16 => 32,
        17 => 16,
        18 => 8,
        19 => 16,
        20 => 8,
        21 => 4,
        22 => 8,
        23 => 24,
        24 => 12,
        25 => 6,
        26 => 12,
        27 => 32,
        28 => 16,
        29 => 8,
        30 => 16,
        13 => 32,
        14 => 72,
        15 => 128,
        _ => return None,
    })
}

/// A USD identifier (letter or `_`, then letters, digits, `_`); with
/// `colons`, a namespaced property name (`a:b:c`).
pub fn ident(s: &str, colons: bool) -> bool {
    let mut c = s.chars();
    matches!(c.next(), Some(ch) if ch.is_alphabetic() || ch == '_')
        && c.all(|ch| ch.is_alphanumeric() || ch == '_' || (colons && ch == ':'))
        && !(colons && (s.ends_with(':') || s.contains("::")))
}

/// A prim name, a namespaced property name, or a variant selection
/// `{set=sel}`: the path elements whose paths' `parent()` chains end.
pub fn element_ok(t: &str, property: bool) -> bool {
    if property {
        return ident(t, true);
    }
    if let Some(inner) = t.strip_prefix('{').and_then(|r| r.strip_suffix('}')) {
        return match inner.split_once('=') {
            Some((set, sel)) => {
                ident(set, false)
                    && sel
                        .chars()
                        .all(|c| c.is_alphanumeric() || "_-|.".contains(c))
            }
            None => false,
        };
    }
    ident(t, false)
}
