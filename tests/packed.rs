//! Packed tree files: lookups on a packed tree (mapped or read) equal the
//! in-memory tree's bit for bit, and every kind of damaged or crafted file
//! is an error, never a panic.

mod common;

use std::path::{Path, PathBuf};

use common::{grey, photo};
use fragtex::packed::{self, Encoding, HEADER_SIZE};
use fragtex::texture::tree::{Node, Source};
use fragtex::yardstick::reference::SplitMix;
use fragtex::{
    Error, FilterOptions, Magnification, Mode, Quad, Texture, Tree, Wrap, build_vector_tree,
    filter_footprint,
};

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("fragtex-packed-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn bytes_of(tree: &Tree) -> Vec<u8> {
    let mut v = Vec::new();
    packed::write(tree, Encoding::Linear, &mut v).unwrap();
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
    for (name, texture) in trees() {
        let tree = texture.tree();
        let path = scratch(&format!("{}.ftree", name.replace(' ', "_")));
        packed::save(tree, Encoding::Srgb, &path).unwrap();
        let (mapped, h) = packed::open_with_header(&path).unwrap();
        assert!(mapped.is_mapped(), "{name}");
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
        assert_eq!(h.node_count as usize, tree.node_count());
        assert_eq!(mapped.node_bytes(), tree.node_bytes(), "{name}");
        let (read, _) = packed::read(&path).unwrap();
        assert!(!read.is_mapped());
        // load_texture dispatches on the extension
        let loaded = fragtex::load::load_texture(&path, &Default::default(), None).unwrap();
        assert!(loaded.tree().is_mapped());
        // packed trees carry no prefix tables (building them would read the
        // whole file); without tables the in-memory tree takes the same
        // paths, and with the same tables attached so does the packed one
        let (mapped, read) = (Texture::new(mapped), Texture::new(read));
        let bare = texture.clone().with_prefix_tables(0);
        same_lookups(&bare, &mapped, name);
        same_lookups(&bare, &read, name);
        assert!(mapped.prefix_tables().is_none() && read.prefix_tables().is_none());
        assert!(loaded.prefix_tables().is_none());
        let limit = fragtex::texture::prefix_tables::DEFAULT_PREFIX_BYTES;
        same_lookups(
            &texture.clone().with_prefix_tables(limit),
            &mapped.clone().with_prefix_tables(limit),
            name,
        );
        // a mapped tree saves back to the same bytes
        let again = scratch("again.ftree");
        packed::save(mapped.tree(), Encoding::Srgb, &again).unwrap();
        assert_eq!(
            std::fs::read(&again).unwrap(),
            std::fs::read(&path).unwrap()
        );
        drop((mapped, loaded));
        std::fs::remove_file(&path).unwrap();
        std::fs::remove_file(&again).unwrap();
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
    let path = scratch("trunc.ftree");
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
        packed::open(&scratch("missing.ftree")),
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
        ("version", craft(&|b| b[8] = 2), "version"),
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
            let t = Texture::new(t);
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
