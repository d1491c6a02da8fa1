//! The scene's textures, loaded once per frame: every distinct file (and
//! colour rule) once, shared by the prims that read it, with its MIP
//! pyramid when a MIP-based filter asks for one. Files inside a `.usdz`
//! (`package.usdz[inner]`) are read through openusd's resolver.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use fragtex::Texture;
use fragtex::load::{LoadOptions, load_texture};
use fragtex::yardstick::mip::Mip;
use fragtex::yardstick::reference::SplitMix;

use crate::scene::{Scene, TextureRef};

/// A texture of a prim: loaded (with its pyramid for MIP-based filters),
/// or its fallback colour.
pub(crate) enum Tex {
    Loaded(Arc<Texture>, Option<Arc<Mip>>),
    Fallback([f64; 3]),
}

/// Per prim, its material's texture (`None`: the material has none);
/// unreadable files give their fallback colour and one warning each. A
/// missing file the scene says how to make (`fragtex:makeWith`) is an
/// error that names the command.
pub(crate) fn load_textures(
    scene: &Scene,
    mip: bool,
    warnings: &mut Vec<String>,
) -> Result<Vec<Option<Tex>>, String> {
    type Loaded = Option<(Arc<Texture>, Option<Arc<Mip>>)>;
    let mut cache: HashMap<(PathBuf, bool), Loaded> = HashMap::new();
    let mut out = Vec::with_capacity(scene.prims.len());
    for p in &scene.prims {
        let Some(t) = p.material.texture.as_ref() else {
            out.push(None);
            continue;
        };
        if let Some(cmd) = &t.make_with
            && !t.file.exists()
        {
            return Err(format!(
                "{}: texture {} is not shipped (too large for the repository); make it with: {cmd}",
                t.shader,
                t.file.display()
            ));
        }
        let key = (
            t.file.clone(),
            t.colour_space == fragtex::ColourSpace::Linear,
        );
        let entry = cache.entry(key).or_insert_with(|| match read_texture(t) {
            Ok(tree) => {
                let m = mip.then(|| Arc::new(Mip::from_tree(tree.tree())));
                Some((Arc::new(tree), m))
            }
            Err(e) => {
                warnings.push(format!(
                    "{}: texture {:?} can't be read ({e}); fallback colour used",
                    t.shader, t.authored
                ));
                None
            }
        });
        out.push(Some(match entry {
            Some((tree, m)) => Tex::Loaded(tree.clone(), m.clone()),
            None => Tex::Fallback([t.fallback[0], t.fallback[1], t.fallback[2]]),
        }));
    }
    Ok(out)
}

/// Read a texture file, also from inside a `.usdz` (`package.usdz[inner]`).
pub(crate) fn read_texture(t: &TextureRef) -> Result<Texture, String> {
    if t.authored.is_empty() {
        return Err("inputs:file is empty".into());
    }
    let opts = LoadOptions {
        colour_space: t.colour_space,
        vector_depth: None,
    };
    let s = t.file.to_string_lossy().to_string();
    if openusd::ar::is_package_relative_path(&s) {
        use openusd::ar::Resolver;
        use std::io::Read;
        let (_, inner) = openusd::ar::split_package_relative_path_inner(&s)
            .ok_or_else(|| format!("bad package path {s}"))?;
        let mut asset = openusd::ar::DefaultResolver::new()
            .open_asset(&openusd::ar::ResolvedPath::new(&s))
            .map_err(|e| format!("{s}: {e}"))?;
        let mut bytes = Vec::new();
        asset
            .read_to_end(&mut bytes)
            .map_err(|e| format!("{s}: {e}"))?;
        let ext = Path::new(&inner)
            .extension()
            .and_then(|e| e.to_str())
            .unwrap_or("png");
        let tmp = std::env::temp_dir().join(format!(
            "fragtex-usdz-{}-{:x}.{ext}",
            std::process::id(),
            SplitMix(s.len() as u64 ^ bytes.len() as u64).next_u64()
        ));
        std::fs::write(&tmp, &bytes).map_err(|e| format!("{}: {e}", tmp.display()))?;
        let r = load_texture(&tmp, &opts, None).map_err(|e| e.to_string());
        let _ = std::fs::remove_file(&tmp);
        return r;
    }
    load_texture(&t.file, &opts, None).map_err(|e| e.to_string())
}
