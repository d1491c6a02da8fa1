//! The bodies of the library's fuzz targets, shared by
//! `fuzz/fuzz_targets/*.rs` (libFuzzer) and by `tests/fuzz_corpus.rs`,
//! which replays every corpus and regression file through them on each test
//! run. The scene loader's target is `fuzz/usd_target.rs` (it needs the
//! renderer crate).
//!
//! Each target panics only when the library misbehaves: a panic inside the
//! library, or a result that breaks a documented invariant (checked by the
//! `assert!`s below). Errors for bad input are expected and ignored.
#![allow(dead_code)]

use std::path::Path;
use std::sync::OnceLock;

use fragtex::packed;
use fragtex::{
    Error, FilterOptions, Magnification, Mode, Texels, Texture, Wrap, build_texture,
    filter_footprint,
};

/// Whole-tile and small lookups on a tree that was accepted: they must
/// succeed and give finite colours.
fn probe(tree: &Texture) {
    let quads = [
        [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]],
        [[0.3, 0.2], [0.31, 0.21], [0.29, 0.26], [0.27, 0.22]],
        [[-3.7, 0.5], [9.1, 0.6], [9.2, 0.61], [-3.6, 0.51]],
    ];
    for q in &quads {
        let f = filter_footprint(q, tree, 0.05, &FilterOptions::default()).expect("lookup");
        assert!(f.colour.iter().all(|c| c.is_finite()), "{f:?}");
    }
    let t = tree.tree();
    let _ = t.cell(t.width() - 1, t.height() / 2);
}

/// Packed-file loader: accepted files are valid trees and write back to the
/// same bytes (but for the minor version, which readers ignore and the
/// writer sets to its own, and so the header checksum).
pub fn packed(data: &[u8]) {
    let Ok((texture, header)) = packed::from_bytes(data, Path::new("fuzz.ftree")) else {
        return;
    };
    let mut again = Vec::with_capacity(data.len());
    if header.version_major == 1 {
        packed::write_v1(texture.tree(), header.encoding, &mut again)
    } else {
        packed::write(&texture, header.encoding, &mut again)
    }
    .expect("write to memory");
    let mut want = data.to_vec();
    // the version-1 writer writes minor version 0
    let minor = if header.version_major == 1 {
        0
    } else {
        packed::VERSION_MINOR
    };
    want[10..12].copy_from_slice(&minor.to_le_bytes());
    let crc = crc32fast::hash(&want[..60]);
    want[60..64].copy_from_slice(&crc.to_le_bytes());
    assert_eq!(again, want, "accepted file does not round-trip");
    let tree = texture.tree();
    assert_eq!(tree.nodes().len(), tree.node_count());
    probe(&texture);
}

/// Small trees of each kind for the filter target, built once. Values lie
/// in [0, 1] and colour never exceeds alpha, so every mean (a convex
/// combination) lies in [0, 1] too.
fn trees() -> &'static [Texture; 3] {
    static T: OnceLock<[Texture; 3]> = OnceLock::new();
    T.get_or_init(|| {
        let grey: Vec<f32> = (0..13 * 9).map(|i| ((i * 7) % 11) as f32 / 10.0).collect();
        let rgba: Vec<f32> = (0..4 * 5 * 4).map(|i| ((i * 5) % 9) as f32 / 8.0).collect();
        // grey + alpha, premultiplied: opaque white, clear, half-grey at half alpha
        let vector = fragtex::VectorTexture::checker(3, [1.0, 1.0, 0.0, 0.0], [0.0; 4], 2)
            .with_polygon(&[[0.1, 0.1], [0.8, 0.3], [0.4, 0.9]], [0.25, 0.5, 0.0, 0.0]);
        [
            build_texture(&Texels::from_f32(&grey, 13, 9, 1, 13).unwrap(), None).unwrap(),
            build_texture(&Texels::from_f32(&rgba, 4, 5, 4, 16).unwrap(), None).unwrap(),
            Texture::new(fragtex::build_vector_tree(&vector, 6, None).unwrap()),
        ]
    })
}

/// Little-endian reader that yields zeros past the end of the input.
struct Bytes<'a>(&'a [u8]);

impl Bytes<'_> {
    fn take<const N: usize>(&mut self) -> [u8; N] {
        let mut b = [0u8; N];
        let n = N.min(self.0.len());
        b[..n].copy_from_slice(&self.0[..n]);
        self.0 = &self.0[n..];
        b
    }
    fn u8(&mut self) -> u8 {
        self.take::<1>()[0]
    }
    fn f64(&mut self) -> f64 {
        f64::from_le_bytes(self.take())
    }
    /// A coordinate: raw bits (any float, NaN and huge included) or, when
    /// `small`, a fixed-point value within +-32768 in steps of 2^-16.
    fn coord(&mut self, small: bool) -> f64 {
        if small {
            f64::from(i32::from_le_bytes(self.take())) / 65536.0
        } else {
            self.f64()
        }
    }
}

/// `filter_footprint` with arbitrary quads, delta and options.
pub fn filter(data: &[u8]) {
    let mut b = Bytes(data);
    let sel = b.u8();
    let small = sel & 0x80 != 0;
    let tree = &trees()[usize::from(sel & 0x7f) % 3];
    let mut quad = [[0.0; 2]; 4];
    for p in &mut quad {
        *p = [b.coord(small), b.coord(small)];
    }
    let delta = if small {
        f64::from(b.u8()) / 64.0 + f64::from(b.u8()) / 16384.0
    } else {
        b.f64()
    };
    let wraps = [Wrap::Repeat, Wrap::Clamp, Wrap::Mirror, Wrap::Black];
    let w = b.u8();
    let m = b.u8();
    // Budgets above 2^16 squares are the caller asking for long lookups.
    let budget = u32::from(u16::from_le_bytes(b.take()));
    let opts = FilterOptions {
        wrap: [wraps[usize::from(w & 3)], wraps[usize::from((w >> 2) & 3)]],
        mode: match (m & 1, m & 4) {
            (0, 0) => Mode::Adaptive,
            (0, _) => Mode::Descent,
            _ => Mode::Strips,
        },
        magnification: if m & 2 == 0 {
            Magnification::Box
        } else {
            Magnification::Bilinear
        },
        budget,
    };
    match filter_footprint(&quad, tree, delta, &opts) {
        Ok(f) => {
            for c in f.colour {
                assert!(
                    c.is_finite() && (-1e-3..=1.0 + 1e-3).contains(&c),
                    "colour {:?} outside [0, 1] for {quad:?} delta {delta} {opts:?}: {f:?}",
                    f.colour
                );
            }
        }
        Err(Error::NonFinite(_) | Error::InvalidArgument(_)) => {}
        Err(e) => panic!("unexpected error kind: {e}"),
    }
}

/// SVG parser and vector tree builder (depth 6, so each input is quick).
pub fn svg(data: &[u8]) {
    let Ok((tex, _warnings)) = fragtex::texture::svg::parse_svg_for_depth(data, 6) else {
        return;
    };
    if let Ok(tree) = fragtex::build_vector_tree(&tex, 6, None) {
        assert!(tree.mean().iter().all(|c| c.is_finite()));
        probe(&Texture::new(tree));
    }
}

/// Image decoders (PNG, JPEG, EXR, TIFF and `.tx`) and the raster tree builder. Inputs whose
/// header claims more than 2^20 pixels are skipped: decoding them is slow,
/// not wrong, and libFuzzer would report it as a timeout.
pub fn image(data: &[u8]) {
    const MAX_PIXELS: u64 = 1 << 20;
    if data.starts_with(&[0x76, 0x2f, 0x31, 0x01]) {
        if let Some((w, h)) = fragtex::load::exr_dimensions(data)
            && w as u64 * h as u64 > MAX_PIXELS
        {
            return;
        }
    } else if fragtex::texture::tiff::is_tiff(data) {
        if let Some((w, h)) = fragtex::texture::tiff::tiff_dimensions(data)
            && u64::from(w) * u64::from(h) > MAX_PIXELS
        {
            return;
        }
    } else if let Ok(r) = image::ImageReader::new(std::io::Cursor::new(data)).with_guessed_format()
        && let Ok((w, h)) = r.into_dimensions()
        && u64::from(w) * u64::from(h) > MAX_PIXELS
    {
        return;
    }
    for space in [fragtex::ColourSpace::Srgb, fragtex::ColourSpace::Linear] {
        let Ok(texels) = fragtex::load::texels_from_bytes(data, Path::new("fuzz"), space) else {
            return;
        };
        if let Ok(tree) = build_texture(&texels, None) {
            probe(&tree);
        }
    }
}
