//! Give the shared library a soname (`libfragtex.so.<major>`) on Linux so an
//! installed copy can be versioned (see `ffi/install.sh`).

fn main() {
    let os = std::env::var("CARGO_CFG_TARGET_OS").unwrap_or_default();
    if os == "linux" {
        let major = std::env::var("CARGO_PKG_VERSION_MAJOR").unwrap_or_else(|_| "0".into());
        println!("cargo:rustc-cdylib-link-arg=-Wl,-soname,libfragtex.so.{major}");
    }
    println!("cargo:rerun-if-changed=build.rs");
}
