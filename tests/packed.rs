//! Packed texture files: lookups on a packed texture (mapped or read)
//! equal the in-memory texture's bit for bit, tables included; version 1
//! files still open; and every kind of damaged or crafted file, of either
//! version, is an error, never a panic.

mod common;

use std::path::Path;

use common::{grey, photo};
use fragtex::packed::{self, Encoding, HEADER_SIZE};
use fragtex::texture::tree::{Node, Source};
use fragtex::yardstick::reference::SplitMix;
use fragtex::{
    Error, FilterOptions, Magnification, Mode, Quad, Texture, Tree, Wrap, build_vector_tree,
    filter_footprint,
};

/// A fresh directory for one test, removed when it ends.
fn scratch() -> tempfile::TempDir {
    tempfile::Builder::new()
        .prefix("fragtex-packed-")
        .tempdir()
        .unwrap()
}

/// A version-1 file of `tree` (its records).
fn bytes_of(tree: &Tree) -> Vec<u8> {
    let mut v = Vec::new();
    packed::write_v1(tree, Encoding::Linear, &mut v).unwrap();
    v
}

/// The packed file the writer writes of `texture` (version 3).
fn packed_bytes(texture: &Texture) -> Vec<u8> {
    let mut v = Vec::new();
    packed::write(texture, Encoding::Linear, &mut v).unwrap();
    v
}

fn trees() -> Vec<(&'static str, Texture)> {
    let rgba = {
        let px: Vec<f32> = (0..19 * 11 * 4)
            .map(|i| ((i * 37) % 64) as f32 / 63.0)
            .collect();
        fragtex::build_texture(
            &fragtex::Texels::from_f32(&px, 19, 11, 4, 19 * 4).unwrap(),
            None,
        )
        .unwrap()
    };
    vec![
        ("photo 61x47", photo(61, 47)),
        ("rgba 19x11", rgba),
        ("one texel", grey(1, 1, |_, _| 0.25)),
        ("uniform", grey(64, 64, |_, _| 0.5)),
        ("column 1x9", grey(1, 9, |_, y| y as f32 / 8.0)),
        (
            "vector depth 7",
            Texture::new(
                build_vector_tree(
                    &fragtex::VectorTexture::checker(4, [1.0, 0.0, 0.0, 0.5], [0.0; 4], 2)
                        .with_polygon(&[[0.1, 0.2], [0.9, 0.35], [0.3, 0.8]], [0.2, 0.0, 0.0, 1.0]),
                    7,
                    None,
                )
                .unwrap(),
            ),
        ),
    ]
}

fn random_quad(rng: &mut SplitMix) -> Quad {
    let c = [rng.next_f64() * 4.0 - 2.0, rng.next_f64() * 4.0 - 2.0];
    let size = (rng.next_f64() * 12.0 - 10.0).exp2();
    let mut q = [[0.0; 2]; 4];
    for (i, p) in q.iter_mut().enumerate() {
        let a = std::f64::consts::FRAC_PI_2 * i as f64 + rng.next_f64() * 0.8;
        let r = size * (0.3 + rng.next_f64());
        *p = [c[0] + r * a.cos(), c[1] + 3.0 * r * a.sin()];
    }
    q
}

fn options(i: usize) -> FilterOptions {
    let wraps = [Wrap::Repeat, Wrap::Clamp, Wrap::Mirror, Wrap::Black];
    FilterOptions {
        wrap: [wraps[i % 4], wraps[(i / 4) % 4]],
        mode: if i.is_multiple_of(5) {
            Mode::Strips
        } else {
            Mode::Adaptive
        },
        magnification: if i.is_multiple_of(3) {
            Magnification::Bilinear
        } else {
            Magnification::Box
        },
        ..FilterOptions::default()
    }
}

fn same_lookups(a: &Texture, b: &Texture, what: &str) {
    let mut rng = SplitMix(7);
    for i in 0..400 {
        let q = random_quad(&mut rng);
        let o = options(i);
        let x = filter_footprint(&q, a, 0.05, &o).unwrap();
        let y = filter_footprint(&q, b, 0.05, &o).unwrap();
        assert_eq!(
            x.colour.map(f32::to_bits),
            y.colour.map(f32::to_bits),
            "{what}: quad {q:?}"
        );
        assert_eq!(x, y, "{what}");
    }
    let (a, b) = (a.tree(), b.tree());
    for y in 0..a.height() {
        for x in 0..a.width() {
            assert_eq!(a.cell(x, y), b.cell(x, y), "{what}: cell {x},{y}");
        }
    }
}

#[test]
fn packed_lookups_equal_in_memory_lookups_bit_for_bit() {
    let dir = scratch();
    for (name, texture) in trees() {
        let tree = texture.tree();
        let path = dir.path().join(format!("{}.ftree", name.replace(' ', "_")));
        packed::save(&texture, Encoding::Srgb, &path).unwrap();
        let (mapped, h) = packed::open_with_header(&path).unwrap();
        assert!(mapped.tree().is_mapped(), "{name}");
        assert_eq!(
            (h.channels, h.width, h.height, h.depth, h.source),
            (
                tree.channels(),
                tree.width(),
                tree.height(),
                tree.depth(),
                *tree.source()
            )
        );
        assert_eq!(h.encoding, Encoding::Srgb);
        assert_eq!(h.is_dense(), tree.is_dense(), "{name}");
        assert_eq!(h.has_tables(), texture.prefix_tables().is_some(), "{name}");
        assert_eq!(mapped.tree().node_count(), tree.node_count(), "{name}");
        assert_eq!(mapped.tree().records(), tree.records(), "{name}");
        assert_eq!(mapped.bytes(), texture.bytes(), "{name}");
        let (read, _) = packed::read(&path).unwrap();
        assert!(!read.tree().is_mapped());
        // load_texture dispatches on the extension
        let loaded = fragtex::load::load_texture(&path, &Default::default(), None).unwrap();
        assert!(loaded.tree().is_mapped());
        // the tables travel with the tree: the same paths, the same bits
        same_lookups(&texture, &mapped, name);
        same_lookups(&texture, &read, name);
        same_lookups(&texture, &loaded, name);
        // a mapped texture saves back to the same bytes
        let again = dir.path().join("again.ftree");
        packed::save(&mapped, Encoding::Srgb, &again).unwrap();
        assert_eq!(
            std::fs::read(&again).unwrap(),
            std::fs::read(&path).unwrap()
        );
        // version 1 files (records, no tables) still open, and look up as
        // the same tree without tables does
        let v1 = dir.path().join("v1.ftree");
        std::fs::write(&v1, bytes_of(tree)).unwrap();
        let (old, h1) = packed::open_with_header(&v1).unwrap();
        assert_eq!(h1.version_major, 1);
        assert!(old.prefix_tables().is_none() && !old.tree().is_dense());
        same_lookups(&Texture::new(tree.to_records().unwrap()), &old, name);
        drop((mapped, loaded, old));
        std::fs::remove_file(&path).unwrap();
        std::fs::remove_file(&again).unwrap();
        std::fs::remove_file(&v1).unwrap();
    }
}

fn expect_bad(bytes: &[u8], what: &str) -> String {
    match packed::from_bytes(bytes, Path::new("t.ftree")) {
        Ok(_) => panic!("{what}: accepted"),
        Err(Error::Decode { reason, .. }) => {
            assert!(
                !reason.is_empty() && !reason.contains('\n'),
                "{what}: {reason:?}"
            );
            reason
        }
        Err(e) => panic!("{what}: wrong error kind {e}"),
    }
}

#[test]
fn truncation_at_every_offset_is_an_error() {
    let tree = photo(13, 9);
    let b = bytes_of(tree.tree());
    for len in 0..b.len() {
        expect_bad(&b[..len], &format!("truncated to {len}"));
    }
    // also through the file loader, at a sample of lengths
    let dir = scratch();
    let path = dir.path().join("trunc.ftree");
    for len in [0, 1, 7, 8, 63, 64, 65, b.len() / 2, b.len() - 1] {
        std::fs::write(&path, &b[..len]).unwrap();
        assert!(
            matches!(packed::open(&path), Err(Error::Decode { .. })),
            "len {len}"
        );
    }
    // trailing garbage
    let mut long = b.clone();
    long.extend_from_slice(&[0; 8]);
    expect_bad(&long, "trailing bytes");
    std::fs::remove_file(&path).unwrap();
    assert!(matches!(
        packed::open(&dir.path().join("missing.ftree")),
        Err(Error::Io { .. })
    ));
}

#[test]
fn every_flipped_bit_is_caught() {
    let b = bytes_of(photo(9, 7).tree());
    for i in 0..b.len() {
        for bit in [0, 3, 7] {
            let mut c = b.clone();
            c[i] ^= 1 << bit;
            expect_bad(&c, &format!("byte {i} bit {bit}"));
        }
    }
}

/// Rewrite both checksums so a crafted file reaches the structural checks.
fn reseal(b: &mut [u8]) {
    let crc = crc32fast::hash(&b[HEADER_SIZE..]);
    b[48..52].copy_from_slice(&crc.to_le_bytes());
    let crc = crc32fast::hash(&b[..60]);
    b[60..64].copy_from_slice(&crc.to_le_bytes());
}

fn put_u32(b: &mut [u8], at: usize, v: u32) {
    b[at..at + 4].copy_from_slice(&v.to_le_bytes());
}

/// Crafted files: checksums valid, content wrong.
#[test]
fn crafted_files_are_rejected_with_reasons() {
    let tree = grey(4, 4, |x, y| (x + 4 * y) as f32 / 15.0);
    let good = bytes_of(tree.tree());
    assert!(packed::from_bytes(&good, Path::new("g")).is_ok());
    let rs = 8; // grey: child index + one float
    let node = |i: usize| HEADER_SIZE + i * rs;
    let craft = |f: &dyn Fn(&mut Vec<u8>)| {
        let mut b = good.clone();
        f(&mut b);
        reseal(&mut b);
        b
    };
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        ("magic", craft(&|b| b[0] = b'X'), "magic"),
        ("version", craft(&|b| b[8] = 4), "version"),
        ("node offset", craft(&|b| put_u32(b, 12, 128)), "node array"),
        ("channels 0", craft(&|b| b[16] = 0), "channels"),
        ("channels 5", craft(&|b| b[16] = 5), "channels"),
        ("channels 2, size of 1", craft(&|b| b[16] = 2), "alpha"),
        ("depth", craft(&|b| b[17] = 3), "depth"),
        ("source", craft(&|b| b[18] = 9), "source"),
        (
            "vector non-square",
            craft(&|b| {
                b[18] = 1;
                put_u32(b, 20, 3);
            }),
            "vector",
        ),
        ("encoding", craft(&|b| b[19] = 9), "encoding"),
        ("width 0", craft(&|b| put_u32(b, 20, 0)), "grid"),
        ("width huge", craft(&|b| put_u32(b, 20, u32::MAX)), "grid"),
        ("flags", craft(&|b| put_u32(b, 28, 0x10)), "flags"),
        ("alpha flag", craft(&|b| put_u32(b, 28, 1)), "alpha"),
        ("record size", craft(&|b| put_u32(b, 32, 12)), "record size"),
        ("reserved", craft(&|b| b[37] = 1), "reserved"),
        (
            "huge node count",
            craft(&|b| b[40..48].copy_from_slice(&u64::from(u32::MAX).to_le_bytes())),
            "header implies",
        ),
        (
            "count beyond u32",
            craft(&|b| b[40..48].copy_from_slice(&(1u64 << 40).to_le_bytes())),
            "node count",
        ),
        (
            "zero nodes",
            craft(&|b| b[40..48].copy_from_slice(&0u64.to_le_bytes())),
            "node count",
        ),
        // structure
        (
            "child out of range",
            craft(&|b| put_u32(b, node(0), 1000)),
            "children",
        ),
        (
            "child is self (cycle)",
            craft(&|b| put_u32(b, node(1), 1)),
            "children",
        ),
        (
            "child points back to the root block (cycle)",
            craft(&|b| put_u32(b, node(2), 1)),
            "children",
        ),
        (
            "two parents share a block",
            craft(&|b| put_u32(b, node(2), 5)),
            "children",
        ),
        (
            "blocks out of order",
            craft(&|b| {
                let (c1, c2) = (
                    u32::from_le_bytes(b[node(1)..node(1) + 4].try_into().unwrap()),
                    u32::from_le_bytes(b[node(2)..node(2) + 4].try_into().unwrap()),
                );
                put_u32(b, node(1), c2);
                put_u32(b, node(2), c1);
            }),
            "children",
        ),
        (
            "one-cell node with children",
            craft(&|b| put_u32(b, node(5), 1)),
            "one cell",
        ),
        (
            "leaf made of a mixed node",
            craft(&|b| put_u32(b, node(4), 0)),
            "nodes stored",
        ),
        (
            "NaN mean",
            craft(&|b| b[node(3) + 4..node(3) + 8].copy_from_slice(&f32::NAN.to_le_bytes())),
            "non-finite",
        ),
        (
            "infinite mean",
            craft(&|b| b[node(0) + 4..node(0) + 8].copy_from_slice(&f32::INFINITY.to_le_bytes())),
            "non-finite",
        ),
        (
            "extra node, count updated",
            craft(&|b| {
                b.extend_from_slice(&[0; 8]);
                let n = u64::from_le_bytes(b[40..48].try_into().unwrap()) + 1;
                b[40..48].copy_from_slice(&n.to_le_bytes());
            }),
            "nodes stored",
        ),
        (
            "missing node, count updated",
            craft(&|b| {
                b.truncate(b.len() - 8);
                let n = u64::from_le_bytes(b[40..48].try_into().unwrap()) - 1;
                b[40..48].copy_from_slice(&n.to_le_bytes());
            }),
            "children",
        ),
    ];
    for (what, bytes, want) in cases {
        let reason = expect_bad(&bytes, what);
        assert!(reason.contains(want), "{what}: {reason:?} lacks {want:?}");
    }
    // a one-cell node with children, made consistently: a 2x1 grid whose
    // first child (one cell) claims a block of its own
    let leaf = Node {
        mean: [0.5, 0.0, 0.0, 0.0],
        first_child: Node::LEAF,
    };
    let mut nodes = vec![Node {
        first_child: 1,
        ..leaf
    }];
    nodes.extend([
        Node {
            first_child: 5,
            ..leaf
        },
        leaf,
        leaf,
        leaf,
    ]);
    nodes.extend([leaf; 4]);
    let e = Tree::from_parts(1, 2, 1, nodes, Source::Raster).unwrap_err();
    assert!(e.to_string().contains("one cell"), "{e}");
}

/// Random damage with the checksums rewritten: whatever the loader
/// accepts must be a tree every lookup handles.
#[test]
fn random_resealed_damage_never_panics() {
    let good = bytes_of(photo(23, 17).tree());
    let mut rng = SplitMix(99);
    let mut accepted = 0;
    for _ in 0..3000 {
        let mut b = good.clone();
        for _ in 0..1 + rng.next_u64() % 4 {
            let i = HEADER_SIZE + (rng.next_u64() as usize) % (b.len() - HEADER_SIZE);
            b[i] = rng.next_u64() as u8;
        }
        reseal(&mut b);
        if let Ok((t, _)) = packed::from_bytes(&b, Path::new("r")) {
            accepted += 1;
            for _ in 0..4 {
                let q = random_quad(&mut rng);
                let _ = filter_footprint(&q, &t, 0.05, &FilterOptions::default()).unwrap();
            }
        }
    }
    // bytes of the means are accepted when finite: the test reaches lookups
    assert!(accepted > 100, "{accepted}");
}

// ---------------------------------------------------------------------------
// versions 2 and 3: sections (the writer writes 3; the `v2_` tests below
// are of this layout)

/// A small dense texture with tables (32 x 32 photo), and a record-layout
/// one with tables over its copied means.
fn v2_textures() -> Vec<(&'static str, Texture)> {
    let dense = photo(32, 32);
    assert!(dense.tree().is_dense() && dense.prefix_tables().is_some());
    let records =
        Texture::new(photo(9, 7).tree().to_records().unwrap()).with_prefix_tables(usize::MAX);
    assert!(records.prefix_tables().is_some());
    vec![("dense", dense), ("records with tables", records)]
}

#[test]
fn v2_truncation_and_flipped_bits_are_errors() {
    for (name, t) in v2_textures() {
        let b = packed_bytes(&t);
        assert!(packed::from_bytes(&b, Path::new("g")).is_ok(), "{name}");
        for len in 0..b.len() {
            expect_bad(&b[..len], &format!("{name}: truncated to {len}"));
        }
        let mut long = b.clone();
        long.extend_from_slice(&[0; 64]);
        expect_bad(&long, "trailing bytes");
        for i in 0..b.len() {
            for bit in [0, 5] {
                let mut c = b.clone();
                c[i] ^= 1 << bit;
                // padding between sections is covered by no checksum: a flip
                // there is harmless only if the reader also refuses it or
                // reads the same texture
                match packed::from_bytes(&c, Path::new("f")) {
                    Err(Error::Decode { .. }) => {}
                    Ok((u, _)) => {
                        panic!("{name}: byte {i} bit {bit} accepted ({} bytes)", u.bytes())
                    }
                    Err(e) => panic!("{name}: {e}"),
                }
            }
        }
    }
}

/// Rewrite every checksum of a version-2 file (sections, section table,
/// header) so crafted content reaches the content checks.
fn reseal_v2(b: &mut [u8]) {
    let n = (u32::from_le_bytes(b[32..36].try_into().unwrap()) as usize)
        .min((b.len() - HEADER_SIZE) / 32);
    for i in 0..n {
        let e = HEADER_SIZE + 32 * i;
        let off = u64::from_le_bytes(b[e + 8..e + 16].try_into().unwrap()) as usize;
        let len = u64::from_le_bytes(b[e + 16..e + 24].try_into().unwrap()) as usize;
        if off.checked_add(len).is_some_and(|end| end <= b.len()) {
            let crc = crc32fast::hash(&b[off..off + len]);
            b[e + 24..e + 28].copy_from_slice(&crc.to_le_bytes());
        }
    }
    let crc = crc32fast::hash(&b[HEADER_SIZE..HEADER_SIZE + 32 * n]);
    b[48..52].copy_from_slice(&crc.to_le_bytes());
    let crc = crc32fast::hash(&b[..60]);
    b[60..64].copy_from_slice(&crc.to_le_bytes());
}

/// Offset and length of section `i` (file order).
fn section(b: &[u8], i: usize) -> (usize, usize) {
    let e = HEADER_SIZE + 32 * i;
    (
        u64::from_le_bytes(b[e + 8..e + 16].try_into().unwrap()) as usize,
        u64::from_le_bytes(b[e + 16..e + 24].try_into().unwrap()) as usize,
    )
}

#[test]
fn v2_crafted_files_are_rejected_with_reasons() {
    let good = packed_bytes(&photo(32, 32));
    // sections: means, leaves, tables
    let (m, ml) = section(&good, 0);
    let (l, ll) = section(&good, 1);
    let (t, tl) = section(&good, 2);
    let craft = |f: &dyn Fn(&mut Vec<u8>)| {
        let mut b = good.clone();
        f(&mut b);
        reseal_v2(&mut b);
        b
    };
    let put_u64 = |b: &mut [u8], at: usize, v: u64| b[at..at + 8].copy_from_slice(&v.to_le_bytes());
    let put_f32 = |b: &mut [u8], at: usize, v: f32| b[at..at + 4].copy_from_slice(&v.to_le_bytes());
    let entry = |i: usize| HEADER_SIZE + 32 * i;
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        ("version 4", craft(&|b| b[8] = 4), "version"),
        // version 2 stored the checkpoints strip by strip: read that way,
        // this file's blocks are wrong values
        (
            "labelled version 2",
            craft(&|b| b[8] = 2),
            "tables disagree",
        ),
        ("unknown flag", craft(&|b| put_u32(b, 28, 0x10)), "flags"),
        ("dense vector", craft(&|b| b[18] = 1), "vector"),
        ("file length", craft(&|b| put_u64(b, 40, 12)), "header says"),
        ("no sections", craft(&|b| put_u32(b, 32, 0)), "sections"),
        (
            "too many sections",
            craft(&|b| put_u32(b, 32, 99)),
            "sections",
        ),
        ("unknown kind", craft(&|b| put_u32(b, entry(0), 42)), "kind"),
        ("two means", craft(&|b| put_u32(b, entry(1), 2)), "two"),
        (
            "unaligned",
            craft(&|b| put_u64(b, entry(1) + 8, l as u64 + 4)),
            "aligned",
        ),
        (
            "overlap",
            craft(&|b| put_u64(b, entry(1) + 8, m as u64)),
            "order",
        ),
        (
            "past the end",
            craft(&|b| put_u64(b, entry(2) + 16, tl as u64 + 4096)),
            "past the file",
        ),
        (
            "means too short",
            craft(&|b| put_u64(b, entry(0) + 16, ml as u64 - 4)),
            "needs",
        ),
        (
            "tables flag off",
            craft(&|b| put_u32(b, 28, 2)),
            "flags call for",
        ),
        (
            "records flag",
            craft(&|b| put_u32(b, 28, 4)),
            "flags call for",
        ),
        (
            "reserved entry bytes",
            craft(&|b| b[entry(0) + 4] = 1),
            "reserved",
        ),
        // content
        (
            "NaN mean",
            craft(&|b| put_f32(b, m, f32::NAN)),
            "not finite",
        ),
        (
            "root mean changed",
            craft(&|b| {
                // the root is the first square of level 0: flat index 0
                put_f32(b, m, 0.123_456);
            }),
            "disagrees with its children",
        ),
        // 1365 squares at 32 x 32, the last 5 of them texels in the last byte
        (
            "leaf bit cleared",
            craft(&|b| b[l + ll - 1] = 0x0f),
            "not a leaf",
        ),
        (
            "bits past the squares",
            craft(&|b| b[l + ll - 1] = 0x3f),
            "past the last square",
        ),
        ("levels count", craft(&|b| put_u32(b, t, 99)), "levels"),
        ("uniform share", craft(&|b| b[t + 8] ^= 1), "uniform share"),
        (
            "checkpoint changed",
            craft(&|b| b[t + tl - 1] ^= 0x40),
            "disagree",
        ),
    ];
    for (what, bytes, want) in cases {
        let reason = expect_bad(&bytes, what);
        assert!(reason.contains(want), "{what}: {reason:?} lacks {want:?}");
    }
    // 60 x 60 pads its finest level to a 64 x 64 tile: the last stored
    // square is padding
    let odd = grey(60, 60, |x, y| ((x * 7 + y * 13) % 11) as f32 / 10.0);
    assert!(odd.tree().is_dense());
    let mut b = packed_bytes(&odd);
    let (m, ml) = section(&b, 0);
    put_f32(&mut b, m + ml - 4, 0.5);
    reseal_v2(&mut b);
    let reason = expect_bad(&b, "padding");
    assert!(reason.contains("padding square"), "{reason}");
}

/// Random damage of version-2 files with every checksum rewritten:
/// whatever the loader accepts is a texture every lookup handles.
#[test]
fn v2_random_resealed_damage_never_panics() {
    let mut rng = SplitMix(7);
    for (name, t) in v2_textures() {
        let good = packed_bytes(&t);
        for _ in 0..1500 {
            let mut b = good.clone();
            for _ in 0..1 + rng.next_u64() % 4 {
                let i = (rng.next_u64() as usize) % b.len();
                b[i] = rng.next_u64() as u8;
            }
            reseal_v2(&mut b);
            if let Ok((t, _)) = packed::from_bytes(&b, Path::new("r")) {
                for _ in 0..4 {
                    let q = random_quad(&mut rng);
                    let f = filter_footprint(&q, &t, 0.05, &FilterOptions::default()).unwrap();
                    assert!(f.colour.iter().all(|c| c.is_finite()), "{name}");
                }
            }
        }
    }
}

/// Version-2 files (the tables' checkpoints strip by strip) from the fuzz
/// corpus still open, and look up exactly what the same tree with tables
/// built in memory (blocks of strips) and the version-3 rewrite do.
#[test]
fn version_2_files_open_and_match_tables_built_now() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/corpus/packed");
    for name in ["v2-dense32.ftree", "v2-rgb9x7.ftree"] {
        let bytes = std::fs::read(dir.join(name)).unwrap();
        assert_eq!(u16::from_le_bytes([bytes[8], bytes[9]]), 2, "{name}");
        let (old, h) = packed::from_bytes(&bytes, Path::new(name)).unwrap();
        assert_eq!(h.version_major, packed::VERSION_MAJOR_STRIP_ORDER);
        assert!(old.prefix_tables().is_some(), "{name}");
        let levels = old.prefix_tables().unwrap().finest();
        let built = Texture::new(old.tree().clone()).with_prefix_tables(usize::MAX);
        assert_eq!(built.prefix_tables().unwrap().finest(), levels, "{name}");
        same_lookups(&old, &built, name);
        let again = packed_bytes(&old);
        assert_eq!(
            u16::from_le_bytes([again[8], again[9]]),
            packed::VERSION_MAJOR
        );
        assert_eq!(again.len(), bytes.len(), "{name}: same sections, reordered");
        assert_eq!(
            again,
            packed_bytes(&built),
            "{name}: the rewrite is what a build writes"
        );
        let (new, _) = packed::from_bytes(&again, Path::new(name)).unwrap();
        same_lookups(&old, &new, name);
    }
}

// ---------------------------------------------------------------------------
// validation on several threads

/// Textures whose validation splits into several chunks of each kind: a
/// 2048^2 grey photo (a 45 MB file: two 16 MiB checksum chunks for its
/// means and for its tables, four runs of texels, four bands of the next
/// level, four bands a family of the finest tables), an odd-sized RGB one,
/// and a record-layout one with tables (its walk on one thread, its
/// tables on several).
fn threaded_textures() -> Vec<(&'static str, Texture)> {
    let rgb = {
        let (w, h) = (301, 170);
        let px: Vec<f32> = (0..w * h * 3)
            .map(|i| ((i * 7919) % 257) as f32 / 256.0)
            .collect();
        fragtex::build_texture(
            &fragtex::Texels::from_f32(&px, w as u32, h as u32, 3, w * 3).unwrap(),
            None,
        )
        .unwrap()
    };
    let records =
        Texture::new(photo(90, 70).tree().to_records().unwrap()).with_prefix_tables(usize::MAX);
    vec![
        ("photo 2048^2", big()),
        ("rgb 301x170", rgb),
        ("records", records),
    ]
}

/// The 2048^2 grey photo with tables, built once for the tests below.
fn big() -> Texture {
    static BIG: std::sync::OnceLock<Texture> = std::sync::OnceLock::new();
    BIG.get_or_init(|| {
        let t = photo(2048, 2048);
        assert!(t.tree().is_dense() && t.prefix_tables().is_some());
        t
    })
    .clone()
}

/// Lookups over random quads, bit for bit (not every cell: the big
/// texture's 4 M would dominate the run).
fn same_quads(a: &Texture, b: &Texture, what: &str) {
    let mut rng = SplitMix(3);
    for i in 0..200 {
        let q = random_quad(&mut rng);
        let o = options(i);
        let x = filter_footprint(&q, a, 0.05, &o).unwrap();
        let y = filter_footprint(&q, b, 0.05, &o).unwrap();
        assert_eq!(x, y, "{what}: quad {q:?}");
    }
}

/// A file opened on 1, 2, 4 and all threads is the same texture: it
/// writes back to the file's own bytes and looks up what the texture
/// built in memory does.
#[test]
fn threads_open_the_same_texture() {
    let dir = scratch();
    for (name, texture) in threaded_textures() {
        let path = dir.path().join("t.ftree");
        packed::save(&texture, Encoding::Linear, &path).unwrap();
        let file = std::fs::read(&path).unwrap();
        for threads in [1, 2, 4, 0] {
            let what = format!("{name}, {threads} threads");
            let (mapped, _) = packed::open_with_threads(&path, threads).unwrap();
            assert!(mapped.tree().is_mapped(), "{what}");
            assert!(packed_bytes(&mapped) == file, "{what}: written back");
            same_quads(&texture, &mapped, &what);
            let (read, _) = packed::from_bytes_with_threads(&file, &path, threads).unwrap();
            assert!(packed_bytes(&read) == file, "{what}: read");
        }
    }
}

/// The reason a damaged file is refused with on `threads` threads.
fn refused(bytes: &[u8], threads: u32, what: &str) -> String {
    match packed::from_bytes_with_threads(bytes, Path::new("t.ftree"), threads) {
        Ok(_) => panic!("{what}: accepted on {threads} threads"),
        Err(Error::Decode { reason, .. }) => reason,
        Err(e) => panic!("{what}: wrong error kind {e}"),
    }
}

/// Damage in several places at once (bytes of the means, leaf bits and
/// tables flipped, texels made NaN, checksums stale or rewritten, the file
/// truncated): every thread count refuses the file with the reason one
/// thread gives, the first failure in its order, and that reason is the
/// one for the earliest damage.
#[test]
fn damaged_files_give_one_error_whatever_the_threads() {
    let good = packed_bytes(&big());
    let (m, ml) = section(&good, 0);
    let (l, ll) = section(&good, 1);
    let (t, tl) = section(&good, 2);
    // the f32 (means) or byte at a share of a section, 4-byte aligned
    let at = |start: usize, len: usize, share: f64| start + ((len as f64 * share) as usize & !3);
    let flip_mean = |b: &mut Vec<u8>, at: usize| b[at + 2] ^= 0x40; // a mantissa bit: finite
    let nan = |b: &mut Vec<u8>, at: usize| b[at..at + 4].copy_from_slice(&f32::NAN.to_le_bytes());
    type Damage = Box<dyn Fn(&mut Vec<u8>)>;
    let cases: Vec<(&str, Damage, bool, &str)> = vec![
        (
            "means flipped, checksum stale",
            Box::new(move |b| {
                for s in [0.2, 0.7, 0.95] {
                    flip_mean(b, at(m, ml, s));
                }
            }),
            false,
            "means section checksum mismatch",
        ),
        (
            "tables flipped, checksum stale",
            Box::new(move |b| {
                for s in [0.4, 0.9] {
                    b[at(t, tl, s)] ^= 1;
                }
            }),
            false,
            "tables section checksum mismatch",
        ),
        (
            "texels and coarser squares changed",
            // the finest level is the last three quarters of the means
            Box::new(move |b| {
                for s in [0.0, 0.1, 0.5, 0.8, 0.99] {
                    flip_mean(b, at(m, ml, s));
                }
            }),
            true,
            "disagrees with its children",
        ),
        (
            "texels made NaN",
            Box::new(move |b| {
                for s in [0.97, 0.6, 0.3] {
                    nan(b, at(m, ml, s));
                }
            }),
            true,
            "not finite",
        ),
        (
            "leaf bits toggled",
            Box::new(move |b| {
                for s in [0.9, 0.5, 0.1] {
                    b[at(l, ll, s)] ^= 0x10;
                }
            }),
            true,
            "",
        ),
        (
            // level 10's rows, its columns, level 11's rows, its columns
            // (the finest level is the last three quarters of the tables)
            "checkpoints and totals flipped",
            Box::new(move |b| {
                for s in [0.12, 0.2, 0.6, 0.999] {
                    b[at(t, tl, s)] ^= 0x08;
                }
            }),
            true,
            "tables disagree with the means",
        ),
        (
            "the finest tables flipped",
            Box::new(move |b| {
                for s in [0.93, 0.999] {
                    b[at(t, tl, s)] ^= 0x08;
                }
            }),
            true,
            "tables disagree with the means",
        ),
        (
            "a node and a table flipped",
            Box::new(move |b| {
                b[at(t, tl, 0.5)] ^= 0x08;
                flip_mean(b, at(m, ml, 0.9));
            }),
            true,
            "disagrees with its children",
        ),
        (
            "truncated by half",
            Box::new(|b| b.truncate(b.len() / 2)),
            false,
            "header says",
        ),
        (
            "truncated by a byte",
            Box::new(|b| b.truncate(b.len() - 1)),
            false,
            "header says",
        ),
    ];
    let dir = scratch();
    let path = dir.path().join("bad.ftree");
    let mut reasons = Vec::new();
    for (what, damage, reseal, want) in &cases {
        let mut b = good.clone();
        damage(&mut b);
        if *reseal {
            reseal_v2(&mut b);
        }
        let one = refused(&b, 1, what);
        assert!(one.contains(want), "{what}: {one:?} lacks {want:?}");
        for threads in [2, 3, 4, 0] {
            assert_eq!(refused(&b, threads, what), one, "{what}, {threads} threads");
        }
        // and mapped from a file
        std::fs::write(&path, &b).unwrap();
        for threads in [1, 4] {
            match packed::open_with_threads(&path, threads) {
                Err(Error::Decode { reason, .. }) => {
                    assert_eq!(reason, one, "{what}: opened on {threads} threads")
                }
                other => panic!("{what}: {:?}", other.map(|_| ())),
            }
        }
        reasons.push(one);
    }
    // the damage earliest in one pass's order is the one named, so
    // dropping it names the next (and several threads agree again)
    let mut b = good.clone();
    flip_mean(&mut b, at(m, ml, 0.8));
    flip_mean(&mut b, at(m, ml, 0.99));
    reseal_v2(&mut b);
    let later = refused(&b, 1, "later texels");
    assert_eq!(refused(&b, 4, "later texels"), later);
    assert_ne!(later, reasons[2], "the texel at 0.5 of the means was named");
    let tables = |shares: &[f64]| {
        let mut b = good.clone();
        for &s in shares {
            b[at(t, tl, s)] ^= 0x08;
        }
        reseal_v2(&mut b);
        let one = refused(&b, 1, "tables");
        assert_eq!(refused(&b, 4, "tables"), one, "{shares:?}");
        one
    };
    assert_eq!(reasons[5], "level 10's row tables disagree with the means");
    assert_eq!(
        tables(&[0.2, 0.6, 0.999]),
        "level 10's column tables disagree with the means"
    );
    assert_eq!(
        tables(&[0.6, 0.999]),
        "level 11's row tables disagree with the means"
    );
    assert_eq!(tables(&[0.999]), reasons[6]);
    assert_eq!(
        reasons[6],
        "level 11's column tables disagree with the means"
    );
}
