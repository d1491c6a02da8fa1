//! The study's figures: log-log line charts as SVG (`plotters`; SVG text
//! needs no font files) and labelled image crops as PNG (labels in an 8 x 8
//! bitmap font, `font8x8`: no font files either).

use std::path::Path;

use plotters::prelude::*;

/// One curve: a name and its `(x, y)` points (non-positive values dropped:
/// the axes are logarithmic).
pub type Series = (String, Vec<(f64, f64)>);

/// A log-log chart of `series`, one colour per series, points marked.
pub fn loglog(
    path: &Path,
    title: &str,
    x_desc: &str,
    y_desc: &str,
    series: &[Series],
) -> Result<(), String> {
    let pts: Vec<(f64, f64)> = series
        .iter()
        .flat_map(|s| s.1.iter().copied())
        .filter(|p| p.0 > 0.0 && p.1 > 0.0 && p.0.is_finite() && p.1.is_finite())
        .collect();
    if pts.is_empty() {
        return Err(format!("{}: nothing to plot", path.display()));
    }
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for p in &pts {
        x0 = x0.min(p.0);
        x1 = x1.max(p.0);
        y0 = y0.min(p.1);
        y1 = y1.max(p.1);
    }
    // pad by a factor on the log axes so end points aren't on the frame
    let (x0, x1, y0, y1) = (x0 / 1.5, x1 * 1.5, y0 / 1.3, y1 * 1.3);
    let e = |e: &dyn std::fmt::Debug| format!("{}: {e:?}", path.display());
    let root = SVGBackend::new(path, (900, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(&x))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
        .map_err(|x| e(&x))?;
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .x_label_formatter(&|v| format!("{v:.3}"))
        .y_label_formatter(&|v| format!("{v:.4}"))
        .draw()
        .map_err(|x| e(&x))?;
    for (i, (name, s)) in series.iter().enumerate() {
        let colour = Palette99::pick(i).to_rgba();
        let mut s: Vec<(f64, f64)> = s
            .iter()
            .copied()
            .filter(|p| p.0 > 0.0 && p.1 > 0.0 && p.0.is_finite() && p.1.is_finite())
            .collect();
        if s.is_empty() {
            continue;
        }
        s.sort_by(|a, b| a.0.total_cmp(&b.0));
        chart
            .draw_series(LineSeries::new(s.clone(), colour.stroke_width(2)))
            .map_err(|x| e(&x))?
            .label(name.as_str())
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
            });
        chart
            .draw_series(s.iter().map(|p| Circle::new(*p, 4, colour.filled())))
            .map_err(|x| e(&x))?;
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(|x| e(&x))?;
    root.present().map_err(|x| e(&x))?;
    Ok(())
}

/// One crop of a crops figure: a text label and a grey image (`w x h`
/// values in `[0, 1]`, linear, row-major, top row first).
#[derive(Clone, Debug)]
pub struct LabelledCrop {
    /// Drawn above the crop (ASCII; other characters show as `?`).
    pub label: String,
    pub w: u32,
    pub h: u32,
    pub px: Vec<f32>,
}

/// Label glyphs: font8x8's 8 x 8 cells drawn at this scale.
const GLYPH_SCALE: u32 = 2;
const LABEL_PAD: u32 = 4;
const GUTTER: u32 = 8;
/// Background (label bands, gutters) and text codes.
const BACKGROUND: u8 = 48;
const INK: u8 = 255;
/// Largest side of a crops figure, pixels.
const MAX_SIDE: u64 = 1 << 16;

/// Draw `text` with its top-left corner at `(x0, y0)` (clipped to `img`).
fn draw_text(img: &mut image::GrayImage, x0: u32, y0: u32, text: &str) {
    let cell = 8 * GLYPH_SCALE;
    for (k, ch) in text.chars().enumerate() {
        let code = if ch.is_ascii() {
            ch as usize
        } else {
            '?' as usize
        };
        let glyph = font8x8::legacy::BASIC_LEGACY[code];
        for (gy, bits) in glyph.iter().enumerate() {
            for gx in 0..8u32 {
                // font8x8: bit 0 is the leftmost pixel of a glyph row
                if bits & (1 << gx) == 0 {
                    continue;
                }
                for dy in 0..GLYPH_SCALE {
                    for dx in 0..GLYPH_SCALE {
                        let x = x0 + k as u32 * cell + gx * GLYPH_SCALE + dx;
                        let y = y0 + gy as u32 * GLYPH_SCALE + dy;
                        if x < img.width() && y < img.height() {
                            img.put_pixel(x, y, image::Luma([INK]));
                        }
                    }
                }
            }
        }
    }
}

/// Grey crops stacked top to bottom, each magnified `zoom` times (nearest
/// neighbour, so texels and aliasing show; values shown as code = 255 v)
/// under a band with its label, as one PNG. Errors on no crops, a crop
/// whose pixel count isn't `w x h`, or a failed write.
pub fn crops_png(path: &Path, crops: &[LabelledCrop], zoom: u32) -> Result<(), String> {
    let zoom = zoom.max(1);
    let band = 8 * GLYPH_SCALE + 2 * LABEL_PAD;
    if let Some(c) = crops
        .iter()
        .find(|c| c.px.len() != c.w as usize * c.h as usize)
    {
        return Err(format!(
            "{}: crop \"{}\" has {} values for {}x{}",
            path.display(),
            c.label,
            c.px.len(),
            c.w,
            c.h
        ));
    }
    // sizes in u64: a huge zoom or label is refused, not overflowed
    let (z, b) = (u64::from(zoom), u64::from(band));
    let w = crops
        .iter()
        .map(|c| {
            (u64::from(c.w) * z).max(
                c.label.chars().count() as u64 * u64::from(8 * GLYPH_SCALE)
                    + 2 * u64::from(LABEL_PAD),
            )
        })
        .max()
        .unwrap_or(0);
    let h: u64 = crops
        .iter()
        .map(|c| b + u64::from(c.h) * z + u64::from(GUTTER))
        .sum();
    if crops.is_empty() || w == 0 {
        return Err(format!("{}: no crops", path.display()));
    }
    if w > MAX_SIDE || h > MAX_SIDE {
        return Err(format!("{}: {w}x{h} pixels is too large", path.display()));
    }
    let (w, h) = (w as u32, h as u32);
    let mut img = image::GrayImage::from_pixel(w, h, image::Luma([BACKGROUND]));
    let mut y0 = 0;
    for c in crops {
        draw_text(&mut img, LABEL_PAD, y0 + LABEL_PAD, &c.label);
        y0 += band;
        for y in 0..c.h * zoom {
            for x in 0..c.w * zoom {
                let v = c.px[((y / zoom) * c.w + x / zoom) as usize];
                let code = (255.0 * v.clamp(0.0, 1.0)).round() as u8;
                img.put_pixel(x, y0 + y, image::Luma([code]));
            }
        }
        y0 += c.h * zoom + GUTTER;
    }
    img.save(path)
        .map_err(|e| format!("{}: {e}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crops_are_stacked_under_their_labels() {
        let dir = std::env::temp_dir().join(format!("fragtex-crops-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("c.png");
        let crop = |label: &str, v: f32| LabelledCrop {
            label: label.into(),
            w: 4,
            h: 2,
            px: vec![v; 8],
        };
        crops_png(&p, &[crop("exact reference", 1.0), crop("b", 0.0)], 10).unwrap();
        let img = image::open(&p).unwrap().to_luma8();
        let band = 8 * GLYPH_SCALE + 2 * LABEL_PAD;
        // the first label is wider than its 40-pixel crop
        assert_eq!(img.width(), 15 * 8 * GLYPH_SCALE + 2 * LABEL_PAD);
        assert_eq!(img.height(), 2 * (band + 20 + GUTTER));
        // text inked in the first band, the first crop white below it, the
        // second crop black below the second band
        let inked = (0..band).any(|y| (0..img.width()).any(|x| img.get_pixel(x, y).0[0] == INK));
        assert!(inked);
        assert_eq!(img.get_pixel(39, band).0[0], 255);
        assert_eq!(img.get_pixel(40, band).0[0], BACKGROUND);
        assert_eq!(img.get_pixel(0, 2 * band + 20 + GUTTER).0[0], 0);
        // a crop whose values don't fill it is refused
        let mut bad = crop("bad", 0.5);
        bad.px.pop();
        assert!(crops_png(&p, &[bad], 1).is_err());
        assert!(crops_png(&p, &[], 1).is_err());
        assert!(crops_png(&p, &[crop("x", 0.5)], u32::MAX).is_err());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
