//! `fragtex`: render USD scenes with the fragment texture filter, or show
//! what the scene loader understood.
//!
//! ```text
//! fragtex render SCENE -o OUT.{png,exr} [--width W --height H --delta D
//!     --filter fragment|mip|bilinear|point|supersample:N --camera PATH
//!     --light-samples N --dome-samples N
//!     --region X0 Y0 X1 Y1 --time T --threads T --max-texture-memory-mb N
//!     --open-threads N --stats FILE.json --quiet --trusted-scene
//!     --scene-timeout SECS --scene-memory MIB]
//! fragtex inspect SCENE --json [--camera PATH --time T --width W --height H
//!     --trusted-scene --scene-timeout SECS --scene-memory MIB]
//! fragtex pack INPUT -o OUT.ftree [--depth N --raw|--srgb --open-threads N]
//! fragtex inspect FILE.ftree [--open-threads N]
//! fragtex study [--quick] [--out docs/study] [--doc docs/study.md] [--open-threads N] ...
//! ```
//!
//! `--open-threads N` is how many threads validate a `.ftree` file while
//! it opens (`fragtex::packed::set_open_threads`): 0 is one per core, this
//! command's default (it owns its process; the library's own default is
//! 1), except that a render given `--threads T` opens on T.
//!
//! Scenes load in a child process under memory and time limits
//! (`fragtex_render::scene::isolate`): this executable run with the hidden
//! first argument `__load-scene`. `--trusted-scene` (or
//! `FRAGTEX_SCENE_ISOLATION=off`) loads in this process instead.

use std::ffi::OsString;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Duration;

use clap::{Parser, Subcommand};
use fragtex_render::camera::Camera;
use fragtex_render::frame::{Filter, Image, RenderOptions, render};
use fragtex_render::scene::isolate::{self, Isolation, LoadOptions, Loader};
use fragtex_render::scene::{ColourInput, LightKind, Opacity, Scene, Shape, TextureRef};
use serde_json::{Value, json};

#[derive(Parser)]
#[command(
    name = "fragtex",
    version,
    about = "Anti-aliased texture lookup by the fragment method: a corner-ray renderer for USD scenes"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Render a USD scene (.usda, .usdc, .usdz) to PNG (sRGB) or EXR (linear).
    Render {
        scene: PathBuf,
        /// Output image: .png (sRGB-encoded) or .exr (linear float RGBA).
        #[arg(short, long)]
        output: PathBuf,
        /// Image width (default: the scene's RenderSettings, else 512).
        #[arg(long)]
        width: Option<u32>,
        /// Image height (default: the scene's RenderSettings, else from the
        /// camera aperture aspect).
        #[arg(long)]
        height: Option<u32>,
        /// Relative accuracy of the fragment cover.
        #[arg(long, default_value_t = 0.05)]
        delta: f64,
        /// fragment | mip | bilinear | point | supersample:N
        #[arg(long, default_value = "fragment")]
        filter: Filter,
        /// How the fragment filter weights a pixel's quad: projective (the
        /// pixel's own box filter under perspective) or uniform (over the
        /// quad, the paper's model).
        #[arg(long, default_value = "projective", value_parser = ["projective", "uniform"])]
        weighting: String,
        /// Render from this Camera prim (default: the RenderSettings camera,
        /// else the first; with none, a camera framing the stage).
        #[arg(long, value_name = "PATH")]
        camera: Option<String>,
        /// Stratified shadow rays per area light (sphere, rect, disk) at
        /// each shaded point: soft shadows.
        #[arg(long, default_value_t = fragtex_render::frame::DEFAULT_LIGHT_SAMPLES)]
        light_samples: u32,
        /// Occlusion rays of a dome light's ambient light at each shaded
        /// point (0: unoccluded ambient).
        #[arg(long, default_value_t = fragtex_render::frame::DEFAULT_DOME_SAMPLES)]
        dome_samples: u32,
        /// Crop window X0 Y0 X1 Y1 (pixels, X1/Y1 exclusive); the output is
        /// the window only.
        #[arg(long, num_args = 4, value_names = ["X0", "Y0", "X1", "Y1"])]
        region: Option<Vec<u32>>,
        /// USD time code to read time-sampled attributes at (default: the
        /// stage's startTimeCode, else the earliest samples).
        #[arg(long, allow_negative_numbers = true)]
        time: Option<f64>,
        /// Worker threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// Deepest 2x2 subdivision of pixels that are not one quad.
        #[arg(long, default_value_t = 3)]
        max_depth: u32,
        /// Keep one quad a pixel on curved surfaces (the method as
        /// published): no centre ray testing whether the quad fits, no split
        /// where it misplaces more than delta of its area.
        #[arg(long)]
        no_curvature_split: bool,
        /// Look every pixel's quad up alone: no side shared with the left
        /// neighbour's lookup (the same colours to rounding, slower; for
        /// side-by-side timing).
        #[arg(long)]
        no_shared_sides: bool,
        /// filter_footprint work budget per pixel quad (see the library docs).
        #[arg(long, default_value_t = fragtex_render::frame::DEFAULT_RENDER_BUDGET)]
        budget: u32,
        /// PNG bits per channel: 8 or 16.
        #[arg(long, default_value_t = 8)]
        png_bits: u8,
        /// Cap on resident texture memory, MiB (all textures share it;
        /// at least 4).
        #[arg(long, default_value_t = 1024)]
        max_texture_memory_mb: u64,
        #[command(flatten)]
        open: OpenArgs,
        /// Write render statistics as JSON.
        #[arg(long)]
        stats: Option<PathBuf>,
        /// No progress bar, no warnings, no summary.
        #[arg(short, long)]
        quiet: bool,
        #[command(flatten)]
        load: SceneLoadArgs,
    },
    /// What accuracy costs in time: render references and every method of
    /// the comparison, write docs/study/results.csv, tables and plots
    /// (see `fragtex_render::study`; `scripts/study.sh` builds the external hosts).
    Study(StudyArgs),
    /// Build a texture's tree (PNG, JPEG, EXR, SVG) and write it as a packed
    /// .ftree file, which renders and the C ABI open in place (memory-mapped).
    Pack {
        input: PathBuf,
        /// Output packed tree (.ftree).
        #[arg(short, long)]
        output: PathBuf,
        /// Sampling depth of an SVG texture (raster trees reach every texel).
        #[arg(long)]
        depth: Option<u8>,
        /// Integer samples are linear data, not sRGB.
        #[arg(long, conflicts_with = "srgb")]
        raw: bool,
        /// Integer samples are sRGB-encoded (the default).
        #[arg(long)]
        srgb: bool,
        #[command(flatten)]
        open: OpenArgs,
    },
    /// Print what the scene loader understood, in world space; for a .ftree
    /// file, its header, counts and validation result (non-zero exit if bad).
    Inspect {
        scene: PathBuf,
        /// JSON output (the only format).
        #[arg(long)]
        json: bool,
        /// USD time code to read the scene at (as `render --time`).
        #[arg(long, allow_negative_numbers = true)]
        time: Option<f64>,
        /// Image width for `camera.resolution` (as `render --width`).
        #[arg(long)]
        width: Option<u32>,
        /// Image height for `camera.resolution` (as `render --height`).
        #[arg(long)]
        height: Option<u32>,
        /// Report as rendered from this Camera prim.
        #[arg(long, value_name = "PATH")]
        camera: Option<String>,
        #[command(flatten)]
        load: SceneLoadArgs,
        #[command(flatten)]
        open: OpenArgs,
    },
}

/// How `.ftree` files are opened.
#[derive(clap::Args)]
struct OpenArgs {
    /// Threads that validate a .ftree file while it opens: 0 one per core,
    /// at most 64 (the library's default is 1; this command's: render's
    /// --threads when given, else 0).
    #[arg(long, value_name = "N",
          value_parser = clap::value_parser!(u32).range(0..=i64::from(fragtex::packed::MAX_OPEN_THREADS)))]
    open_threads: Option<u32>,
}

impl OpenArgs {
    /// Make the setting the process's (before anything opens a file):
    /// `--open-threads`, else `threads` (a render's `--threads`, so a
    /// render held to T threads, as the farm's workers are, opens files on
    /// T too), else one per core.
    fn apply(&self, threads: Option<usize>) {
        let n = self.open_threads.unwrap_or_else(|| {
            threads.map_or(0, |t| {
                t.clamp(1, fragtex::packed::MAX_OPEN_THREADS as usize) as u32
            })
        });
        fragtex::packed::set_open_threads(n);
    }
}

/// How a USD scene is loaded (`fragtex_render::scene::isolate`).
#[derive(clap::Args)]
struct SceneLoadArgs {
    /// Load the scene in this process, not in the isolated child process
    /// (for trusted files: saves a process start; the in-process checks
    /// still run). Also FRAGTEX_SCENE_ISOLATION=off.
    #[arg(long)]
    trusted_scene: bool,
    /// Wall-clock limit of an isolated scene load, seconds.
    #[arg(long, default_value_t = 120.0, value_name = "SECS")]
    scene_timeout: f64,
    /// Memory limit of an isolated scene load, MiB (default: 4096, or 3/4
    /// of physical memory if less).
    #[arg(long, value_name = "MIB")]
    scene_memory: Option<u64>,
}

impl SceneLoadArgs {
    fn options(&self) -> Result<LoadOptions, String> {
        let mut o = LoadOptions::default().with_env();
        if self.trusted_scene {
            o.isolation = Isolation::InProcess;
        }
        if !(self.scene_timeout.is_finite() && self.scene_timeout > 0.0) {
            return Err(format!(
                "--scene-timeout must be > 0 seconds, got {}",
                self.scene_timeout
            ));
        }
        o.time_limit = Duration::from_secs_f64(self.scene_timeout.min(1e9));
        if let Some(m) = self.scene_memory {
            if m == 0 {
                return Err("--scene-memory must be > 0 MiB".into());
            }
            o.memory_limit = m.saturating_mul(1 << 20);
        }
        if o.isolation == Isolation::Child {
            o.loader = Some(
                Loader::this_command()
                    .map_err(|e| format!("cannot find this executable to load the scene: {e}"))?,
            );
        }
        Ok(o)
    }

    /// Load `path` read at USD time code `time` (`None`: the stage's
    /// start).
    fn load(&self, path: &Path, time: Option<f64>) -> Result<Scene, String> {
        let mut o = self.options()?;
        o.time = time;
        Ok(isolate::load(path, &o)?)
    }
}

#[derive(clap::Args)]
struct StudyArgs {
    /// Reduced settings (128x96 horizon, 2 textures, fewer sweeps).
    #[arg(long)]
    quick: bool,
    /// Output directory.
    #[arg(long, default_value = "docs/study")]
    out: PathBuf,
    /// Markdown file whose generated section is replaced.
    #[arg(long, default_value = "docs/study.md")]
    doc: PathBuf,
    /// Don't touch the Markdown file.
    #[arg(long)]
    no_doc: bool,
    /// Directory of horizon.usda and objects.usda.
    #[arg(long, default_value = "examples/scenes")]
    scenes: PathBuf,
    /// Threads of every timed method.
    #[arg(long, default_value_t = 1)]
    threads: usize,
    /// Reference strata per side.
    #[arg(long, default_value_t = 64)]
    ref_n: u32,
    /// Horizon image width and height (default 512x384, quick 128x96).
    #[arg(long, num_args = 2, value_names = ["W", "H"])]
    size: Option<Vec<u32>>,
    /// Textures: checker, checker_svg, zoneplate, photo (comma-separated).
    #[arg(long, value_delimiter = ',')]
    textures: Option<Vec<String>>,
    /// The examples/oiio_host executable (skipped if not given).
    #[arg(long)]
    oiio_host: Option<PathBuf>,
    /// The povray executable (default: `povray` if on PATH).
    #[arg(long)]
    povray: Option<PathBuf>,
    /// Skip POV-Ray.
    #[arg(long)]
    no_povray: bool,
    #[arg(long)]
    no_objects: bool,
    #[arg(long)]
    no_memory: bool,
    #[arg(long)]
    no_scaling: bool,
    /// Rounds of the interleaved fragtex δ=0.05 / OpenImageIO aniso-16
    /// timing per raster texture (default 7, quick 3; 0 skips it; needs
    /// --oiio-host).
    #[arg(long, value_name = "N")]
    head_to_head_rounds: Option<u32>,
    #[command(flatten)]
    open: OpenArgs,
}

fn study(a: StudyArgs) -> Result<(), String> {
    use fragtex_render::study::{StudyOptions, textures::StudyTexture};
    let mut o = if a.quick {
        StudyOptions::quick(a.out)
    } else {
        StudyOptions::full(a.out)
    };
    o.command = std::env::args().collect::<Vec<_>>().join(" ");
    o.doc = (!a.no_doc).then_some(a.doc);
    o.scenes = a.scenes;
    o.threads = a.threads.max(1);
    o.ref_n = a.ref_n.max(1);
    if let Some(s) = a.size {
        (o.width, o.height) = (s[0].max(8), s[1].max(8));
    }
    if let Some(t) = a.textures {
        o.textures = t
            .iter()
            .map(|s| StudyTexture::from_slug(s).ok_or_else(|| format!("unknown texture {s:?}")))
            .collect::<Result<_, _>>()?;
    }
    o.oiio_host = a.oiio_host;
    o.povray = match a.povray {
        _ if a.no_povray => None,
        Some(p) => Some(p),
        None => std::env::var_os("PATH").and_then(|path| {
            std::env::split_paths(&path)
                .map(|d| d.join("povray"))
                .find(|p| p.is_file())
        }),
    };
    o.objects = !a.no_objects;
    o.memory = !a.no_memory;
    o.scaling = !a.no_scaling;
    if let Some(n) = a.head_to_head_rounds {
        o.head_to_head_rounds = n;
    }
    let s = fragtex_render::study::run(&o)?;
    eprintln!(
        "study: {} frames judged in {:.0} s; wrote {}/results.csv",
        s.rows.len(),
        s.seconds,
        o.out.display()
    );
    Ok(())
}

fn main() -> ExitCode {
    let args: Vec<OsString> = std::env::args_os().collect();
    // the isolated scene loader's child (hidden: not a clap subcommand, so
    // the child starts without parsing the whole command line)
    if args.get(1).is_some_and(|a| a == isolate::SUBCOMMAND) {
        return isolate::serve(&args[2..]);
    }
    // Output into a closed pipe (`fragtex inspect x.usda | head`) ends the
    // command quietly, as other Unix tools do, not with println!'s panic.
    // Only here: the loader child above reports write errors itself.
    // SAFETY: no other thread runs yet, and SIG_DFL is a valid disposition.
    #[cfg(unix)]
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = Cli::parse_from(args);
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("fragtex: error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn image_size(scene: &Scene, w: Option<u32>, h: Option<u32>) -> (u32, u32) {
    scene.image_size(w, h)
}

fn run(cli: Cli) -> Result<(), String> {
    match &cli.cmd {
        Cmd::Render { open, threads, .. } => open.apply(*threads),
        Cmd::Pack { open, .. } | Cmd::Inspect { open, .. } => open.apply(None),
        Cmd::Study(a) => a.open.apply(None),
    }
    match cli.cmd {
        Cmd::Study(a) => study(a),
        Cmd::Pack {
            input,
            output,
            depth,
            raw,
            srgb: _,
            open: _,
        } => pack(&input, &output, depth, raw),
        Cmd::Inspect { scene, .. } if fragtex::packed::is_packed_path(&scene) => {
            inspect_packed(&scene)
        }
        Cmd::Inspect {
            scene,
            time,
            width,
            height,
            camera,
            load,
            ..
        } => {
            let mut s = load.load(&scene, time)?;
            if let Some(c) = &camera {
                s.select_camera(c)?;
            }
            let v = inspect(&s, width, height)?;
            println!(
                "{}",
                serde_json::to_string_pretty(&v).map_err(|e| e.to_string())?
            );
            Ok(())
        }
        Cmd::Render {
            scene,
            output,
            width,
            height,
            delta,
            filter,
            weighting,
            camera,
            no_curvature_split,
            no_shared_sides,
            light_samples,
            dome_samples,
            region,
            time,
            threads,
            max_depth,
            budget,
            png_bits,
            max_texture_memory_mb,
            stats,
            quiet,
            load,
            open: _,
        } => {
            let ext = output
                .extension()
                .and_then(|e| e.to_str())
                .unwrap_or("")
                .to_ascii_lowercase();
            if ext != "png" && ext != "exr" {
                return Err(format!("{}: output must be .png or .exr", output.display()));
            }
            if png_bits != 8 && png_bits != 16 {
                return Err(format!("--png-bits must be 8 or 16, got {png_bits}"));
            }
            let cache = fragtex::texture::cache::TextureCache::global();
            cache
                .set_max_bytes(max_texture_memory_mb.saturating_mul(1 << 20))
                .map_err(|e| format!("--max-texture-memory-mb: {e}"))?;
            let t_load = std::time::Instant::now();
            let mut s = load.load(&scene, time)?;
            if let Some(c) = &camera {
                s.select_camera(c)?;
            }
            let load_s = t_load.elapsed().as_secs_f64();
            if !quiet {
                for w in &s.warnings {
                    eprintln!("fragtex: warning: {w}");
                }
            }
            let (w, h) = image_size(&s, width, height);
            let opts = RenderOptions {
                width: w,
                height: h,
                delta,
                filter,
                region: region.map(|r| [r[0], r[1], r[2], r[3]]),
                max_depth: max_depth.min(8),
                threads,
                seed: 1,
                budget,
                light_samples,
                dome_samples,
                weighting: if weighting == "uniform" {
                    fragtex::Weighting::Uniform
                } else {
                    fragtex::Weighting::Projective
                },
                split_curved: !no_curvature_split,
                shared_sides: !no_shared_sides,
            };
            let rows = opts.region.map_or(h, |r| r[3].saturating_sub(r[1]));
            let bar = (!quiet && std::io::stderr().is_terminal()).then(|| {
                let b = indicatif::ProgressBar::new(u64::from(rows));
                b.set_style(
                    indicatif::ProgressStyle::with_template(
                        "{bar:40} {pos}/{len} rows {elapsed}/{eta}",
                    )
                    .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
                );
                b
            });
            let tick = || {
                if let Some(b) = &bar {
                    b.inc(1);
                }
            };
            let (img, mut st) = render(&s, &opts, Some(&tick))?;
            if let Some(b) = bar {
                b.finish_and_clear();
            }
            let t_write = std::time::Instant::now();
            write_image(&img, &output, png_bits)?;
            let write_s = t_write.elapsed().as_secs_f64();
            if let Some(p) = stats {
                let mut v = serde_json::to_value(&st).map_err(|e| e.to_string())?;
                v["time_s"]["load_scene"] = json!(load_s);
                v["scene_loaded_in"] = json!(match load.options()?.isolation {
                    Isolation::Child => "child process",
                    Isolation::InProcess => "this process",
                });
                v["time_s"]["write_image"] = json!(write_s);
                v["scene"] = json!(scene.display().to_string());
                v["time_code"] = json!(time);
                v["output"] = json!(output.display().to_string());
                v["peak_rss_bytes"] = json!(peak_rss_bytes());
                cache.trim();
                let c = cache.stats();
                v["texture_cache"] = json!({
                    "max_bytes": c.max_bytes,
                    "textures": c.textures,
                    "hits": c.hits,
                    "misses": c.misses,
                    "evictions": c.evictions,
                    "evicted_bytes": c.evicted_bytes,
                    "resident_bytes": c.resident_bytes,
                    "peak_resident_bytes": c.peak_resident_bytes,
                    "pinned": c.pinned,
                    "load_s": c.load_seconds,
                });
                std::fs::write(
                    &p,
                    serde_json::to_string_pretty(&v).map_err(|e| e.to_string())?,
                )
                .map_err(|e| format!("{}: {e}", p.display()))?;
            }
            if !quiet {
                for w in st.warnings.iter().skip(s.warnings.len()) {
                    eprintln!("fragtex: warning: {w}");
                }
                st.warnings.clear();
                let more = |n: u64, what: &str| {
                    if n > 0 {
                        format!(" + {n} {what}")
                    } else {
                        String::new()
                    }
                };
                eprintln!(
                    "fragtex: {}x{} {} in {:.3} s ({} corner{} + {} subdivision{} + {} sample + {} shadow{}{} rays, {} lookups, {:.1} fragments/lookup{}, {} pixels subdivided{}) -> {}",
                    img.width,
                    img.height,
                    st.filter,
                    st.time_s.total,
                    st.rays.corner,
                    more(st.rays.region_edge, "region edge"),
                    st.rays.subdivision,
                    more(st.rays.probe, "curvature probe"),
                    st.rays.sample,
                    st.rays.shadow,
                    more(st.rays.continuation, "continuation"),
                    more(st.rays.ambient, "ambient"),
                    st.lookups,
                    st.mean_fragments,
                    if st.shared_side_pieces > 0 {
                        format!(", {} side pieces shared", st.shared_side_pieces)
                    } else {
                        String::new()
                    },
                    st.pixels_subdivided,
                    if st.pixels_curved > 0 {
                        format!(", {} of them for curvature", st.pixels_curved)
                    } else {
                        String::new()
                    },
                    output.display()
                );
            }
            Ok(())
        }
    }
}

fn write_image(img: &Image, path: &Path, bits: u8) -> Result<(), String> {
    fragtex_render::output::write_image(&img.pixels, img.width, img.height, path, bits)
}

/// Peak resident set of this process (`VmHWM` in /proc/self/status), bytes;
/// `None` where the kernel does not report it.
fn peak_rss_bytes() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

fn pack(input: &Path, output: &Path, depth: Option<u8>, raw: bool) -> Result<(), String> {
    use fragtex::packed::{self, Encoding};
    let ext = input
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    if !packed::is_packed_path(output) {
        return Err(format!("{}: output must be .ftree", output.display()));
    }
    if depth.is_some() && ext != "svg" {
        return Err("--depth applies to SVG input only (raster trees reach every texel)".into());
    }
    let space = if raw {
        fragtex::ColourSpace::Linear
    } else {
        fragtex::ColourSpace::Srgb
    };
    let encoding = match ext.as_str() {
        "exr" => Encoding::Float,
        _ if raw => Encoding::Linear,
        _ => Encoding::Srgb,
    };
    let t0 = std::time::Instant::now();
    let opts = fragtex::load::LoadOptions {
        colour_space: space,
        vector_depth: depth,
    };
    let texture = fragtex::load::load_texture(input, &opts, None).map_err(|e| e.to_string())?;
    packed::save(&texture, encoding, output).map_err(|e| e.to_string())?;
    let tree = texture.tree();
    eprintln!(
        "fragtex: {} x {}, {} channels, {} layout{}, {} bytes in {:.2} s -> {}",
        tree.width(),
        tree.height(),
        tree.channels(),
        if tree.is_dense() { "dense" } else { "record" },
        if texture.prefix_tables().is_some() {
            " with prefix tables"
        } else {
            ""
        },
        std::fs::metadata(output).map_or(0, |m| m.len()),
        t0.elapsed().as_secs_f64(),
        output.display()
    );
    Ok(())
}

/// Header, counts and validation of a packed tree, as JSON on stdout; a bad
/// file still prints what its header says, then fails with the reason.
fn inspect_packed(path: &Path) -> Result<(), String> {
    use fragtex::packed::{self, HEADER_SIZE, Header, MAX_SECTIONS, SECTION_ENTRY};
    // the header and the longest section table there can be
    const HEAD: u64 = (HEADER_SIZE + MAX_SECTIONS as usize * SECTION_ENTRY) as u64;
    let mut head = Vec::with_capacity(HEAD as usize);
    let file_len = {
        use std::io::Read;
        let f = std::fs::File::open(path).map_err(|e| format!("{}: {e}", path.display()))?;
        let len = f
            .metadata()
            .map_err(|e| format!("{}: {e}", path.display()))?
            .len();
        f.take(HEAD)
            .read_to_end(&mut head)
            .map_err(|e| format!("{}: {e}", path.display()))?;
        len
    };
    let header = Header::parse(&head, file_len).map_err(|r| format!("{}: {r}", path.display()))?;
    let sections: Vec<Value> = header
        .sections
        .iter()
        .map(|s| {
            json!({
                "kind": s.kind.name(),
                "offset": s.offset,
                "bytes": s.len,
                "crc32": format!("{:08x}", s.crc),
            })
        })
        .collect();
    let mut v = json!({
        "file": path.display().to_string(),
        "file_bytes": file_len,
        "version": format!("{}.{}", header.version_major, header.version_minor),
        "channels": header.channels,
        "width": header.width,
        "height": header.height,
        "depth": header.depth,
        "source": format!("{:?}", header.source).to_lowercase(),
        "encoding": header.encoding.name(),
        "flags": header.flags,
        "layout": if header.is_dense() { "dense" } else { "records" },
        "prefix_tables": header.has_tables(),
        "sections": sections,
        "bytes_per_texel": file_len as f64 / (f64::from(header.width) * f64::from(header.height)),
    });
    let t0 = std::time::Instant::now();
    let result = packed::open(path);
    v["validate_s"] = json!(t0.elapsed().as_secs_f64());
    v["open_threads"] = json!(packed::open_thread_count());
    match result {
        Ok(texture) => {
            let tree = texture.tree();
            v["valid"] = json!(true);
            v["squares_stored"] = json!(tree.node_count());
            v["leaves"] = json!(tree.leaf_count());
            v["mean"] = json!(&tree.mean()[..usize::from(tree.channels())]);
            println!(
                "{}",
                serde_json::to_string_pretty(&v).map_err(|e| e.to_string())?
            );
            Ok(())
        }
        Err(e) => {
            v["valid"] = json!(false);
            v["error"] = json!(e.to_string());
            println!(
                "{}",
                serde_json::to_string_pretty(&v).map_err(|e| e.to_string())?
            );
            Err(e.to_string())
        }
    }
}

fn v3(v: glam::DVec3) -> Value {
    json!([v.x, v.y, v.z])
}

/// The loader's understanding, world space. Matrices are given in USD's
/// row-vector layout (`rows[3]` is the translation), like
/// `Gf.Matrix4d` from `ComputeLocalToWorldTransform`. `camera.resolution`
/// is the image size a render with `--width`/`--height` (each optional)
/// would have.
fn inspect(s: &Scene, width: Option<u32>, height: Option<u32>) -> Result<Value, String> {
    let mut prims = Vec::new();
    let mut member_of = vec![None; s.prims.len()];
    for proto in &s.prototypes {
        for &i in &proto.prims {
            if let Some(m) = member_of.get_mut(i as usize) {
                *m = Some(proto.path.clone());
            }
        }
    }
    for (index, p) in s.prims.iter().enumerate() {
        let m = p.to_world;
        let mut o = json!({
            "path": p.path,
            "type": p.shape.type_name(),
            "world_transform": m.to_cols_array_2d(),
            "mapping": p.mapping,
            "material": {
                "path": p.material.path,
                "diffuse": p.material.diffuse,
            },
        });
        match &p.shape {
            Shape::Mesh(mesh) => {
                o["points_world"] = json!(
                    mesh.points
                        .iter()
                        .map(|q| v3(m.transform_point3(*q)))
                        .collect::<Vec<_>>()
                );
                o["triangles"] = json!(mesh.triangles.len());
                let mut charts = mesh.charts.clone();
                charts.sort_unstable();
                charts.dedup();
                o["charts"] = json!(charts.len());
                if let Some((interp, vals)) = &mesh.st_flat {
                    o["st"] = json!({
                        "interpolation": interp,
                        "values": vals.iter().map(|v| [v.x, v.y]).collect::<Vec<_>>(),
                    });
                }
            }
            Shape::Sphere { radius } => {
                o["radius"] = json!(radius);
                o["centre_world"] = v3(m.transform_point3(glam::DVec3::ZERO));
            }
            Shape::Cylinder {
                radius,
                height,
                axis,
            } => {
                o["radius"] = json!(radius);
                o["height"] = json!(height);
                o["axis"] = json!(axis);
            }
            Shape::Plane {
                width,
                length,
                axis,
                infinite,
            } => {
                o["width"] = json!(width);
                o["length"] = json!(length);
                o["axis"] = json!(axis);
                o["infinite"] = json!(infinite);
            }
        }
        let mat = &p.material;
        if let Some(t) = &mat.texture {
            o["material"]["texture"] = texture_json(t);
        }
        match &mat.opacity {
            None => {}
            Some(Opacity::Constant(v)) => o["material"]["opacity"] = json!(v),
            Some(Opacity::Texture { texture, channel }) => {
                let mut t = texture_json(texture);
                t["channel"] = json!(format!("{channel:?}").to_lowercase());
                o["material"]["opacity"] = t;
            }
        }
        if mat.opacity.is_some() {
            o["material"]["opacity_threshold"] = json!(mat.opacity_threshold);
            o["material"]["cutout"] = json!(mat.is_cutout());
        }
        match &mat.emission {
            None => {}
            Some(ColourInput::Constant(e)) => o["material"]["emission"] = json!(e),
            Some(ColourInput::Texture(t)) => o["material"]["emission"] = texture_json(t),
        }
        if let Some(t) = &mat.normal_map {
            o["material"]["normal_map"] = texture_json(t);
        }
        if let Some(proto) = &member_of[index] {
            // to_world is in the prototype root's space
            o["prototype"] = json!(proto);
        }
        prims.push(o);
    }
    let (w, h) = image_size(s, width, height);
    let mut camera = camera_json(&s.camera, w, h)?;
    camera["default"] = json!(s.default_camera);
    let cameras = s
        .cameras
        .iter()
        .map(|c| camera_json(c, w, h))
        .collect::<Result<Vec<_>, _>>()?;
    let lights: Vec<Value> = s
        .lights
        .iter()
        .map(|l| {
            let mut o = json!({
                "path": l.path,
                "type": l.kind.type_name(),
                "radiance": l.radiance,
                "shadows": l.shadows,
            });
            match &l.kind {
                LightKind::Distant { to_light } => o["to_light"] = v3(*to_light),
                LightKind::Sphere { position, radius } => {
                    o["position"] = v3(*position);
                    o["radius"] = json!(radius);
                }
                LightKind::Rect {
                    to_world,
                    width,
                    height,
                } => {
                    o["world_transform"] = json!(to_world.to_cols_array_2d());
                    o["width"] = json!(width);
                    o["height"] = json!(height);
                }
                LightKind::Disk { to_world, radius } => {
                    o["world_transform"] = json!(to_world.to_cols_array_2d());
                    o["radius"] = json!(radius);
                }
            }
            o
        })
        .collect();
    let dome = s.dome.as_ref().map(|d| {
        json!({
            "path": d.path,
            "radiance": d.radiance,
            "texture": d.texture.as_ref().map(texture_json),
            "world_transform": d.to_world.to_cols_array_2d(),
            "shadows": d.shadows,
        })
    });
    let instancing = json!({
        "prototypes": s.prototypes.iter().map(|p| json!({
            "path": p.path,
            "prims": p.prims.iter().map(|&i| s.prims[i as usize].path.clone()).collect::<Vec<_>>(),
        })).collect::<Vec<_>>(),
        "instances": s.instances.iter().map(|i| json!({
            "path": i.path,
            "prototype": s.prototypes.get(i.prototype as usize).map(|p| p.path.clone()),
            "world_transform": i.to_world.to_cols_array_2d(),
        })).collect::<Vec<_>>(),
    });
    let mats = || s.prims.iter().map(|p| &p.material);
    Ok(json!({
        "source": s.source.display().to_string(),
        "prims": prims,
        "camera": camera,
        "cameras": cameras,
        "lights": lights,
        "dome": dome,
        "instancing": instancing,
        "effects": {
            "shading": s.is_lit(),
            "shadows": s.lights.iter().any(|l| l.shadows) || s.dome.as_ref().is_some_and(|d| d.shadows),
            "area_lights": s.lights.iter().filter(|l| l.kind.is_area()).count(),
            "dome": s.dome.is_some(),
            "cutouts": mats().any(|m| m.is_cutout()),
            "transparency": mats().any(|m| m.opacity.is_some() && !m.is_cutout()),
            "emission": mats().any(|m| m.emission.is_some()),
            "normal_maps": mats().any(|m| m.normal_map.is_some()),
            "instances": s.instances.len(),
            "default_camera": s.default_camera,
        },
        "warnings": s.warnings,
    }))
}

/// A camera as `inspect` reports it, bound to a `w x h` image.
fn camera_json(c: &fragtex_render::camera::CameraDesc, w: u32, h: u32) -> Result<Value, String> {
    let cam = Camera::from_usd(c, w, h)?;
    Ok(json!({
        "path": c.path,
        "world_transform": c.to_world.to_cols_array_2d(),
        "focal_length": c.focal_length,
        "horizontal_aperture": c.horizontal_aperture,
        "vertical_aperture": c.vertical_aperture,
        "horizontal_aperture_offset": c.horizontal_aperture_offset,
        "vertical_aperture_offset": c.vertical_aperture_offset,
        "clipping_range": c.clipping_range,
        "projection": format!("{:?}", c.projection).to_lowercase(),
        "resolution": [w, h],
        "eye": v3(cam.eye),
        "forward": v3(cam.forward),
        "right": v3(cam.right),
        "up": v3(cam.up),
        "tan_half_fov": [cam.tan_half_w, cam.tan_half_h],
        "fov_deg": cam.fov_deg(),
    }))
}

/// A texture input as `inspect` reports it.
fn texture_json(t: &TextureRef) -> Value {
    json!({
        "shader": t.shader,
        "file": t.authored,
        "resolved": t.file.display().to_string(),
        "exists": t.file.exists(),
        "wrap": [wrap_name(t.wrap[0]), wrap_name(t.wrap[1])],
        "fallback": t.fallback,
        "scale": t.scale,
        "bias": t.bias,
        "colour_space": format!("{:?}", t.colour_space),
        "varname": t.varname,
        "transform2d": t.transform,
    })
}

fn wrap_name(w: fragtex::Wrap) -> &'static str {
    match w {
        fragtex::Wrap::Repeat => "repeat",
        fragtex::Wrap::Clamp => "clamp",
        fragtex::Wrap::Mirror => "mirror",
        fragtex::Wrap::Black => "black",
    }
}
