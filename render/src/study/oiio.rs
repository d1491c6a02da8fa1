//! OpenImageIO's TextureSystem as a baseline, through the C++ host
//! `examples/oiio_host` (built by `scripts/study.sh`): it renders the
//! horizon scene with one ray-differential lookup per pixel centre and
//! writes each frame as raw float32 (`--float`); we read the frames back and
//! judge them against our reference like every other method.

use std::path::Path;
use std::process::Command;

/// One frame the host rendered.
#[derive(Clone, Debug)]
pub struct Frame {
    /// `oiio-trilinear` or `oiio-aniso16`.
    pub mode: String,
    /// Fastest wall time of the host's `--repeat` runs, seconds (its
    /// single-threaded ray work and lookups, no I/O).
    pub wall_s: f64,
    pub cpu_s: f64,
    /// `width x height` grey values, row-major, top row first.
    pub pixels: Vec<f32>,
}

/// The host's modes that are OpenImageIO's.
pub const MODES: [&str; 2] = ["oiio-trilinear", "oiio-aniso16"];

/// Run `host` on the grey PNG `texture` (named `name`) at `width x height`
/// in the given `modes` (some of [`MODES`]; the host renders only those),
/// the fastest of `repeat` frames each, output into `dir`. The frames come
/// back in the order of `modes`.
#[allow(clippy::too_many_arguments)]
pub fn run(
    host: &Path,
    name: &str,
    texture: &Path,
    width: u32,
    height: u32,
    repeat: u32,
    modes: &[&str],
    dir: &Path,
) -> Result<Vec<Frame>, String> {
    if modes.is_empty() {
        return Ok(Vec::new());
    }
    let o = Command::new(host)
        .arg("--out")
        .arg(dir)
        .args(["--ref-n", "0", "--textures", "none", "--float"])
        .arg("--texture")
        .arg(format!("{name}={}", texture.display()))
        .args(["--modes", &modes.join(",")])
        .args([
            "--width",
            &width.to_string(),
            "--height",
            &height.to_string(),
        ])
        .args(["--repeat", &repeat.max(1).to_string()])
        .output()
        .map_err(|e| format!("{}: {e}", host.display()))?;
    let text = String::from_utf8_lossy(&o.stdout).to_string();
    if !o.status.success() {
        return Err(format!(
            "oiio_host failed ({}): {text}{}",
            o.status,
            String::from_utf8_lossy(&o.stderr)
        ));
    }
    let mut frames = Vec::new();
    for &mode in modes {
        let line = text
            .lines()
            .find(|l| {
                let mut w = l.split_whitespace();
                w.next() == Some(name) && w.next() == Some(mode)
            })
            .ok_or_else(|| format!("oiio_host printed no line for {name} {mode}:\n{text}"))?;
        let f: Vec<&str> = line.split_whitespace().collect();
        let num = |i: usize| -> Result<f64, String> {
            f.get(i)
                .and_then(|v| v.parse().ok())
                .ok_or_else(|| format!("oiio_host line {line:?}: field {i}"))
        };
        let raw = dir.join(format!("{name}_{mode}.f32"));
        let bytes = std::fs::read(&raw).map_err(|e| format!("{}: {e}", raw.display()))?;
        let n = width as usize * height as usize;
        if bytes.len() != 4 * n {
            return Err(format!(
                "{}: {} bytes, want {}",
                raw.display(),
                bytes.len(),
                4 * n
            ));
        }
        let pixels = bytes
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect();
        frames.push(Frame {
            mode: mode.to_string(),
            wall_s: num(2)?,
            cpu_s: num(3)?,
            pixels,
        });
    }
    Ok(frames)
}
