//! In-process checks on every layer a stage opens, before openusd 0.6 reads
//! it: what openusd would trust and cannot survive when it is wrong.
//!
//! openusd 0.6 aborts the process (allocation failure, stack overflow) or
//! never returns on crafted files, and neither can be caught. Every layer
//! the stage opens (the root, sublayers, references, payloads, layers in
//! packages) goes through [`ValidatingResolver::open_asset`], which reads
//! the bytes and checks them for the format openusd will read them as:
//! - `.usdc` crate files: [`usdc::check`] (table of contents, sections,
//!   compressed sizes, array counts and value encodings against the file);
//! - `.usdz` packages: [`usdz::open`] (stored entries only, inside the
//!   file), then each layer in it;
//! - `.usda` text: bracket nesting ([`usda::check_nesting`]), then a parse;
//! - both, once parsed: every path's `parent()` chain and the layer's own
//!   composition fan-out ([`composition::check`]).
//!
//! A rejected layer is not handed to openusd; the load that opened it fails
//! with the reason ([`Guard::finish`]). These checks cover crafted bytes and
//! a layer's own fan-out; what only composing can show (fan-out across
//! layers, anything else slow inside pcp) is bounded by loading in a child
//! process ([`super::isolate`]).

pub mod composition;
pub mod usda;
pub mod usdc;
pub mod usdz;

use std::cell::RefCell;
use std::io::{self, Cursor, Read};
use std::path::Path;
use std::rc::Rc;
use std::time::SystemTime;

use openusd::ar::{self, Resolver};
use openusd::{sdf, usd};

type R<T> = Result<T, String>;

/// Bounds of the in-process checks.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Limits {
    /// Deepest prim namespace (path elements below `/`), in the file and
    /// after the layer's own arcs are composed.
    pub max_depth: usize,
    /// Deepest `{ [ (` nesting of a text layer (the parser recurses once
    /// per level).
    pub max_nesting: usize,
    /// Most prim-index nodes one layer's own arcs may compose
    /// ([`composition`]).
    pub max_nodes: u64,
    /// Largest layer or package file read, in bytes.
    pub max_layer_bytes: u64,
}

impl Default for Limits {
    /// Far beyond real scenes (namespaces are rarely 30 deep); the nesting
    /// and depth bounds keep openusd's recursion within a 64 MiB stack.
    fn default() -> Self {
        Limits {
            max_depth: 256,
            max_nesting: 320,
            max_nodes: 1 << 19,
            max_layer_bytes: 16 << 30,
        }
    }
}

/// How openusd will read an asset's bytes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    Text,
    Crate,
    Package,
}

const CRATE_MAGIC: &[u8] = b"PXR-USDC";

/// The format openusd's layer registry picks for `name`: by extension
/// (lower-cased; a package-relative `pkg.usdz[inner]` by the inner path's),
/// `.usd` by the crate magic; anything else by content here (openusd has
/// no format for it and does not read it).
pub fn registry_format(name: &str, bytes: &[u8]) -> Format {
    let inner = if ar::is_package_relative_path(name) {
        ar::split_package_relative_path_inner(name).map_or(name.to_string(), |(_, i)| i)
    } else {
        name.to_string()
    };
    let ext = Path::new(&inner)
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .unwrap_or_default();
    match ext.as_str() {
        "usda" => Format::Text,
        "usdc" => Format::Crate,
        "usdz" => Format::Package,
        _ if bytes.starts_with(CRATE_MAGIC) => Format::Crate,
        "usd" => Format::Text,
        _ if bytes.starts_with(b"PK\x03\x04") => Format::Package,
        _ => Format::Text,
    }
}

/// The format openusd's package reader (`usdz::Archive::read`) picks for
/// an entry it reads itself (a bare package's first layer): `.usdc`,
/// `.usda` (case-sensitive), else the crate magic.
pub fn archive_format(name: &str, bytes: &[u8]) -> Format {
    if name.ends_with(".usdc") {
        Format::Crate
    } else if name.ends_with(".usda") || !bytes.starts_with(CRATE_MAGIC) {
        Format::Text
    } else {
        Format::Crate
    }
}

/// What a layer that passed holds.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Verdict {
    /// Its own composition ([`composition::Estimate`]); zero for a package.
    pub composed: composition::Estimate,
}

/// Check one layer's bytes, read as `format`. `is_self(asset)` tells
/// whether an asset path names this layer.
pub fn check_layer(
    bytes: &[u8],
    format: Format,
    limits: &Limits,
    is_self: &dyn Fn(&str) -> bool,
) -> R<Verdict> {
    let data: Box<dyn sdf::AbstractData> = match format {
        Format::Package => {
            check_package(bytes, limits)?;
            return Ok(Verdict::default());
        }
        Format::Crate => {
            usdc::check(bytes, limits.max_depth)?;
            Box::new(
                openusd::usdc::CrateData::open(Cursor::new(bytes), true)
                    .map_err(|e| format!("crate file: {e:#}"))?,
            )
        }
        Format::Text => {
            let text = std::str::from_utf8(bytes).map_err(|e| format!("not UTF-8 text: {e}"))?;
            usda::check_nesting(text, limits.max_nesting)?;
            Box::new(openusd::usda::parse(text).map_err(|e| format!("{e:#}"))?)
        }
    };
    let composed = composition::check(data.as_ref(), limits.max_depth, limits.max_nodes, is_self)?;
    Ok(Verdict { composed })
}

/// Check a package: its entries ([`usdz::open`]), its first layer as
/// openusd reads it (the first entry named `.usdc`, `.usda` or `.usd`), and
/// every other layer in it as the registry would read it.
pub fn check_package(bytes: &[u8], limits: &Limits) -> R<()> {
    let (mut z, names) = usdz::open(bytes)?;
    let is_layer = |n: &str| n.ends_with(".usdc") || n.ends_with(".usda") || n.ends_with(".usd");
    let first = names.iter().position(|n| is_layer(n));
    for (i, name) in names.iter().enumerate() {
        let lower = name.to_ascii_lowercase();
        let layer_like =
            lower.ends_with(".usdc") || lower.ends_with(".usda") || lower.ends_with(".usd");
        if !layer_like && Some(i) != first {
            continue;
        }
        let data = usdz::entry(&mut z, name)?;
        let format = if Some(i) == first {
            archive_format(name, &data)
        } else {
            registry_format(name, &data)
        };
        if format == Format::Package {
            return Err(format!("{name}: nested packages are not supported"));
        }
        check_layer(&data, format, limits, &|_| false).map_err(|e| format!("{name}: {e}"))?;
    }
    Ok(())
}

/// Check a property name fragtex is about to query (a name can come from
/// the file: `xformOpOrder`'s tokens, a texture's `varname`): a namespaced
/// identifier. Anything else makes a path openusd cannot walk (a token
/// holding `}` and newlines made a `parent()` loop inside pcp: fuzzing,
/// `fuzz/regressions/usd/usda-xform-op-token-hang.usda`).
pub fn property_name(name: &str) -> R<()> {
    if usdc::ident(name, true) {
        Ok(())
    } else {
        Err(format!("{:?} is not a valid property name", head(name)))
    }
}

/// `s` cut to its first 80 characters (`…` marks the cut): paths and names
/// quoted in errors come from the file and can be megabytes long.
pub fn head(s: &str) -> String {
    let mut h: String = s.chars().take(80).collect();
    if h.len() < s.len() {
        h.push('…');
    }
    h
}

/// Read a whole regular file of at most `max` bytes, failing (not
/// aborting) when it cannot be held. FIFOs and devices are refused: reading
/// them could block forever or never end.
pub fn read_file(path: &Path, max: u64) -> R<Vec<u8>> {
    let meta = std::fs::metadata(path).map_err(|e| e.to_string())?;
    if !meta.is_file() {
        return Err("not a regular file".into());
    }
    if meta.len() > max {
        return Err(format!(
            "{} bytes, more than the {max} a layer may have",
            meta.len()
        ));
    }
    let f = std::fs::File::open(path).map_err(|e| e.to_string())?;
    let mut out = Vec::new();
    out.try_reserve_exact(meta.len() as usize)
        .map_err(|_| format!("cannot allocate {} bytes", meta.len()))?;
    f.take(max)
        .read_to_end(&mut out)
        .map_err(|e| e.to_string())?;
    Ok(out)
}

/// Rejections recorded by a [`ValidatingResolver`], shared with the load
/// that installed it.
#[derive(Clone, Debug, Default)]
pub struct Rejections(Rc<RefCell<Vec<String>>>);

impl Rejections {
    fn push(&self, msg: String) {
        self.0.borrow_mut().push(msg);
    }

    /// The first rejection, if any.
    pub fn first(&self) -> Option<String> {
        self.0.borrow().first().cloned()
    }
}

/// `ar::DefaultResolver` that checks every asset it opens ([`check_layer`]).
/// Package-relative paths are read here (stored entries only), never
/// through the default resolver's unbounded inflate.
pub struct ValidatingResolver {
    inner: ar::DefaultResolver,
    limits: Limits,
    rejections: Rejections,
}

impl ValidatingResolver {
    pub fn new(limits: Limits) -> Self {
        ValidatingResolver {
            inner: ar::DefaultResolver::new(),
            limits,
            rejections: Rejections::default(),
        }
    }

    /// The handle to this resolver's rejections.
    pub fn rejections(&self) -> Rejections {
        self.rejections.clone()
    }

    fn open_checked(&self, resolved: &ar::ResolvedPath) -> R<Vec<u8>> {
        let name = resolved.to_string_lossy().into_owned();
        let limits = &self.limits;
        let is_self = |asset: &str| self.inner.create_identifier(asset, Some(resolved)) == name;
        if ar::is_package_relative_path(&name) {
            let (pkg, inner) =
                ar::split_package_relative_path_outer(&name).ok_or("malformed package path")?;
            if ar::is_package_relative_path(&inner) {
                return Err("nested packages are not supported".into());
            }
            let bytes = read_file(Path::new(&pkg), limits.max_layer_bytes)?;
            let (mut z, _) = usdz::open(&bytes)?;
            let data = usdz::entry(&mut z, &inner)?;
            let format = registry_format(&inner, &data);
            if format == Format::Package {
                return Err("nested packages are not supported".into());
            }
            check_layer(&data, format, limits, &is_self)?;
            return Ok(data);
        }
        let bytes = read_file(resolved, limits.max_layer_bytes)?;
        check_layer(&bytes, registry_format(&name, &bytes), limits, &is_self)?;
        Ok(bytes)
    }
}

impl Resolver for ValidatingResolver {
    fn create_identifier(&self, asset_path: &str, anchor: Option<&ar::ResolvedPath>) -> String {
        self.inner.create_identifier(asset_path, anchor)
    }

    fn resolve(&self, asset_path: &str) -> Option<ar::ResolvedPath> {
        self.inner.resolve(asset_path)
    }

    fn resolve_for_new_asset(&self, asset_path: &str) -> Option<ar::ResolvedPath> {
        self.inner.resolve_for_new_asset(asset_path)
    }

    fn open_asset(&self, resolved: &ar::ResolvedPath) -> io::Result<Box<dyn ar::Asset>> {
        match self.open_checked(resolved) {
            Ok(bytes) => Ok(Box::new(Cursor::new(bytes))),
            Err(e) => {
                let msg = format!("{resolved}: {e}");
                self.rejections.push(msg.clone());
                Err(io::Error::new(io::ErrorKind::InvalidData, msg))
            }
        }
    }

    fn get_extension<'a>(&self, asset_path: &'a str) -> &'a str {
        self.inner.get_extension(asset_path)
    }

    fn get_asset_info(&self, asset_path: &str, resolved: &ar::ResolvedPath) -> ar::AssetInfo {
        self.inner.get_asset_info(asset_path, resolved)
    }

    fn get_modification_timestamp(
        &self,
        asset_path: &str,
        resolved: &ar::ResolvedPath,
    ) -> Option<SystemTime> {
        self.inner.get_modification_timestamp(asset_path, resolved)
    }

    fn identity(&self) -> String {
        format!("fragtex-validating:{}", self.inner.identity())
    }
}

/// A stage opened through a [`ValidatingResolver`], and its rejections.
pub struct Guard {
    pub stage: usd::Stage,
    rejections: Rejections,
}

impl Guard {
    /// Open `path` with every layer checked. A rejected root layer is an
    /// error naming the check that failed.
    pub fn open(path: &str, limits: &Limits) -> R<Guard> {
        let resolver = ValidatingResolver::new(*limits);
        let rejections = resolver.rejections();
        let stage = usd::Stage::builder().resolver(resolver).open(path);
        if let Some(r) = rejections.first() {
            return Err(format!("{path}: refused before reading: {r}"));
        }
        let stage = stage.map_err(|e| format!("{path}: cannot open USD stage: {e:#}"))?;
        Ok(Guard { stage, rejections })
    }

    /// `result` unless some layer opened since (a reference, a payload) was
    /// refused: then the error naming it, as the scene lacks that layer.
    pub fn finish<T>(&self, path: &str, result: R<T>) -> R<T> {
        match self.rejections.first() {
            Some(r) => Err(format!("{path}: refused before reading: {r}")),
            None => result,
        }
    }
}
