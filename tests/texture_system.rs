//! The texture system by file name (`fragtex::system`) and TIFF / `.tx`
//! input, end to end through real files: names and handles, the search
//! path, wrap from file metadata, channels and fill, UDIM sets with a
//! missing tile, missing files (missing colour, one log line per file),
//! invalidation after rewriting a file, gradients, 8 threads against a
//! single-threaded run, stats; and OpenImageIO `maketx` `.tx` files (tiled,
//! MIP-mapped; 8/16-bit, half, float; premultiplied RGBA) decoded exactly.
//!
//! The `.tx` tests run `maketx` (`FRAGTEX_MAKETX`, else `maketx` on PATH;
//! Debian `openimageio-tools`); without it they print SKIPPED, unless
//! `FRAGTEX_REQUIRE_OIIO=1` (scripts/test.sh sets it) makes that a failure.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::Arc;

use fragtex::system::{Channels, PixelFootprint, SystemOptions, TextureSystem, Widen};
use fragtex::{ColourSpace, Error, LookupOptions, Wrap, load};

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("fragtex-ts-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn grey_png(path: &Path, w: u32, h: u32, f: impl Fn(u32, u32) -> u8) {
    image::GrayImage::from_fn(w, h, |x, y| image::Luma([f(x, y)]))
        .save(path)
        .unwrap();
}

fn rgb_png(path: &Path, w: u32, h: u32, c: [u8; 3]) {
    image::RgbImage::from_fn(w, h, |_, _| image::Rgb(c))
        .save(path)
        .unwrap();
}

/// A point-ish derivative lookup at (s, t) of about `size` tile units.
fn at(s: f64, t: f64, size: f64) -> PixelFootprint {
    PixelFootprint::Derivatives {
        s,
        t,
        dsdx: size,
        dtdx: 0.0,
        dsdy: 0.0,
        dtdy: size,
    }
}

fn lookup(
    ts: &TextureSystem,
    name: &str,
    o: &LookupOptions<'_>,
    fp: PixelFootprint,
    n: usize,
) -> (Result<(), Error>, Vec<f32>) {
    let mut out = vec![-1.0f32; n];
    let r = ts.texture(name, o, &fp, &mut out, None);
    (r, out)
}

#[test]
fn names_handles_search_path_and_channels() {
    let dir = scratch("names");
    let sub = dir.join("maps");
    std::fs::create_dir_all(&sub).unwrap();
    rgb_png(&sub.join("red.png"), 8, 8, [255, 51, 0]);
    let ts = TextureSystem::new(SystemOptions {
        search_path: fragtex::system::names::parse_search_path(&format!(
            "{}:{}",
            dir.join("nowhere").display(),
            sub.display()
        )),
        ..SystemOptions::default()
    })
    .unwrap();
    let o = LookupOptions::default();
    // relative name found through the search path; values as stored
    let (r, v) = lookup(&ts, "red.png", &o, at(0.5, 0.5, 0.1), 3);
    r.unwrap();
    assert_eq!(v, [1.0, 0.2, 0.0]);
    // the handle gives the same answer, bit for bit
    let h = ts.handle("red.png");
    assert!(!h.is_udim());
    assert_eq!(h.name(), "red.png");
    let mut out = [0.0f32; 3];
    ts.texture_handle(&h, &o, &at(0.5, 0.5, 0.1), &mut out, None)
        .unwrap();
    assert_eq!(out.to_vec(), v);
    // channels past the file's are the fill; firstchannel shifts
    let o2 = LookupOptions {
        channels: Channels {
            first: 1,
            fill: 0.7,
            grey_to_rgb: false,
        },
        ..LookupOptions::default()
    };
    let (_, v) = lookup(&ts, "red.png", &o2, at(0.5, 0.5, 0.1), 4);
    assert_eq!(v, [0.2, 0.0, 0.7, 0.7]);
    // sRGB decoding is an option of the system, not the default
    let srgb = TextureSystem::new(SystemOptions {
        search_path: vec![sub.clone()],
        colour_space: ColourSpace::Srgb,
        ..SystemOptions::default()
    })
    .unwrap();
    let (_, v) = lookup(&srgb, "red.png", &o, at(0.5, 0.5, 0.1), 3);
    assert!(
        (v[1] - fragtex::texture::colour::srgb_to_linear(0.2)).abs() < 1e-6,
        "{v:?}"
    );
    let st = ts.stats();
    assert_eq!(st.files, 1);
    assert_eq!(st.lookups, 3);
    assert_eq!(
        st.files_stats[0].path.as_deref(),
        Some(sub.join("red.png").as_path())
    );
    assert_eq!(st.files_stats[0].format, "png");
    assert_eq!(
        (st.files_stats[0].width, st.files_stats[0].channels),
        (8, 3)
    );
    assert!(st.bytes > 0 && st.opens == 1);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn default_wrap_is_the_files_and_black_without_metadata() {
    let dir = scratch("wrap");
    let png = dir.join("white.png");
    grey_png(&png, 4, 4, |_, _| 255);
    // a TIFF saying "periodic,clamp" (maketx's tag 33303)
    let tif = dir.join("white.tif");
    {
        use tiff::encoder::{TiffEncoder, colortype};
        let mut f = std::fs::File::create(&tif).unwrap();
        let mut enc = TiffEncoder::new(&mut f).unwrap();
        let mut img = enc.new_image::<colortype::Gray8>(4, 4).unwrap();
        img.encoder()
            .write_tag(tiff::tags::Tag::Unknown(33303), "periodic,clamp")
            .unwrap();
        img.write_data(&[255u8; 16]).unwrap();
    }
    let ts = TextureSystem::new(SystemOptions::default()).unwrap();
    let o = LookupOptions::default();
    // a footprint half outside on the left: black wrap halves it
    let left = at(0.0, 0.5, 0.5);
    let (_, v) = lookup(&ts, png.to_str().unwrap(), &o, left, 1);
    assert!((v[0] - 0.5).abs() < 1e-6, "{v:?}");
    let (_, v) = lookup(&ts, tif.to_str().unwrap(), &o, left, 1);
    assert!((v[0] - 1.0).abs() < 1e-6, "{v:?}");
    // explicit wrap wins over the file's
    let black = LookupOptions {
        wrap: [Some(Wrap::Black), None],
        ..LookupOptions::default()
    };
    let (_, v) = lookup(&ts, tif.to_str().unwrap(), &black, left, 1);
    assert!((v[0] - 0.5).abs() < 1e-6, "{v:?}");
    assert_eq!(
        fragtex::system::default_wrap(Some("black,mirror")),
        [Wrap::Black, Wrap::Mirror]
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn udim_set_with_a_missing_tile_and_missing_files() {
    let dir = scratch("udim");
    rgb_png(&dir.join("t.1001.png"), 4, 4, [255, 0, 0]);
    rgb_png(&dir.join("t.1002.png"), 4, 4, [0, 255, 0]);
    rgb_png(&dir.join("t.1011.png"), 4, 4, [0, 0, 255]);
    let ts = TextureSystem::new(SystemOptions {
        search_path: vec![dir.clone()],
        missing_colour: Some([0.25, 0.5, 0.75, 1.0]),
        ..SystemOptions::default()
    })
    .unwrap();
    let pattern = "t.<UDIM>.png";
    assert!(ts.handle(pattern).is_udim());
    let o = LookupOptions::default();
    for (s, t, want) in [
        (0.5, 0.5, [1.0, 0.0, 0.0]),
        (1.5, 0.5, [0.0, 1.0, 0.0]),
        (0.5, 1.5, [0.0, 0.0, 1.0]),
        (-0.5, 0.5, [1.0, 0.0, 0.0]),
    ] {
        let (r, v) = lookup(&ts, pattern, &o, at(s, t, 0.1), 3);
        r.unwrap();
        assert_eq!(v, want, "s {s} t {t}");
    }
    // tile 1012 is missing: the missing colour and an error, logged once
    for _ in 0..3 {
        let (r, v) = lookup(&ts, pattern, &o, at(1.5, 1.5, 0.1), 3);
        assert!(matches!(r, Err(Error::Io { .. })), "{r:?}");
        assert_eq!(v, [0.25, 0.5, 0.75]);
    }
    // the lookup's own missing colour wins
    let mine = [9.0f32, 8.0, 7.0];
    let om = LookupOptions {
        missing_colour: Some(&mine),
        ..LookupOptions::default()
    };
    let (r, v) = lookup(&ts, pattern, &om, at(1.5, 1.5, 0.1), 3);
    assert!(r.is_err());
    assert_eq!(v, mine);
    // u >= 10 is outside every tile
    let (r, v) = lookup(&ts, pattern, &o, at(10.5, 0.5, 0.1), 3);
    assert!(r.is_err());
    assert_eq!(v, [0.25, 0.5, 0.75]);
    // a missing plain file, then garbage
    std::fs::write(dir.join("junk.png"), b"not a png").unwrap();
    for _ in 0..2 {
        let (r, _) = lookup(&ts, "nothere.png", &o, at(0.5, 0.5, 0.1), 3);
        assert!(matches!(r, Err(Error::Io { .. })), "{r:?}");
        let (r, _) = lookup(&ts, "junk.png", &o, at(0.5, 0.5, 0.1), 3);
        assert!(matches!(r, Err(Error::Decode { .. })), "{r:?}");
    }
    let log = ts.errors(true);
    assert_eq!(log.len(), 4, "{log:#?}");
    assert!(log[0].contains("t.1012.png"), "{log:#?}");
    assert!(log[1].contains("outside every UDIM tile"), "{log:#?}");
    assert!(
        log[2].contains("nothere.png") && log[3].contains("junk.png"),
        "{log:#?}"
    );
    assert!(!ts.has_errors());
    let st = ts.stats();
    assert_eq!(st.udim_patterns, 1);
    // three tiles, the missing one, nothere, junk
    assert_eq!((st.files, st.files_loaded, st.files_failed), (6, 3, 3));
    assert_eq!(st.failed_lookups, 4 + 2 + 2);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn invalidation_after_rewriting_a_file() {
    let dir = scratch("inval");
    let p = dir.join("v.png");
    grey_png(&p, 4, 4, |_, _| 51);
    let name = p.to_str().unwrap();
    let ts = TextureSystem::new(SystemOptions::default()).unwrap();
    let o = LookupOptions::default();
    assert_eq!(lookup(&ts, name, &o, at(0.5, 0.5, 0.2), 1).1, [0.2]);
    grey_png(&p, 4, 4, |_, _| 204);
    // still the texture read before
    assert_eq!(lookup(&ts, name, &o, at(0.5, 0.5, 0.2), 1).1, [0.2]);
    assert_eq!(ts.invalidate(name, true), 1);
    assert_eq!(lookup(&ts, name, &o, at(0.5, 0.5, 0.2), 1).1, [0.8]);
    // not forced and unchanged on disk: kept
    assert_eq!(ts.invalidate(name, false), 0);
    // a missing file that appears later is read after invalidation
    let late = dir.join("late.png");
    let lname = late.to_str().unwrap();
    assert!(lookup(&ts, lname, &o, at(0.5, 0.5, 0.2), 1).0.is_err());
    grey_png(&late, 2, 2, |_, _| 255);
    assert!(lookup(&ts, lname, &o, at(0.5, 0.5, 0.2), 1).0.is_err());
    assert_eq!(ts.invalidate_all(false), 1);
    assert_eq!(lookup(&ts, lname, &o, at(0.5, 0.5, 0.2), 1).1, [1.0]);
    let f = ts.stats().files_stats;
    assert_eq!((f[0].opens, f[0].invalidations), (2, 1));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn gradient_flip_and_widen() {
    let dir = scratch("grad");
    let p = dir.join("ramp.png");
    // s ramp: code = 2 x (0..128): slope 256/255 per tile unit
    grey_png(&p, 128, 4, |x, _| (2 * x) as u8);
    let name = p.to_str().unwrap();
    let ts = TextureSystem::new(SystemOptions::default()).unwrap();
    let o = LookupOptions::default();
    let mut out = [0.0f32; 2];
    let (mut ds, mut dt) = ([0.0f32; 2], [0.0f32; 2]);
    ts.texture(
        name,
        &o,
        &at(0.5, 0.5, 0.1),
        &mut out,
        Some((&mut ds, &mut dt)),
    )
    .unwrap();
    let slope = 256.0 / 255.0;
    assert!((ds[0] - slope).abs() < 0.02, "{ds:?}");
    assert!(dt[0].abs() < 1e-4, "{dt:?}");
    // channel 1 is fill: no derivative
    assert_eq!((ds[1], dt[1]), (0.0, 0.0));
    // a t ramp seen with flip_t: values from the bottom, derivative negated
    let q = dir.join("tramp.png");
    grey_png(&q, 4, 128, |_, y| (2 * y) as u8);
    let qn = q.to_str().unwrap();
    let flip = LookupOptions {
        flip_t: true,
        ..LookupOptions::default()
    };
    let mut a = [0.0f32; 1];
    let (mut ds, mut dt) = ([0.0f32; 1], [0.0f32; 1]);
    ts.texture(
        qn,
        &flip,
        &at(0.5, 0.25, 0.05),
        &mut a,
        Some((&mut ds, &mut dt)),
    )
    .unwrap();
    let mut b = [0.0f32; 1];
    ts.texture(qn, &o, &at(0.5, 0.75, 0.05), &mut b, None)
        .unwrap();
    assert!((a[0] - b[0]).abs() < 1e-6, "{a:?} {b:?}");
    assert!((dt[0] + slope).abs() < 0.02, "{dt:?}");
    // swidth 0 on a ramp: the footprint collapses to a line in t
    let narrow = LookupOptions {
        widen: Widen {
            width: [0.0, 1.0],
            blur: [0.0, 0.0],
        },
        ..LookupOptions::default()
    };
    let (r, v) = lookup(&ts, name, &narrow, at(64.5 / 128.0, 0.5, 0.5), 1);
    r.unwrap();
    assert!((v[0] - 128.0 / 255.0).abs() < 1e-6, "{v:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn eight_threads_on_shared_names_equal_one_thread() {
    let dir = scratch("threads");
    let names: Vec<String> = (0..4)
        .map(|k| {
            let p = dir.join(format!("n{k}.png"));
            grey_png(&p, 64, 64, |x, y| ((x * 7 + y * 13 + k * 50) % 256) as u8);
            p.to_str().unwrap().to_owned()
        })
        .collect();
    let mut names = names;
    names.push(dir.join("missing.png").to_str().unwrap().to_owned());
    let queries: Vec<(usize, PixelFootprint)> = (0..400)
        .map(|i| {
            let f = i as f64;
            (
                i % names.len(),
                PixelFootprint::Derivatives {
                    s: (f * 0.618).fract() * 3.0 - 1.0,
                    t: (f * 0.414).fract(),
                    dsdx: 0.001 + 0.05 * (f * 0.13).fract(),
                    dtdx: 0.02 * (f * 0.71).fract() - 0.01,
                    dsdy: 0.01 * (f * 0.37).fract(),
                    dtdy: 0.001 + 0.1 * (f * 0.29).fract(),
                },
            )
        })
        .collect();
    let run = |ts: &TextureSystem, qs: &[(usize, PixelFootprint)]| -> Vec<[f32; 2]> {
        let o = LookupOptions {
            wrap: [Some(Wrap::Repeat), Some(Wrap::Clamp)],
            ..LookupOptions::default()
        };
        qs.iter()
            .map(|(k, fp)| {
                let mut out = [0.0f32; 2];
                let _ = ts.texture(&names[*k], &o, fp, &mut out, None);
                out
            })
            .collect()
    };
    let single = run(
        &TextureSystem::new(SystemOptions::default()).unwrap(),
        &queries,
    );
    let ts = Arc::new(TextureSystem::new(SystemOptions::default()).unwrap());
    let results: Vec<Vec<[f32; 2]>> = std::thread::scope(|sc| {
        let hs: Vec<_> = (0..8)
            .map(|_| {
                let ts = ts.clone();
                let qs = &queries;
                let run = &run;
                sc.spawn(move || run(&ts, qs))
            })
            .collect();
        hs.into_iter().map(|h| h.join().unwrap()).collect()
    });
    for r in &results {
        assert_eq!(r, &single);
    }
    let st = ts.stats();
    assert_eq!(st.lookups, 8 * 400);
    // each file opened once though 8 threads raced for it
    assert_eq!(st.opens, names.len() as u64);
    assert_eq!(ts.errors(false).len(), 1);
    std::fs::remove_dir_all(&dir).unwrap();
}

// ------------------------------------------------------------------ .tx

fn maketx() -> Option<String> {
    let exe = std::env::var("FRAGTEX_MAKETX").unwrap_or_else(|_| "maketx".into());
    let ok = Command::new(&exe)
        .arg("--help")
        .output()
        .is_ok_and(|o| !o.stdout.is_empty() || !o.stderr.is_empty());
    if ok {
        return Some(exe);
    }
    assert!(
        std::env::var_os("FRAGTEX_REQUIRE_OIIO").is_none(),
        "FRAGTEX_REQUIRE_OIIO is set but {exe} cannot run (apt-get install openimageio-tools)"
    );
    eprintln!("SKIPPED: {exe} not found (apt-get install openimageio-tools)");
    None
}

fn run_maketx(exe: &str, src: &Path, dst: &Path, extra: &[&str]) {
    let out = Command::new(exe)
        .args(extra)
        .args(["--tile", "32", "32", "-o"])
        .arg(dst)
        .arg(src)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "maketx failed: {}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

fn level0(path: &Path) -> (fragtex::Texels, load::FileMeta) {
    load::load_texels_with_meta(path, ColourSpace::Linear).unwrap()
}

#[test]
fn maketx_files_decode_to_their_source() {
    let Some(exe) = maketx() else { return };
    let dir = scratch("tx");
    // 100 x 70: several 32 x 32 tiles, partial ones at the right and bottom
    let (w, h) = (100u32, 70u32);
    let code = |x: u32, y: u32, c: u32| ((x * 5 + y * 3 + c * 80) % 256) as u8;
    let src8 = dir.join("rgb.png");
    image::RgbImage::from_fn(w, h, |x, y| {
        image::Rgb([code(x, y, 0), code(x, y, 1), code(x, y, 2)])
    })
    .save(&src8)
    .unwrap();
    let check = |tx: &Path, tol: f32, want: &dyn Fn(u32, u32, u32) -> f32| {
        let (t, meta) = level0(tx);
        assert_eq!(meta.format, "tiff");
        assert_eq!(
            (t.width(), t.height(), t.channels()),
            (w, h, 3),
            "{}",
            tx.display()
        );
        let mut worst = 0.0f32;
        for y in 0..h {
            for x in 0..w {
                let g = t.get(x, y);
                for c in 0..3 {
                    worst = worst.max((g[c as usize] - want(x, y, c)).abs());
                }
            }
        }
        assert!(worst <= tol, "{}: max error {worst}", tx.display());
        meta
    };
    let exact8 = |x, y, c| f32::from(code(x, y, c)) / 255.0;
    let tx8 = dir.join("rgb8.tx");
    run_maketx(&exe, &src8, &tx8, &[]);
    let meta = check(&tx8, 0.0, &exact8);
    // maketx's default wrap is written into the file
    assert_eq!(meta.wrap_modes.as_deref(), Some("black,black"));
    // the file really is tiled and MIP-mapped
    {
        let mut d = tiff::decoder::Decoder::new(std::fs::File::open(&tx8).unwrap()).unwrap();
        assert_eq!(d.get_chunk_type(), tiff::decoder::ChunkType::Tile);
        assert_eq!(d.chunk_dimensions(), (32, 32));
        let mut levels = 1;
        while d.more_images() {
            d.next_image().unwrap();
            levels += 1;
        }
        assert_eq!(levels, 7, "100 x 70 down to 1 x 1");
    }
    let tx16 = dir.join("rgb16.tx");
    run_maketx(&exe, &src8, &tx16, &["-d", "uint16", "--wrap", "periodic"]);
    let meta = check(&tx16, 1e-7, &exact8); // code x 257 / 65535 = code / 255
    assert_eq!(meta.wrap_modes.as_deref(), Some("periodic,periodic"));
    let txf = dir.join("rgbf.tx");
    run_maketx(&exe, &src8, &txf, &["-d", "float"]);
    check(&txf, 1e-7, &exact8);
    let txh = dir.join("rgbh.tx");
    run_maketx(
        &exe,
        &src8,
        &txh,
        &["-d", "half", "--attrib", "tiff:half", "1"],
    );
    check(&txh, 1.0 / 1024.0, &exact8);
    {
        let d = tiff::decoder::Decoder::new(std::fs::File::open(&txh).unwrap())
            .unwrap()
            .colortype()
            .unwrap();
        assert_eq!(d, tiff::ColorType::RGB(16), "a real 16-bit half file");
    }

    // RGBA: maketx premultiplies and marks alpha associated; read as stored
    let srca = dir.join("rgba.png");
    image::RgbaImage::from_fn(w, h, |x, y| {
        image::Rgba([200, code(x, y, 1), 40, (x * 2) as u8])
    })
    .save(&srca)
    .unwrap();
    let txa = dir.join("rgba.tx");
    run_maketx(&exe, &srca, &txa, &[]);
    let (t, _) = level0(&txa);
    assert_eq!(t.channels(), 4);
    for (x, y) in [(0, 0), (10, 5), (63, 40), (99, 69)] {
        let g = t.get(x, y);
        let a = (x * 2) as f32 / 255.0;
        assert!((g[3] - a).abs() < 1e-6);
        // premultiplied once: 200/255 * a, to one 8-bit code (maketx 2.4
        // truncates, 3.x rounds); twice would be 200/255 * a * a
        assert!(
            (g[0] - 200.0 / 255.0 * a).abs() <= 1.0 / 255.0 + 1e-6,
            "{x},{y}: {g:?}"
        );
    }

    // through the texture system: the .tx and its source agree (level 0 is
    // the texture; no MIP level is read)
    let ts = TextureSystem::new(SystemOptions::default()).unwrap();
    let o = LookupOptions {
        wrap: [Some(Wrap::Repeat); 2],
        ..LookupOptions::default()
    };
    for fp in [at(0.3, 0.6, 0.001), at(0.5, 0.5, 0.2), at(0.7, 0.1, 0.03)] {
        let (r1, a) = lookup(&ts, src8.to_str().unwrap(), &o, fp, 3);
        let (r2, b) = lookup(&ts, tx8.to_str().unwrap(), &o, fp, 3);
        r1.unwrap();
        r2.unwrap();
        assert_eq!(a, b);
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
