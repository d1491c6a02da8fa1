//! Memory and build time of vector texture trees against depth: a disc of
//! radius 0.4 (a 4096-gon), depths 8 to 20 (or those given on the command
//! line). Node counts grow ~2x per level (with the outline), not 4x (with
//! the area).
//!
//!     cargo run --release --example vector_memory [depth ...]

use std::time::Instant;

use fragtex::texture::vector::{VectorTexture, build_vector_tree};

fn main() {
    let depths: Vec<u8> = {
        let args: Vec<u8> = std::env::args()
            .skip(1)
            .filter_map(|a| a.parse().ok())
            .collect();
        if args.is_empty() {
            vec![8, 10, 12, 14, 16, 18, 20]
        } else {
            args
        }
    };
    let radius = 0.4;
    let tex = VectorTexture::disc([0.5, 0.5], radius, 4096, [1.0, 0.0, 0.0, 0.0], [0.0; 4], 1);
    let outline = std::f64::consts::TAU * radius;
    println!("disc r = {radius}, 4096 segments, 1 channel");
    println!(
        "{:>5} {:>12} {:>14} {:>10} {:>9} {:>16} {:>18}",
        "depth", "nodes", "tree bytes", "MB", "build s", "nodes/(L 2^d)", "grey f32 raster MB"
    );
    let mut prev: Option<(u8, usize)> = None;
    for depth in depths {
        let t0 = Instant::now();
        let tree = match build_vector_tree(&tex, depth, None) {
            Ok(t) => t,
            Err(e) => {
                println!("{depth:>5} error: {e}");
                continue;
            }
        };
        let secs = t0.elapsed().as_secs_f64();
        let per = tree.node_count() as f64 / (outline * f64::from(depth).exp2());
        let raster_mb = 4.0 * f64::from(depth).exp2().powi(2) / 1e6;
        print!(
            "{depth:>5} {:>12} {:>14} {:>10.2} {:>9.3} {:>16.2} {:>18.1}",
            tree.node_count(),
            tree.bytes(),
            tree.bytes() as f64 / 1e6,
            secs,
            per,
            raster_mb
        );
        if let Some((d, n)) = prev {
            let levels = i32::from(depth) - i32::from(d);
            let growth = tree.node_count() as f64 / n as f64;
            print!(
                "   x{growth:.2} in {levels} levels = x{:.2} per level",
                growth.powf(1.0 / f64::from(levels))
            );
        }
        println!();
        prev = Some((depth, tree.node_count()));
        let err = (f64::from(tree.mean()[0]) - std::f64::consts::PI * radius * radius).abs();
        assert!(err < 1e-5, "root mean off by {err}");
    }
}
