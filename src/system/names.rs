//! File names as a texture system takes them: relative names found through
//! a search path, and UDIM patterns whose tokens name one file per tile.
//!
//! Both follow OpenImageIO 2.4 (`ImageCache::resolve_filename`, "UDIM
//! texture atlases" in its TextureSystem docs) so a host sees the same files
//! as it would through OpenImageIO. Pure string and path work; the only I/O
//! is asking whether a candidate file exists.

use std::path::{Path, PathBuf};

/// Split an OpenImageIO-style search path (`"dir1:dir2"`, `;` also
/// separates) into its directories, empty parts dropped.
pub fn parse_search_path(s: &str) -> Vec<PathBuf> {
    s.split([':', ';'])
        .filter(|p| !p.is_empty())
        .map(PathBuf::from)
        .collect()
}

/// The file a name refers to: an absolute name as given; a relative one as
/// given if it exists (relative to the working directory), else in the first
/// `search_path` directory holding it; else unchanged (opening it then
/// fails with the name as asked).
pub fn resolve(name: &Path, search_path: &[PathBuf]) -> PathBuf {
    if name.is_absolute() || search_path.is_empty() || name.exists() {
        return name.to_owned();
    }
    search_path
        .iter()
        .map(|d| d.join(name))
        .find(|p| p.exists())
        .unwrap_or_else(|| name.to_owned())
}

/// The tile tokens OpenImageIO substitutes, with what each becomes for
/// tile `(u, v)` (0-based): `<UDIM>` 1001 + u + 10 v (Mari, `UsdUVTexture`),
/// `<u>`/`<v>` u and v, `<U>`/`<V>` u + 1 and v + 1, `<uvtile>` `u<u>_v<v>`,
/// `<UVTILE>` `u<U>_v<V>` (ZBrush, Mudbox), `%(UDIM)d` as `<UDIM>`.
const TOKENS: [&str; 8] = [
    "<UDIM>", "<u>", "<v>", "<U>", "<V>", "<uvtile>", "<UVTILE>", "%(UDIM)d",
];

/// Tiles per row of a UDIM atlas: `u` runs 0..10 (`1001..=1010`).
pub const UDIM_COLUMNS: i64 = 10;

/// Whether `name` holds a tile token (it is then a pattern unless a file of
/// that very name exists: the caller checks).
pub fn has_udim_token(name: &str) -> bool {
    TOKENS.iter().any(|t| name.contains(t))
}

/// The UDIM number of tile `(u, v)`.
#[inline]
pub fn udim_number(u: u32, v: u32) -> u32 {
    1001 + u + 10 * v
}

/// The file name of tile `(u, v)` of a pattern: every token substituted.
pub fn tile_name(pattern: &str, u: u32, v: u32) -> String {
    let udim = udim_number(u, v).to_string();
    let subs = [
        udim.clone(),
        u.to_string(),
        v.to_string(),
        (u + 1).to_string(),
        (v + 1).to_string(),
        format!("u{u}_v{v}"),
        format!("u{}_v{}", u + 1, v + 1),
        udim,
    ];
    let mut out = pattern.to_owned();
    for (tok, sub) in TOKENS.iter().zip(&subs) {
        out = out.replace(tok, sub);
    }
    out
}

/// The tile `(u, v)` a lookup centred at `(s, t)` reads, as OpenImageIO
/// picks it: `u = max(0, trunc(s))`, `v = max(0, trunc(t))` (so negative
/// coordinates read tile 0), and no tile (`None`) for `u >= 10` or a
/// non-finite centre.
pub fn tile_of(s: f64, t: f64) -> Option<(u32, u32)> {
    if !s.is_finite() || !t.is_finite() {
        return None;
    }
    let u = (s.trunc() as i64).max(0);
    let v = (t.trunc() as i64).max(0);
    (u < UDIM_COLUMNS && v < i64::from(u32::MAX / 16)).then_some((u as u32, v as u32))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tokens_and_tiles_as_openimageio() {
        assert!(has_udim_token("a.<UDIM>.tx"));
        assert!(has_udim_token("a_<uvtile>.png"));
        assert!(!has_udim_token("a.1001.tx"));
        assert_eq!(tile_name("a.<UDIM>.tx", 1, 0), "a.1002.tx");
        assert_eq!(tile_name("a.<UDIM>.tx", 0, 1), "a.1011.tx");
        assert_eq!(tile_name("a_<u>_<v>_<U><V>.tx", 2, 3), "a_2_3_34.tx");
        assert_eq!(tile_name("<uvtile>/<UVTILE>", 0, 0), "u0_v0/u1_v1");
        assert_eq!(tile_name("x%(UDIM)d", 9, 9), "x1100");
        // OpenImageIO's measured choices (notes/issue12.md §4)
        assert_eq!(tile_of(0.5, 0.5), Some((0, 0)));
        assert_eq!(tile_of(1.5, 0.5), Some((1, 0)));
        assert_eq!(tile_of(0.5, 1.5), Some((0, 1)));
        assert_eq!(tile_of(-0.5, 0.5), Some((0, 0)));
        assert_eq!(tile_of(0.5, -0.5), Some((0, 0)));
        assert_eq!(tile_of(10.5, 0.5), None);
        assert_eq!(tile_of(f64::NAN, 0.5), None);
    }

    #[test]
    fn search_path_resolution() {
        let dir = std::env::temp_dir().join(format!("fragtex-names-{}", std::process::id()));
        let sub = dir.join("b");
        std::fs::create_dir_all(&sub).unwrap();
        std::fs::write(sub.join("t.png"), b"x").unwrap();
        let sp = parse_search_path(&format!("{}:;{}", dir.join("a").display(), sub.display()));
        assert_eq!(sp.len(), 2);
        assert_eq!(resolve(Path::new("t.png"), &sp), sub.join("t.png"));
        assert_eq!(resolve(Path::new("none.png"), &sp), Path::new("none.png"));
        let abs = dir.join("t.png");
        assert_eq!(resolve(&abs, &sp), abs);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
