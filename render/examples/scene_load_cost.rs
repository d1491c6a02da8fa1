//! What isolation costs: each scene loaded in-process and in the isolated
//! child process (`scene::isolate`), side by side in one run, plus the
//! in-process checks alone (`scene::guard`) and the size of the reply the
//! child sends. Medians of `--runs` loads (default 15).
//!
//! ```text
//! cargo build --release -p fragtex-render --features cli --bin fragtex
//! cargo run --release -p fragtex-render --example scene_load_cost -- \
//!     --loader target/release/fragtex examples/scenes/*.usda
//! ```
//!
//! `--loader` is the `fragtex` command (run with its hidden `__load-scene`
//! subcommand) or a `fragtex-scene-loader` executable. Recorded in
//! `docs/fuzzing.md`.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use fragtex_render::scene::guard::{self, Limits};
use fragtex_render::scene::isolate::{self, Isolation, LoadOptions, Loader};

fn median(mut v: Vec<Duration>) -> Duration {
    v.sort();
    v[v.len() / 2]
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

fn main() -> Result<(), String> {
    let mut args = std::env::args().skip(1);
    let mut loader = PathBuf::from("target/release/fragtex");
    let mut runs = 15usize;
    let mut scenes = Vec::new();
    while let Some(a) = args.next() {
        match a.as_str() {
            "--loader" => loader = args.next().ok_or("--loader needs a path")?.into(),
            "--runs" => {
                runs = args
                    .next()
                    .and_then(|r| r.parse().ok())
                    .filter(|&r| r > 0)
                    .ok_or("--runs needs a count > 0")?
            }
            _ => scenes.push(PathBuf::from(a)),
        }
    }
    if scenes.is_empty() {
        return Err("usage: scene_load_cost [--loader PATH] [--runs N] SCENE...".into());
    }
    let is_loader_exe = loader
        .file_name()
        .is_some_and(|n| n.to_string_lossy().starts_with(isolate::LOADER_NAME));
    let child = LoadOptions {
        loader: Some(if is_loader_exe {
            Loader::executable(&loader)
        } else {
            Loader {
                program: loader.clone(),
                args: vec![isolate::SUBCOMMAND.into()],
            }
        }),
        ..LoadOptions::default()
    };
    let in_process = LoadOptions {
        isolation: Isolation::InProcess,
        ..child.clone()
    };
    println!("| scene | checks | in-process load | child load | extra | reply |");
    println!("|---|---|---|---|---|---|");
    for s in &scenes {
        let name = s.file_name().map_or(s.display().to_string(), |n| {
            n.to_string_lossy().into_owned()
        });
        let bytes = std::fs::read(s).map_err(|e| format!("{}: {e}", s.display()))?;
        let format = guard::registry_format(&s.display().to_string(), &bytes);
        let (mut check, mut inproc, mut isolated) = (Vec::new(), Vec::new(), Vec::new());
        let mut reply = 0;
        for _ in 0..runs {
            let t = Instant::now();
            guard::check_layer(&bytes, format, &Limits::default(), &|_| false)
                .map_err(|e| format!("{name}: {e}"))?;
            check.push(t.elapsed());
            // alternate, so load drift on a shared machine hits both alike
            let t = Instant::now();
            load(s, &in_process)?;
            inproc.push(t.elapsed());
            let t = Instant::now();
            let scene = load(s, &child)?;
            isolated.push(t.elapsed());
            reply = postcard::to_allocvec(&Ok::<_, String>(scene))
                .map_err(|e| e.to_string())?
                .len();
        }
        let (c, i, k) = (median(check), median(inproc), median(isolated));
        println!(
            "| {name} | {:.3} ms | {:.2} ms | {:.2} ms | {:+.2} ms | {:.1} KB |",
            ms(c),
            ms(i),
            ms(k),
            ms(k) - ms(i),
            reply as f64 / 1024.0
        );
    }
    Ok(())
}

fn load(s: &Path, o: &LoadOptions) -> Result<fragtex_render::scene::Scene, String> {
    isolate::load(s, o).map_err(|e| e.to_string())
}
