//! `fragtex-scene-loader`: the child process `fragtex_scene_from_file`
//! loads USD scenes in (see `fragtex_render::scene::isolate`). Limits
//! itself, loads one scene, writes it to stdout; not meant to be run by
//! hand. Installed beside libfragtex (`ffi/install.sh`).

fn main() -> std::process::ExitCode {
    let args: Vec<std::ffi::OsString> = std::env::args_os().skip(1).collect();
    fragtex_render::scene::isolate::serve(&args)
}
