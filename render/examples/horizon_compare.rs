//! The horizon benchmark (shared/docs/horizon.md): render with each filter
//! and report frame time and RMSE against an `N x N` supersampled reference,
//! over the pixels below the horizon (rows j >= 109) and over all pixels.
//!
//! ```text
//! cargo run --release --example horizon_compare [SCENE] [N] [THREADS]
//! # defaults: examples/scenes/horizon.usda 16 1
//! ```
//!
//! `FRAGTEX_BUDGETS=16384,1024` also times the fragment filter at those
//! `filter_footprint` budgets.

use std::path::PathBuf;

use fragtex_render::frame::{Filter, Image, RenderOptions, render};

fn rmse(a: &Image, b: &Image, first_row: u32) -> f64 {
    let mut s = 0.0;
    let mut n = 0.0;
    for j in first_row..a.height {
        for i in 0..a.width {
            let k = (j * a.width + i) as usize;
            let d = f64::from(a.pixels[k][0]) - f64::from(b.pixels[k][0]);
            s += d * d;
            n += 1.0;
        }
    }
    (s / n).sqrt()
}

fn main() -> Result<(), String> {
    let args: Vec<String> = std::env::args().collect();
    let scene = args
        .get(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("examples/scenes/horizon.usda"));
    let n: u32 = args.get(2).and_then(|a| a.parse().ok()).unwrap_or(16);
    let threads: usize = args.get(3).and_then(|a| a.parse().ok()).unwrap_or(1);
    let s = fragtex_render::scene::usd::load(&scene)?;
    let opts = |filter| RenderOptions {
        width: 512,
        height: 384,
        filter,
        threads: Some(threads),
        ..RenderOptions::default()
    };
    let (reference, rs) = render(&s, &opts(Filter::Supersample(n)), None)?;
    println!(
        "{}: reference supersample:{n} in {:.2} s ({threads} thread(s))",
        scene.display(),
        rs.time_s.total
    );
    println!("filter       below-horizon RMSE  all RMSE   time s   lookups  mean fragments");
    for f in [
        Filter::Point,
        Filter::Bilinear,
        Filter::Mip,
        Filter::Fragment,
    ] {
        let (img, st) = render(&s, &opts(f), None)?;
        println!(
            "{:<12} {:>18.4} {:>9.4} {:>8.2} {:>9} {:>15.1}",
            f.to_string(),
            rmse(&img, &reference, 109),
            rmse(&img, &reference, 0),
            st.time_s.total,
            st.lookups,
            st.mean_fragments
        );
    }
    let budgets = std::env::var("FRAGTEX_BUDGETS").unwrap_or_default();
    for b in budgets
        .split(',')
        .filter_map(|b| b.trim().parse::<u32>().ok())
    {
        let o = RenderOptions {
            budget: b,
            ..opts(Filter::Fragment)
        };
        let (img, st) = render(&s, &o, None)?;
        println!(
            "{:<12} {:>18.4} {:>9.4} {:>8.2} {:>9} {:>15.1}",
            format!("budget {b}"),
            rmse(&img, &reference, 109),
            rmse(&img, &reference, 0),
            st.time_s.total,
            st.lookups,
            st.mean_fragments
        );
    }
    Ok(())
}
