//! What composition will walk in one parsed layer, checked before openusd
//! composes it: the paths' `parent()` chains, and how many prim-index nodes
//! the layer's own arcs make.
//!
//! **Paths.** openusd 0.6 trusts that every path's `parent()` chain gets
//! strictly shorter down to `/`. A path ending in a stray `}` (`/World/M}`,
//! or a path literal that ran over a broken `>`) is its own parent, and
//! every ancestor walk in pcp then loops forever or recurses until the stack
//! overflows; a path that only becomes such once pcp strips its variant
//! selections (`/W{v=x}A/M}`) overflows the stack too. Every spec path and
//! every path a composition arc, relationship or connection holds must
//! follow the Sdf path grammar ([`path_syntax`]) and have a chain that
//! shortens at each step, at most `2 * max_depth` steps long, of at most
//! [`MAX_PATH_BYTES`].
//!
//! **Fan-out.** Internal references, payloads, inherits and specializes copy
//! a subtree's namespace under another prim; nested, a few dozen arcs make
//! millions of prims (2.8 KB of valid USD took openusd 0.6 over 7 GB and
//! 120 s). [`check`] simulates composition's namespace on the layer's own
//! specs: each composed prim has the set of sites (spec paths) that
//! contribute to it; a child's sites are its parent's sites' children of
//! that name plus, transitively, the variants and arc targets of those
//! sites. Every site is one prim-index node; the simulation stops with an
//! error past `max_nodes` nodes or `max_depth` levels. It is an upper bound
//! (all variants count, deleted items too) on what the layer composes by
//! itself: arcs to other layers count one node each, and those layers are
//! checked when they are opened. Cross-layer fan-out is bounded only by the
//! isolated loader's limits ([`crate::scene::isolate`]).

use std::collections::{HashMap, HashSet};

use openusd::sdf::{self, AbstractData, SpecType, Value};

use super::head;

/// Longest path accepted, in bytes.
pub const MAX_PATH_BYTES: usize = 16 * 1024;

type R<T> = Result<T, String>;

/// Check that `p` is a well-formed path ([`path_syntax`]) and that its
/// `parent()` chain ends, getting shorter at each step, within `max_steps`
/// steps.
pub fn path_terminates(p: &sdf::Path, max_steps: usize) -> R<()> {
    let s = p.as_str();
    if s.len() > MAX_PATH_BYTES {
        return Err(format!(
            "path {}... is {} bytes long (at most {MAX_PATH_BYTES})",
            head(s),
            s.len()
        ));
    }
    path_syntax(s).map_err(|e| format!("path <{}> is not a valid USD path: {e}", head(s)))?;
    let mut cur = p.clone();
    for _ in 0..=max_steps {
        match cur.parent() {
            None => return Ok(()),
            Some(q) if q.as_str().len() < cur.as_str().len() => cur = q,
            Some(_) => {
                return Err(format!(
                    "path <{}> never reaches the root: {:?} is its own parent",
                    head(s),
                    head(cur.as_str())
                ));
            }
        }
    }
    Err(format!(
        "path <{}> has more than {max_steps} elements",
        head(s)
    ))
}

/// Check `s` against the Sdf path grammar: absolute (`/A/B`) or relative
/// (`../A`, `A/B`, `.`, `.prop`); prim names are identifiers, each may be
/// followed by variant selections `{set=sel}` (and a prim inside the
/// variant: `/A{v=x}B`); one property at the end, a namespaced name, with
/// at most one relationship target `[/path]` and a relational attribute
/// `.name` after it.
///
/// openusd 0.6's usda parser accepts any text between `<` and `>` as a
/// path, and its path operations assume the grammar: `/A/M}` is its own
/// `parent()`, and `/W{v=x}A/M}` has a shortening parent chain but becomes
/// such a path once pcp strips its variant selection (fuzzing: a stack
/// overflow in composition, `fuzz/regressions/usd/`). Checking the grammar
/// catches every such path, not just the ones whose own chain loops.
pub fn path_syntax(s: &str) -> R<()> {
    let mut p = Parser { s, at: 0 };
    if s.is_empty() {
        return Ok(());
    }
    if p.eat("/") {
        if p.done() {
            return Ok(());
        }
        p.prims()?;
    } else {
        while p.eat("..") {
            if p.done() || p.peek() == Some('.') {
                break;
            }
            p.expect("/")?;
        }
        if p.done() {
            return Ok(());
        }
        if p.peek() == Some('.') {
            if p.s[p.at..] == *"." {
                return Ok(());
            }
        } else {
            p.prims()?;
        }
    }
    if p.eat(".") {
        p.property()?;
    }
    p.end()
}

/// A cursor over a path's text for [`path_syntax`].
struct Parser<'a> {
    s: &'a str,
    at: usize,
}

impl Parser<'_> {
    fn peek(&self) -> Option<char> {
        self.s[self.at..].chars().next()
    }
    fn done(&self) -> bool {
        self.at == self.s.len()
    }
    fn eat(&mut self, t: &str) -> bool {
        let ok = self.s[self.at..].starts_with(t);
        if ok {
            self.at += t.len();
        }
        ok
    }
    fn expect(&mut self, t: &str) -> R<()> {
        if self.eat(t) {
            Ok(())
        } else {
            Err(self.unexpected(&format!("`{t}`")))
        }
    }
    fn unexpected(&self, want: &str) -> String {
        match self.peek() {
            Some(c) => format!("{c:?} at byte {} where {want} belongs", self.at),
            None => format!("the path ends where {want} belongs"),
        }
    }
    /// The longest run of identifier characters (with `:` if `colons`).
    fn name(&mut self, colons: bool, what: &str) -> R<()> {
        let rest = &self.s[self.at..];
        let n = rest
            .char_indices()
            .find(|&(_, c)| !(c.is_alphanumeric() || c == '_' || (colons && c == ':')))
            .map_or(rest.len(), |(i, _)| i);
        if !super::usdc::ident(&rest[..n], colons) {
            return Err(self.unexpected(what));
        }
        self.at += n;
        Ok(())
    }
    /// Prim names separated by `/`, each with its variant selections.
    fn prims(&mut self) -> R<()> {
        loop {
            self.name(false, "a prim name")?;
            while self.eat("{") {
                self.name(false, "a variant set name")?;
                self.expect("=")?;
                let rest = &self.s[self.at..];
                let n = rest
                    .char_indices()
                    .find(|&(_, c)| !(c.is_alphanumeric() || "_-|.".contains(c)))
                    .map_or(rest.len(), |(i, _)| i);
                self.at += n;
                self.expect("}")?;
                // a prim inside the variant follows the selection directly
                if self.peek().is_some_and(|c| c.is_alphabetic() || c == '_') {
                    self.name(false, "a prim name")?;
                }
            }
            if !self.eat("/") {
                return Ok(());
            }
        }
    }
    /// A property name, a target `[path]`, a relational attribute.
    fn property(&mut self) -> R<()> {
        self.name(true, "a property name")?;
        if self.eat("[") {
            let close = self.s[self.at..]
                .find(']')
                .ok_or_else(|| self.unexpected("`]`"))?;
            let target = &self.s[self.at..self.at + close];
            if !target.starts_with('/') || target.contains('[') {
                return Err(self.unexpected("an absolute target path"));
            }
            path_syntax(target)?;
            self.at += close + 1;
            if self.eat(".") {
                self.name(true, "a property name")?;
            }
        }
        Ok(())
    }
    fn end(&self) -> R<()> {
        if self.done() {
            Ok(())
        } else {
            Err(self.unexpected("the end of the path"))
        }
    }
}

/// Fields whose values are paths that composition or the scene loader
/// follows.
const PATH_FIELDS: [&str; 9] = [
    "references",
    "payload",
    "inheritPaths",
    "specializes",
    "connectionPaths",
    "targetPaths",
    "relocates",
    "layerRelocates",
    "defaultPrim",
];

fn items<T: Default + Clone + PartialEq>(l: &sdf::ListOp<T>) -> impl Iterator<Item = &T> {
    [
        &l.explicit_items,
        &l.added_items,
        &l.prepended_items,
        &l.appended_items,
        &l.deleted_items,
        &l.ordered_items,
    ]
    .into_iter()
    .flatten()
}

/// A path a field holds, and whether it is an arc in this layer
/// (`Some(target)`), to another layer (`None` with `external`), or no arc.
struct Held {
    path: sdf::Path,
    /// The asset path of a reference or payload (empty: this layer).
    asset: Option<String>,
    arc: bool,
}

fn held(field: &str, v: &Value, out: &mut Vec<Held>) {
    let arc = matches!(
        field,
        "references" | "payload" | "inheritPaths" | "specializes"
    );
    let plain = |p: &sdf::Path| Held {
        path: p.clone(),
        asset: None,
        arc,
    };
    match v {
        Value::PathListOp(l) => out.extend(items(l).map(plain)),
        Value::PathVec(v) => out.extend(v.iter().map(plain)),
        Value::ReferenceListOp(l) => out.extend(items(l).map(|r| Held {
            path: r.prim_path.clone(),
            asset: Some(r.asset_path.clone()),
            arc,
        })),
        Value::PayloadListOp(l) => out.extend(items(l).map(|r| Held {
            path: r.prim_path.clone(),
            asset: Some(r.asset_path.clone()),
            arc,
        })),
        Value::Payload(p) => out.push(Held {
            path: p.prim_path.clone(),
            asset: Some(p.asset_path.clone()),
            arc,
        }),
        Value::Relocates(r) => {
            for (a, b) in r {
                out.push(plain(a));
                out.push(plain(b));
            }
        }
        _ => {}
    }
}

/// What one layer composes by itself.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Estimate {
    /// Composed prims.
    pub prims: u64,
    /// Prim-index nodes (sites contributing to some composed prim).
    pub nodes: u64,
}

/// Check a parsed layer: every path it holds, then its own fan-out.
/// `is_self(asset)` says whether a reference's asset path names this same
/// layer (an arc to oneself through a file name fans out like an internal
/// one).
pub fn check(
    data: &dyn AbstractData,
    max_depth: usize,
    max_nodes: u64,
    is_self: &dyn Fn(&str) -> bool,
) -> R<Estimate> {
    let max_steps = 2 * max_depth;
    let specs = data.spec_paths();
    let mut children: HashMap<sdf::Path, Vec<sdf::Path>> = HashMap::new();
    let mut variants: HashMap<sdf::Path, Vec<sdf::Path>> = HashMap::new();
    // internal arc targets, and the count of arcs to other layers, per site
    let mut arcs: HashMap<sdf::Path, Vec<sdf::Path>> = HashMap::new();
    let mut external: HashMap<sdf::Path, u64> = HashMap::new();
    // inherit and specialize targets as authored (absolute), per site
    let mut class_arcs: HashMap<sdf::Path, Vec<sdf::Path>> = HashMap::new();
    let default_prim = match data.try_field(&sdf::Path::abs_root(), "defaultPrim") {
        Ok(Some(v)) => match v.as_ref() {
            Value::Token(t) => Some(t.as_str().to_string()),
            Value::String(s) => Some(s.clone()),
            _ => None,
        },
        _ => None,
    };
    let mut found = Vec::new();
    for p in &specs {
        if p.is_empty() {
            return Err("a spec has an empty path".into());
        }
        path_terminates(p, max_steps)?;
        let ty = data.spec_type(p);
        if ty == Some(SpecType::Attribute) && p.as_str().ends_with(".xformOpOrder") {
            xform_op_names(data, p)?;
        }
        match ty {
            Some(SpecType::Prim) => {
                let parent = p.parent().unwrap_or_else(sdf::Path::abs_root);
                children.entry(parent).or_default().push(p.clone());
            }
            Some(SpecType::Variant) => {
                if let Some(parent) = p.parent() {
                    variants.entry(parent).or_default().push(p.clone());
                }
            }
            _ => {}
        }
        let Some(fields) = data.list_fields(p) else {
            continue;
        };
        child_names(data, p, &fields)?;
        for f in fields.iter().filter(|f| PATH_FIELDS.contains(&f.as_str())) {
            if f == "defaultPrim" {
                continue;
            }
            let Ok(Some(v)) = data.try_field(p, f) else {
                continue;
            };
            found.clear();
            held(f, v.as_ref(), &mut found);
            let class_based = matches!(f.as_str(), "inheritPaths" | "specializes");
            for h in &found {
                // openusd anchors an empty inherit or specialize target at
                // the prim itself and recurses on it without end (fuzzing,
                // `fuzz/regressions/usd/usdc-inherit-empty-path-stack-overflow.usdc`)
                if h.path.is_empty() && class_based {
                    return Err(format!("{}: {f} holds an empty path", head(p.as_str())));
                }
                if h.path.is_empty() && h.asset.is_none() {
                    continue;
                }
                if !h.path.is_empty() {
                    path_terminates(&h.path, max_steps)?;
                }
                if !h.arc || !matches!(ty, Some(SpecType::Prim | SpecType::Variant)) {
                    continue;
                }
                if h.path.is_property_path() {
                    return Err(format!(
                        "{}: {f} targets {}, a property, not a prim",
                        head(p.as_str()),
                        head(h.path.as_str())
                    ));
                }
                let internal = h
                    .asset
                    .as_deref()
                    .is_none_or(|a| a.is_empty() || is_self(a));
                if !internal {
                    *external.entry(p.clone()).or_default() += 1;
                    continue;
                }
                let target = if h.path.is_empty() {
                    match default_prim
                        .as_deref()
                        .map(|d| sdf::Path::new(&format!("/{d}")))
                    {
                        Some(Ok(t)) => t,
                        _ => continue,
                    }
                } else {
                    p.prim_path().make_absolute(&h.path).prim_path()
                };
                path_terminates(&target, max_steps)?;
                if class_based {
                    class_arcs
                        .entry(p.clone())
                        .or_default()
                        .push(p.make_absolute(&h.path));
                }
                arcs.entry(p.clone()).or_default().push(target);
            }
        }
    }
    class_chains(&class_arcs, &children, max_depth, max_nodes)?;
    simulate(&children, &variants, &arcs, &external, max_depth, max_nodes)
}

/// openusd 0.6 pre-caches a prim's inherit and specialize targets
/// recursively (`pcp::index_cache::precache_inherit_targets`): for a target
/// `T` it reads the arcs authored on `T`'s parent and on `T` itself, and
/// recurses into each of their targets, with no record of where it has
/// been. A cycle (`/A` inherits `/B`, `/B` inherits `/A`), an inherit of a
/// descendant, or a target anchored at the prim itself recurses until the
/// stack overflows (fuzzing found two: a property of the prim's own,
/// refused as not a prim above, and an empty path). This walks the same recursion on the
/// layer's own arcs from every prim, and refuses a chain deeper than
/// `max_depth` or more than `16 max_nodes` steps in all.
fn class_chains(
    class_arcs: &HashMap<sdf::Path, Vec<sdf::Path>>,
    children: &HashMap<sdf::Path, Vec<sdf::Path>>,
    max_depth: usize,
    max_nodes: u64,
) -> R<()> {
    if class_arcs.is_empty() {
        return Ok(());
    }
    let budget = max_nodes.saturating_mul(16);
    let mut steps: u64 = 0;
    let mut stack: Vec<(sdf::Path, usize)> = Vec::new();
    for start in children.values().flatten() {
        stack.push((start.clone(), 0));
        while let Some((t, depth)) = stack.pop() {
            steps += 1;
            if depth > max_depth || steps > budget {
                return Err(format!(
                    "composition: inherits or specializes from {} form a cycle or a chain \
                     deeper than {max_depth} (openusd would recurse without end)",
                    head(start.as_str())
                ));
            }
            let Some(parent) = t.parent() else {
                continue;
            };
            for site in [&parent, &t] {
                for target in class_arcs.get(site).into_iter().flatten() {
                    stack.push((target.clone(), depth + 1));
                }
            }
        }
    }
    Ok(())
}

/// The children lists a stage walks to find prims, properties and variant
/// sets must name valid elements: a quoted `def Xform ""` put `""` into the
/// root's `primChildren`, openusd composed a prim whose path is the root's
/// own, and `Prim::is_defined`'s ancestor walk never ended (fuzzing,
/// `fuzz/regressions/usd/usda-empty-prim-name-hang.usda`).
fn child_names(data: &dyn AbstractData, p: &sdf::Path, fields: &[String]) -> R<()> {
    const LISTS: [(&str, bool, &str); 3] = [
        ("primChildren", false, "prim"),
        ("propertyChildren", true, "property"),
        ("variantSetChildren", false, "variant set"),
    ];
    for (field, colons, what) in LISTS {
        if !fields.iter().any(|f| f == field) {
            continue;
        }
        let Ok(Some(v)) = data.try_field(p, field) else {
            continue;
        };
        let names: Vec<&str> = match v.as_ref() {
            Value::TokenVec(t) => t.iter().map(|t| t.as_str()).collect(),
            Value::StringVec(s) => s.iter().map(String::as_str).collect(),
            _ => continue,
        };
        if let Some(bad) = names.iter().find(|n| !super::usdc::ident(n, colons)) {
            return Err(format!(
                "{}: {field} holds {:?}, not a valid {what} name",
                head(p.as_str()),
                head(bad)
            ));
        }
    }
    Ok(())
}

/// The ops `xformOpOrder` names are attributes the loader reads: each must
/// be a property name (`!invert!` and `!resetXformStack!` aside), else the
/// path it makes cannot be walked ([`super::property_name`]).
fn xform_op_names(data: &dyn AbstractData, p: &sdf::Path) -> R<()> {
    let Ok(Some(v)) = data.try_field(p, "default") else {
        return Ok(());
    };
    let names: Vec<&str> = match v.as_ref() {
        Value::TokenVec(t) => t.iter().map(|t| t.as_str()).collect(),
        Value::StringVec(s) => s.iter().map(String::as_str).collect(),
        _ => return Ok(()),
    };
    for n in names {
        if n == "!resetXformStack!" {
            continue;
        }
        let n = n.strip_prefix("!invert!").unwrap_or(n);
        super::property_name(n).map_err(|e| format!("{}: xformOpOrder: {e}", head(p.as_str())))?;
    }
    Ok(())
}

/// The namespace composition walk of [`check`]'s module docs.
fn simulate(
    children: &HashMap<sdf::Path, Vec<sdf::Path>>,
    variants: &HashMap<sdf::Path, Vec<sdf::Path>>,
    arcs: &HashMap<sdf::Path, Vec<sdf::Path>>,
    external: &HashMap<sdf::Path, u64>,
    max_depth: usize,
    max_nodes: u64,
) -> R<Estimate> {
    let mut est = Estimate::default();
    // depth-first: (depth, the sites of one composed prim)
    let mut stack: Vec<(usize, Vec<sdf::Path>)> = vec![(0, vec![sdf::Path::abs_root()])];
    let mut kids: Vec<(String, Vec<sdf::Path>)> = Vec::new();
    let mut index: HashMap<String, usize> = HashMap::new();
    while let Some((depth, sites)) = stack.pop() {
        kids.clear();
        index.clear();
        for s in &sites {
            for c in children.get(s).into_iter().flatten() {
                let name = c.name().unwrap_or_default().to_string();
                let k = *index.entry(name.clone()).or_insert_with(|| {
                    kids.push((name, Vec::new()));
                    kids.len() - 1
                });
                kids[k].1.push(c.clone());
            }
        }
        if !kids.is_empty() && depth >= max_depth {
            return Err(format!(
                "composition: the composed namespace is deeper than {max_depth} levels"
            ));
        }
        for (_, roots) in kids.drain(..) {
            let closed = close(roots, variants, arcs);
            est.prims += 1;
            let ext: u64 = closed.iter().filter_map(|s| external.get(s)).sum();
            est.nodes = est
                .nodes
                .saturating_add(closed.len() as u64)
                .saturating_add(ext);
            if est.nodes > max_nodes {
                return Err(format!(
                    "composition: more than {max_nodes} prim-index nodes ({} prims so far): the layer's references, payloads, inherits or specializes fan out too far",
                    est.prims
                ));
            }
            stack.push((depth + 1, closed));
        }
    }
    Ok(est)
}

/// `sites` with, transitively, their variants and internal arc targets
/// (each once; an arc to an ancestor-or-self of the site is a cycle pcp
/// drops).
fn close(
    sites: Vec<sdf::Path>,
    variants: &HashMap<sdf::Path, Vec<sdf::Path>>,
    arcs: &HashMap<sdf::Path, Vec<sdf::Path>>,
) -> Vec<sdf::Path> {
    let mut seen: HashSet<sdf::Path> = HashSet::new();
    let mut out = Vec::new();
    let mut work = sites;
    while let Some(s) = work.pop() {
        if !seen.insert(s.clone()) {
            continue;
        }
        if let Some(v) = variants.get(&s) {
            work.extend(v.iter().cloned());
        }
        if let Some(t) = arcs.get(&s) {
            work.extend(t.iter().filter(|t| !s.has_prefix(t)).cloned());
        }
        out.push(s);
    }
    out
}
