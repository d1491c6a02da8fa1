//! The in-process checks (`fragtex_render::scene::guard`): files written by
//! Pixar's usd-core pass; crafted bytes, broken paths, deep nesting and
//! fan-out are refused, each with a message naming what is wrong, before
//! openusd reads the layer.

use std::path::{Path, PathBuf};

use fragtex_render::scene::guard::{self, Format, Limits};

fn fuzz_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../fuzz")
}

fn check(bytes: &[u8], format: Format) -> Result<guard::Verdict, String> {
    guard::check_layer(bytes, format, &Limits::default(), &|_| false)
}

fn u64_at(d: &[u8], p: usize) -> u64 {
    u64::from_le_bytes(d[p..p + 8].try_into().unwrap())
}

/// Start of a crate file's section `name`.
fn section(d: &[u8], name: &str) -> usize {
    let toc = u64_at(d, 16) as usize;
    let n = u64_at(d, toc) as usize;
    (0..n)
        .map(|i| toc + 8 + 32 * i)
        .find(|&o| d[o..o + 16].split(|b| *b == 0).next() == Some(name.as_bytes()))
        .map(|o| u64_at(d, o + 16) as usize)
        .unwrap_or_else(|| panic!("no section {name}"))
}

/// An edit of a file's bytes.
type Patch<'a> = dyn Fn(&mut Vec<u8>) + 'a;

fn seed(name: &str) -> Vec<u8> {
    std::fs::read(fuzz_dir().join("corpus/usd").join(name)).unwrap()
}

#[test]
fn files_usd_core_wrote_pass_and_load() {
    let dirs = [
        fuzz_dir().join("corpus/usd"),
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/scenes"),
    ];
    let mut n = 0;
    for d in dirs {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            let Some(ext) = p.extension().and_then(|e| e.to_str()) else {
                continue;
            };
            if !["usda", "usdc", "usdz"].contains(&ext) {
                continue;
            }
            let bytes = std::fs::read(&p).unwrap();
            let name = p.display().to_string();
            let v = check(&bytes, guard::registry_format(&name, &bytes))
                .unwrap_or_else(|e| panic!("{name}: {e}"));
            assert!(ext == "usdz" || v.composed.prims > 0, "{name}: {v:?}");
            n += 1;
        }
    }
    assert!(n >= 15, "{n} files");
}

#[test]
fn text_and_crate_forms_compose_alike() {
    for name in ["objects", "lit", "horizon", "arcs"] {
        let a = check(&seed(&format!("{name}.usda")), Format::Text).unwrap();
        let c = check(&seed(&format!("{name}.usdc")), Format::Crate).unwrap();
        assert_eq!(a, c, "{name}");
    }
    // arcs.usda: two references to /Proto, an inherit, two variants
    let v = check(&seed("arcs.usda"), Format::Text).unwrap();
    assert!(v.composed.nodes > v.composed.prims, "{v:?}");
}

/// Each crate patch gives the error naming the table or value at fault.
#[test]
fn crafted_crate_bytes_are_refused_by_name() {
    let orig = seed("objects.usdc");
    check(&orig, Format::Crate).unwrap();
    let patched = |f: &dyn Fn(&mut Vec<u8>)| {
        let mut d = orig.clone();
        f(&mut d);
        check(&d, Format::Crate).expect_err("patched crate file")
    };
    let strings = section(&orig, "STRINGS");
    let fieldsets = section(&orig, "FIELDSETS");
    let paths = section(&orig, "PATHS");
    let tokens = section(&orig, "TOKENS");
    let cases: [(&str, &Patch<'_>, &str); 8] = [
        (
            "FIELDSETS count",
            &|d| d[fieldsets..fieldsets + 8].copy_from_slice(&(1u64 << 50).to_le_bytes()),
            "FIELDSETS",
        ),
        (
            "STRINGS count 2^27",
            &|d| d[strings..strings + 8].copy_from_slice(&(1u64 << 27).to_le_bytes()),
            "STRINGS",
        ),
        (
            "PATHS path count",
            &|d| d[paths..paths + 8].copy_from_slice(&(1u64 << 40).to_le_bytes()),
            "PATHS",
        ),
        ("LZ4 chunk byte", &|d| d[tokens + 24] = 3, "chunked LZ4"),
        (
            "TOKENS compressed size",
            &|d| d[tokens + 16..tokens + 24].copy_from_slice(&u64::MAX.to_le_bytes()),
            "does not fit its section",
        ),
        (
            "TOC past the end",
            &|d| {
                let n = d.len() as u64;
                d[16..24].copy_from_slice(&(n + 1).to_le_bytes())
            },
            "run past the end of the file",
        ),
        ("version 0.3", &|d| d[9] = 3, "older than 0.4.0"),
        (
            "truncated",
            &|d| d.truncate(d.len() * 2 / 3),
            "past the end",
        ),
    ];
    for (what, f, want) in cases {
        let e = patched(f);
        assert!(e.contains(want), "{what}: {e}");
    }
}

#[test]
fn deflated_package_entries_are_refused() {
    use std::io::Write;
    let layer = seed("objects.usdc");
    let mut buf = std::io::Cursor::new(Vec::new());
    {
        let mut z = zip::ZipWriter::new(&mut buf);
        let o = zip::write::SimpleFileOptions::default()
            .compression_method(zip::CompressionMethod::Deflated);
        z.start_file("layer.usdc", o).unwrap();
        z.write_all(&layer).unwrap();
        z.finish().unwrap();
    }
    let e = check(buf.get_ref(), Format::Package).unwrap_err();
    assert!(e.contains("must be stored uncompressed"), "{e}");
    // the same entry stored passes
    let mut buf = std::io::Cursor::new(Vec::new());
    {
        let mut z = zip::ZipWriter::new(&mut buf);
        let o = zip::write::SimpleFileOptions::default()
            .compression_method(zip::CompressionMethod::Stored);
        z.start_file("layer.usdc", o).unwrap();
        z.write_all(&layer).unwrap();
        z.finish().unwrap();
    }
    check(buf.get_ref(), Format::Package).unwrap();
    // a package's layer is checked as a layer
    let mut bad = layer.clone();
    let fs = section(&bad, "FIELDSETS");
    bad[fs..fs + 8].copy_from_slice(&(1u64 << 50).to_le_bytes());
    let mut buf = std::io::Cursor::new(Vec::new());
    {
        let mut z = zip::ZipWriter::new(&mut buf);
        let o = zip::write::SimpleFileOptions::default()
            .compression_method(zip::CompressionMethod::Stored);
        z.start_file("layer.usdc", o).unwrap();
        z.write_all(&bad).unwrap();
        z.finish().unwrap();
    }
    let e = check(buf.get_ref(), Format::Package).unwrap_err();
    assert!(e.contains("layer.usdc: FIELDSETS"), "{e}");
}

/// Every hostile regression input is refused by the checks, with the
/// defaults, before openusd reads it.
#[test]
fn hostile_regressions_are_refused() {
    let want = [
        ("usda-brace-reference-hang.usda", "not a valid USD path"),
        (
            "usda-brace-target-stack-overflow.usda",
            "not a valid USD path",
        ),
        ("usda-self-parent-path-hang.usda", "not a valid USD path"),
        (
            "usda-variant-brace-target-stack-overflow.usda",
            "not a valid USD path",
        ),
        ("usda-deep-dictionary-1000.usda", "nest deeper than"),
        ("usda-reference-fan-out-bomb.usda", "prim-index nodes"),
        ("usdc-dict-backward-offset-hang.usdc", "dictionary"),
        (
            "usdc-reference-dict-backward-offset-hang.usdc",
            "dictionary",
        ),
        ("usdc-huge-decompressed-size.usdc", "FIELDSETS"),
        ("usdc-reader-index-panic.usdc", "FIELDSETS"),
        ("usdz-deflate-bomb.usdz", "must be stored uncompressed"),
        ("usda-xform-op-token-hang.usda", "xformOpOrder: \"xformO"),
        (
            "usda-empty-prim-name-hang.usda",
            "primChildren holds \"\", not a valid prim name",
        ),
        (
            "usda-inherit-own-property-stack-overflow.usda",
            "a property, not a prim",
        ),
        (
            "usdc-inherit-empty-path-stack-overflow.usdc",
            "a spec has an empty path",
        ),
    ];
    let dir = fuzz_dir().join("regressions/usd");
    let mut files: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| !n.starts_with('.'))
        .collect();
    files.sort();
    let mut listed: Vec<&str> = want.iter().map(|w| w.0).collect();
    listed.sort();
    assert_eq!(
        files, listed,
        "every regression input has its expected error here"
    );
    for (name, msg) in want {
        let bytes = std::fs::read(dir.join(name)).unwrap();
        let e = check(&bytes, guard::registry_format(name, &bytes)).expect_err(name);
        assert!(e.contains(msg), "{name}: {e}");
        let e = fragtex_render::scene::usd::load(&dir.join(name)).expect_err(name);
        assert!(e.contains("refused before reading"), "{name}: {e}");
    }
}

/// 20,000 nested dictionaries (380 KB) overflowed openusd's parser stack;
/// the nesting check refuses them from the tokens alone.
#[test]
fn deep_nesting_is_refused_before_parsing() {
    let deep = |n: usize| {
        format!(
            "#usda 1.0\n(\n    customLayerData = {{\n{}{}    }}\n)\ndef Xform \"World\" {{ def Camera \"Cam\" {{}} }}\n",
            "dictionary a = {\n".repeat(n),
            "}\n".repeat(n)
        )
    };
    let e = check(deep(20_000).as_bytes(), Format::Text).unwrap_err();
    assert!(e.contains("nest deeper than 320"), "{e}");
    check(deep(300).as_bytes(), Format::Text).unwrap();
    // brackets inside strings, asset paths and comments do not count
    let quoted = format!(
        "#usda 1.0\n(\n    doc = \"{}\"\n    customLayerData = {{ string s = '{}' }}\n)\n# {}\ndef Xform \"W\" {{}}\n",
        "{".repeat(1000),
        "[".repeat(1000),
        "(".repeat(1000)
    );
    check(quoted.as_bytes(), Format::Text).unwrap();
    // namespace depth: 300 nested prims (nesting 301) pass the nesting but
    // not the depth bound
    let prims = format!(
        "#usda 1.0\n{}{}",
        "def Xform \"p\" {\n".repeat(300),
        "}\n".repeat(300)
    );
    let e = check(prims.as_bytes(), Format::Text).unwrap_err();
    assert!(e.contains("elements") || e.contains("deeper"), "{e}");
}

fn laughs(levels: usize) -> String {
    let mut s = String::from("#usda 1.0\ndef Xform \"L0\" { def Sphere \"s\" {} }\n");
    for l in 1..=levels {
        s += &format!("def Xform \"L{l}\"\n{{\n");
        for c in 0..10 {
            s += &format!(
                "    def Xform \"c{c}\" (prepend references = </L{}>) {{}}\n",
                l - 1
            );
        }
        s += "}\n";
    }
    s
}

/// Nested internal references fan out tenfold per level: the estimate
/// follows, and the bound refuses the layer before composing it.
/// openusd pre-caches inherit and specialize targets recursively with no
/// record of where it has been: a cycle, an empty target, or a property of
/// the prim's own overflows its stack. Each is refused; an ordinary class
/// inherited by many prims, and a chain of classes, are not.
#[test]
fn inherit_cycles_and_self_targets_are_refused() {
    let layer = |body: &str| format!("#usda 1.0\n{body}\n");
    let refused = [
        (
            r#"class "A" (inherits = </B>) {}
class "B" (inherits = </A>) {}"#,
            "form a cycle",
        ),
        (
            r#"def Xform "P" (specializes = </P/C>) { def Xform "C" {} }"#,
            "form a cycle",
        ),
        (
            r#"def Xform "P" (inherits = <.radius>) {}"#,
            "a property, not a prim",
        ),
    ];
    for (body, want) in refused {
        let e = check(layer(body).as_bytes(), Format::Text).expect_err(body);
        assert!(e.contains(want), "{body}: {e}");
    }
    let mut ok = String::from("class \"_C0\" {}\n");
    for i in 1..50 {
        ok.push_str(&format!(
            "class \"_C{i}\" (inherits = </_C{}>) {{}}\n",
            i - 1
        ));
    }
    for i in 0..500 {
        ok.push_str(&format!("def Xform \"X{i}\" (inherits = </_C49>) {{}}\n"));
    }
    check(layer(&ok).as_bytes(), Format::Text).unwrap();
}

#[test]
fn fan_out_is_estimated_and_bounded() {
    let n3 = check(laughs(3).as_bytes(), Format::Text).unwrap().composed;
    let n4 = check(laughs(4).as_bytes(), Format::Text).unwrap().composed;
    assert!(n4.nodes > 9 * n3.nodes, "{n3:?} {n4:?}");
    let small = Limits {
        max_nodes: n3.nodes,
        ..Limits::default()
    };
    guard::check_layer(laughs(3).as_bytes(), Format::Text, &small, &|_| false).unwrap();
    let e = guard::check_layer(laughs(4).as_bytes(), Format::Text, &small, &|_| false).unwrap_err();
    assert!(e.contains("prim-index nodes"), "{e}");
    // the default bound refuses 6 levels (10^6 prims) in about a second
    let t = std::time::Instant::now();
    let e = check(laughs(6).as_bytes(), Format::Text).unwrap_err();
    assert!(e.contains("prim-index nodes"), "{e}");
    eprintln!("laughs(6) refused in {:.2} s", t.elapsed().as_secs_f64());
    // an arc to an ancestor is a cycle pcp drops, not a fan-out
    let cycle = "#usda 1.0\ndef Xform \"A\" { def Xform \"b\" (prepend references = </A>) {} }\n";
    check(cycle.as_bytes(), Format::Text).unwrap();
}

/// The fuzzing input whose prims reference their own ancestors
/// (`/L1/c7` references `</L1>`) inside a reference fan-out, reported as a
/// timeout by a niced fuzzer (docs/fuzzing.md) but a legitimate file:
/// openusd drops those arcs as cycles, as the simulation does, so the
/// estimate is the prims openusd composes, and the file loads. (Not in
/// `fuzz/regressions/usd/`, whose inputs must all be refused.)
#[test]
fn ancestor_references_are_estimated_as_openusd_composes_them() {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/ancestor-reference-fan-out-3314-nodes.usda");
    let est = check(&std::fs::read(&p).unwrap(), Format::Text)
        .unwrap()
        .composed;
    assert_eq!((est.prims, est.nodes), (1739, 3314), "{est:?}");
    let g = guard::Guard::open(p.to_str().unwrap(), &Limits::default()).unwrap();
    let mut composed = 0u64;
    g.stage
        .traverse(openusd::usd::PrimPredicate::ALL, |_| composed += 1)
        .unwrap();
    assert_eq!(composed, est.prims);
    let scene = fragtex_render::scene::usd::load(&p).unwrap();
    assert!(!scene.prims.is_empty());
}

#[test]
fn path_elements_that_loop_are_refused() {
    use fragtex_render::scene::guard::composition::path_terminates;
    use openusd::sdf::Path as P;
    for good in [
        "/A/B",
        "/A{v=x}B.c:d",
        "/A.rel",
        "/",
        "../X",
        "../../X/Y.z",
        ".",
        ".outputs:rgb",
        "A/B",
        "/A{v=}",
        "/A{v=x}{w=y-z}B{u=1}C",
        "/A.rel[/B/C.d].e",
    ] {
        path_terminates(&P::new(good).unwrap(), 512).unwrap_or_else(|e| panic!("{good}: {e}"));
    }
    // `/W{..}Aorld/M}` has a shortening parent() chain; stripped of its
    // variant selection it is its own parent (fuzzing's stack overflow,
    // fuzz/regressions/usd/usda-variant-brace-target-stack-overflow.usda)
    for bad in [
        "/A/M}",
        "/Foo}",
        "/A.b}",
        "/W/World{size=big}Aorld/M}",
        "/A{v}",
        "/A//B",
        "/A.b.c",
        "/A.rel[B]",
        "/A B",
    ] {
        let e = path_terminates(&P::new(bad).unwrap(), 512).unwrap_err();
        assert!(e.contains("not a valid USD path"), "{bad}: {e}");
    }
    let long = format!("/{}", vec!["a"; 600].join("/"));
    assert!(path_terminates(&P::new(&long).unwrap(), 512).is_err());
    use fragtex_render::scene::guard::usdc::element_ok;
    for (t, prop) in [
        ("World", false),
        ("{v=x}", false),
        ("xformOp:translate", true),
        ("_a1", false),
    ] {
        assert!(element_ok(t, prop), "{t}");
    }
    for (t, prop) in [
        ("M}", false),
        ("{v}", false),
        ("a b", false),
        ("a::b", true),
        ("1a", false),
        ("", false),
    ] {
        assert!(!element_ok(t, prop), "{t}");
    }
}

/// A FIFO or device as a layer would block the loader forever: refused.
#[test]
fn non_regular_files_are_refused() {
    let e = guard::read_file(Path::new("/dev/zero"), 1 << 20).unwrap_err();
    assert!(e.contains("not a regular file"), "{e}");
    let dir = std::env::temp_dir().join(format!("fragtex-guard-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let big = dir.join("big.usda");
    std::fs::write(&big, vec![b' '; 4096]).unwrap();
    let e = guard::read_file(&big, 1024).unwrap_err();
    assert!(e.contains("more than the 1024"), "{e}");
    // a sublayer that is a FIFO (opening it would block until a writer
    // comes): the load fails naming it
    let fifo = dir.join("pipe.usda");
    let c = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
    // SAFETY: a NUL-terminated path.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
    let scene = dir.join("scene.usda");
    std::fs::write(
        &scene,
        "#usda 1.0\n(\n    subLayers = [@./pipe.usda@]\n)\ndef Camera \"Cam\" {}\n",
    )
    .unwrap();
    let e = fragtex_render::scene::usd::load(&scene).unwrap_err();
    assert!(
        e.contains("pipe.usda") && e.contains("not a regular file"),
        "{e}"
    );
    let e = fragtex_render::scene::usd::load(&fifo).unwrap_err();
    assert!(e.contains("not a regular file"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}
