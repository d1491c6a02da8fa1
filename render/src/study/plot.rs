//! The study's figures: log-log line charts as SVG (`plotters`; SVG text
//! needs no font files) and side-by-side image crops as PNG.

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

/// Grey crops (values in `[0, 1]`, linear, shown as code = 255 v) side by
/// side with a 4-pixel grey gutter, each magnified `zoom` times (nearest).
pub fn crops_png(path: &Path, crops: &[(u32, u32, Vec<f32>)], zoom: u32) -> Result<(), String> {
    let zoom = zoom.max(1);
    let gutter = 4;
    let h = crops.iter().map(|c| c.1).max().unwrap_or(0) * zoom;
    let w: u32 = crops.iter().map(|c| c.0 * zoom + gutter).sum::<u32>();
    if w == 0 || h == 0 {
        return Err(format!("{}: no crops", path.display()));
    }
    let mut img = image::GrayImage::from_pixel(w, h, image::Luma([128]));
    let mut x0 = 0;
    for (cw, ch, px) in crops {
        for y in 0..ch * zoom {
            for x in 0..cw * zoom {
                let v = px[((y / zoom) * cw + x / zoom) as usize];
                let code = (255.0 * v.clamp(0.0, 1.0)).round() as u8;
                img.put_pixel(x0 + x, y, image::Luma([code]));
            }
        }
        x0 += cw * zoom + gutter;
    }
    img.save(path)
        .map_err(|e| format!("{}: {e}", path.display()))
}
