//! A texture-system lookup's footprint, from what the host passes to the
//! quad [`crate::filter_footprint`] integrates, and the filtered colour back
//! to the channels the host asked for. Pure numeric code.
//!
//! Coordinates are OpenImageIO's `(s, t)`, `t` down, one unit texture per
//! unit square (tile units). OpenImageIO's derivatives are per pixel step
//! ("pixel-to-pixel"), so its filter footprint is one pixel mapped through
//! the screen Jacobian: the parallelogram `(s, t) ± ½(dsdx, dtdx) ±
//! ½(dsdy, dtdy)`, the same one `fragtex_filter_derivatives` builds.

use crate::lookup::quad::Quad;

/// Where a lookup reads: OpenImageIO's point and screen derivatives, or the
/// pixel's exact footprint quad (corners in order around it, either
/// winding), in texture coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PixelFootprint {
    /// `(s, t)` and the change of `s` and `t` per pixel step in screen `x`
    /// and `y`.
    Derivatives {
        s: f64,
        t: f64,
        dsdx: f64,
        dtdx: f64,
        dsdy: f64,
        dtdy: f64,
    },
    /// The pixel's four corners `(s, t)`.
    Quad(Quad),
}

impl PixelFootprint {
    /// The centre: `(s, t)`, or the mean of the four corners.
    pub fn centre(&self) -> [f64; 2] {
        match self {
            PixelFootprint::Derivatives { s, t, .. } => [*s, *t],
            PixelFootprint::Quad(q) => [
                0.25 * (q[0][0] + q[1][0] + q[2][0] + q[3][0]),
                0.25 * (q[0][1] + q[1][1] + q[2][1] + q[3][1]),
            ],
        }
    }

    /// The same footprint moved by `(ds, dt)`.
    pub fn translated(&self, ds: f64, dt: f64) -> PixelFootprint {
        match *self {
            PixelFootprint::Derivatives {
                s,
                t,
                dsdx,
                dtdx,
                dsdy,
                dtdy,
            } => PixelFootprint::Derivatives {
                s: s + ds,
                t: t + dt,
                dsdx,
                dtdx,
                dsdy,
                dtdy,
            },
            PixelFootprint::Quad(q) => PixelFootprint::Quad(q.map(|p| [p[0] + ds, p[1] + dt])),
        }
    }

    /// OpenImageIO's `flip_t`: `t -> 1 - t` (so the derivatives in `t` change
    /// sign).
    pub fn flipped_t(&self) -> PixelFootprint {
        match *self {
            PixelFootprint::Derivatives {
                s,
                t,
                dsdx,
                dtdx,
                dsdy,
                dtdy,
            } => PixelFootprint::Derivatives {
                s,
                t: 1.0 - t,
                dsdx,
                dtdx: -dtdx,
                dsdy,
                dtdy: -dtdy,
            },
            PixelFootprint::Quad(q) => PixelFootprint::Quad(q.map(|p| [p[0], 1.0 - p[1]])),
        }
    }
}

/// How OpenImageIO's `swidth`/`twidth` and `sblur`/`tblur` reshape a
/// footprint.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Widen {
    /// Multipliers of the footprint's extent in `s` and `t` (OpenImageIO
    /// scales `dsdx, dsdy` by `swidth` and `dtdx, dtdy` by `twidth`); 1 keeps it.
    pub width: [f64; 2],
    /// Blur in `s` and `t`, in tile units (fractions of the texture): each
    /// corner moves outwards by half of it, so the footprint grows by the
    /// blur along each axis, as OpenImageIO adds it to its filter's extent.
    pub blur: [f64; 2],
}

impl Default for Widen {
    fn default() -> Widen {
        Widen {
            width: [1.0, 1.0],
            blur: [0.0, 0.0],
        }
    }
}

/// The quad to integrate: the parallelogram of the derivatives (corners
/// `p - hx - hy, p + hx - hy, p + hx + hy, p - hx + hy`, `hx = ½(dsdx,
/// dtdx)`, `hy = ½(dsdy, dtdy)`) or the given quad, widened.
pub fn to_quad(fp: &PixelFootprint, widen: &Widen) -> Quad {
    let [ws, wt] = widen.width;
    let mut q = match *fp {
        PixelFootprint::Derivatives {
            s,
            t,
            dsdx,
            dtdx,
            dsdy,
            dtdy,
        } => {
            let (hxs, hxt) = (0.5 * ws * dsdx, 0.5 * wt * dtdx);
            let (hys, hyt) = (0.5 * ws * dsdy, 0.5 * wt * dtdy);
            [
                [s - hxs - hys, t - hxt - hyt],
                [s + hxs - hys, t + hxt - hyt],
                [s + hxs + hys, t + hxt + hyt],
                [s - hxs + hys, t - hxt + hyt],
            ]
        }
        PixelFootprint::Quad(q) => {
            if ws == 1.0 && wt == 1.0 {
                q
            } else {
                let c = fp.centre();
                q.map(|p| [c[0] + ws * (p[0] - c[0]), c[1] + wt * (p[1] - c[1])])
            }
        }
    };
    let [bs, bt] = widen.blur;
    if bs > 0.0 || bt > 0.0 {
        let c = fp.centre();
        // Corner i's default direction (for corners on the centre, e.g. a
        // point footprint): the derivative parallelogram's order.
        const DIR: [[f64; 2]; 4] = [[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]];
        for (p, d) in q.iter_mut().zip(DIR) {
            let side = |v: f64, c: f64, d: f64| {
                if v > c {
                    1.0
                } else if v < c {
                    -1.0
                } else {
                    d
                }
            };
            p[0] += 0.5 * bs * side(p[0], c[0], d[0]);
            p[1] += 0.5 * bt * side(p[1], c[1], d[1]);
        }
    }
    q
}

/// The UDIM tile a footprint reads (see [`crate::system::names::tile_of`])
/// and the footprint in that tile's own coordinates: moved by
/// `-floor(centre)`, so the centre lies in `[0, 1)²`.
pub fn localise(fp: &PixelFootprint) -> Option<((u32, u32), PixelFootprint)> {
    let c = fp.centre();
    let tile = crate::system::names::tile_of(c[0], c[1])?;
    Some((tile, fp.translated(-c[0].floor(), -c[1].floor())))
}

/// Half steps `(hs, ht)` for the central differences of a result's
/// derivatives: half the widened footprint's extent along each axis, at
/// least half a texel of a `cells[0] x cells[1]` texture.
pub fn gradient_steps(quad: &Quad, cells: [u32; 2]) -> [f64; 2] {
    let ext = |k: usize| {
        let (lo, hi) = quad
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
                (lo.min(p[k]), hi.max(p[k]))
            });
        hi - lo
    };
    [
        (0.5 * ext(0)).max(0.5 / f64::from(cells[0].max(1))),
        (0.5 * ext(1)).max(0.5 / f64::from(cells[1].max(1))),
    ]
}

/// Channel rules of a lookup's result (OpenImageIO's).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Channels {
    /// File channel of result channel 0.
    pub first: usize,
    /// Value of result channels past the file's.
    pub fill: f32,
    /// A grey file (1 channel, or grey + alpha) answers channels 0..3 with
    /// its grey and channel 3 with its alpha (OpenImageIO's `gray_to_rgb`).
    pub grey_to_rgb: bool,
}

/// The file channel that result channel `c` reads, or `None` for `fill`.
#[inline]
pub fn source_channel(ch: &Channels, file_channels: usize, c: usize) -> Option<usize> {
    let k = ch.first + c;
    if ch.grey_to_rgb && (file_channels == 1 || file_channels == 2) {
        return match k {
            0..=2 => Some(0),
            3 if file_channels == 2 => Some(1),
            _ => None,
        };
    }
    (k < file_channels).then_some(k)
}

/// Write `out[c]` from a filtered colour of `file_channels` channels.
pub fn write_channels(colour: &[f32; 4], file_channels: usize, ch: &Channels, out: &mut [f32]) {
    for (c, o) in out.iter_mut().enumerate() {
        *o = source_channel(ch, file_channels, c).map_or(ch.fill, |k| colour[k]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn d(s: f64, t: f64, dsdx: f64, dtdx: f64, dsdy: f64, dtdy: f64) -> PixelFootprint {
        PixelFootprint::Derivatives {
            s,
            t,
            dsdx,
            dtdx,
            dsdy,
            dtdy,
        }
    }

    #[test]
    fn derivative_parallelogram_matches_the_c_helper() {
        let q = to_quad(&d(0.5, 0.25, 0.1, 0.02, -0.01, 0.2), &Widen::default());
        // fragtex_derivatives_quad's corners (include/fragtex.h)
        assert_eq!(q[0], [0.5 - 0.05 + 0.005, 0.25 - 0.01 - 0.1]);
        assert_eq!(q[2], [0.5 + 0.05 - 0.005, 0.25 + 0.01 + 0.1]);
    }

    #[test]
    fn width_and_blur_widen() {
        let w = Widen {
            width: [2.0, 0.5],
            blur: [0.0, 0.0],
        };
        let q = to_quad(&d(0.5, 0.5, 0.1, 0.0, 0.0, 0.1), &w);
        assert!((q[2][0] - q[0][0] - 0.2).abs() < 1e-12);
        assert!((q[2][1] - q[0][1] - 0.05).abs() < 1e-12);
        let sq = [[0.4, 0.4], [0.6, 0.4], [0.6, 0.6], [0.4, 0.6]];
        let q = to_quad(&PixelFootprint::Quad(sq), &w);
        assert!((q[1][0] - q[0][0] - 0.4).abs() < 1e-12);
        assert!((q[3][1] - q[0][1] - 0.1).abs() < 1e-12);
        // a point footprint blurred becomes a sblur x tblur box around it
        let b = Widen {
            width: [1.0, 1.0],
            blur: [0.1, 0.2],
        };
        let q = to_quad(&d(0.5, 0.5, 0.0, 0.0, 0.0, 0.0), &b);
        assert_eq!(q, [[0.45, 0.4], [0.55, 0.4], [0.55, 0.6], [0.45, 0.6]]);
    }

    #[test]
    fn udim_localisation_and_flip() {
        let ((u, v), l) = localise(&d(1.25, 0.75, 0.01, 0.0, 0.0, 0.01)).unwrap();
        assert_eq!((u, v), (1, 0));
        assert_eq!(l.centre(), [0.25, 0.75]);
        let ((u, v), l) = localise(&d(-0.25, 2.5, 0.0, 0.0, 0.0, 0.0)).unwrap();
        assert_eq!((u, v), (0, 2));
        assert_eq!(l.centre(), [0.75, 0.5]);
        assert!(localise(&d(12.0, 0.5, 0.0, 0.0, 0.0, 0.0)).is_none());
        let f = d(0.2, 0.3, 0.1, 0.2, 0.3, 0.4).flipped_t();
        assert_eq!(f, d(0.2, 0.7, 0.1, -0.2, 0.3, -0.4));
    }

    #[test]
    fn channel_rules() {
        let c = [0.1, 0.2, 0.3, 0.4];
        let mut out = [9.0; 5];
        let ch = Channels {
            first: 0,
            fill: 0.7,
            grey_to_rgb: false,
        };
        write_channels(&c, 3, &ch, &mut out);
        assert_eq!(out, [0.1, 0.2, 0.3, 0.7, 0.7]);
        let mut out = [9.0; 2];
        write_channels(&c, 3, &Channels { first: 1, ..ch }, &mut out);
        assert_eq!(out, [0.2, 0.3]);
        let mut out = [9.0; 4];
        write_channels(&c, 1, &ch, &mut out);
        assert_eq!(out, [0.1, 0.7, 0.7, 0.7]);
        write_channels(
            &c,
            2,
            &Channels {
                grey_to_rgb: true,
                ..ch
            },
            &mut out,
        );
        assert_eq!(out, [0.1, 0.1, 0.1, 0.2]);
        write_channels(
            &c,
            1,
            &Channels {
                grey_to_rgb: true,
                ..ch
            },
            &mut out,
        );
        assert_eq!(out, [0.1, 0.1, 0.1, 0.7]);
    }
}
