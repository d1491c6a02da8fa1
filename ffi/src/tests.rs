//! Rust-side tests of the ABI functions (the C programs in `tests/c` test the
//! same through the header).

use super::*;
use std::ptr::{null, null_mut};

fn grey_tree(w: u32, h: u32, f: impl Fn(u32, u32) -> f32) -> *mut FragtexTree {
    let px: Vec<f32> = (0..h)
        .flat_map(|y| (0..w).map(move |x| (x, y)))
        .map(|(x, y)| f(x, y))
        .collect();
    let mut t = null_mut();
    // SAFETY: px holds w*h floats, packed.
    let st = unsafe { fragtex_tree_from_f32(px.as_ptr(), w, h, 1, 0, null(), &mut t) };
    assert_eq!(st, FragtexStatus::FragtexOk);
    t
}

fn last_error() -> String {
    // SAFETY: fragtex_last_error never returns NULL.
    unsafe { CStr::from_ptr(fragtex_last_error()) }
        .to_string_lossy()
        .into_owned()
}

#[test]
fn constant_texture_and_stats() {
    let t = grey_tree(8, 8, |_, _| 0.25);
    let quad = [0.1, 0.1, 0.6, 0.2, 0.5, 0.7, 0.2, 0.5];
    let mut rgba = [9.0f32; 4];
    let mut stats: FragtexFilterStats = unsafe { std::mem::zeroed() };
    stats.struct_size = size_of::<FragtexFilterStats>() as u32;
    // SAFETY: valid pointers.
    let st = unsafe {
        fragtex_filter_footprint(
            t,
            quad.as_ptr(),
            0.05,
            null(),
            rgba.as_mut_ptr(),
            &mut stats,
        )
    };
    assert_eq!(st, FragtexStatus::FragtexOk);
    assert_eq!(rgba, [0.25, 0.25, 0.25, 1.0]);
    assert_eq!(stats.kind, 0);
    assert!(stats.area > 0.0);
    // SAFETY: t is live.
    unsafe { fragtex_tree_free(t) };
}

#[test]
fn errors_are_statuses_with_messages() {
    let t = grey_tree(4, 4, |x, _| x as f32);
    let mut rgba = [1.0f32; 4];
    let quad = [0.0, 0.0, 1.0, 0.0, 1.0, f64::NAN, 0.0, 1.0];
    // SAFETY: valid pointers.
    let st = unsafe {
        fragtex_filter_footprint(
            t,
            quad.as_ptr(),
            0.05,
            null(),
            rgba.as_mut_ptr(),
            null_mut(),
        )
    };
    assert_eq!(st, FragtexStatus::FragtexErrNonFinite);
    assert_eq!(rgba, [0.0; 4]);
    assert!(!last_error().is_empty());
    // SAFETY: NULL tree is checked.
    let st = unsafe {
        fragtex_filter_footprint(
            null(),
            quad.as_ptr(),
            0.05,
            null(),
            rgba.as_mut_ptr(),
            null_mut(),
        )
    };
    assert_eq!(st, FragtexStatus::FragtexErrNullPointer);
    assert!(last_error().contains("tree"), "{}", last_error());
    let px = [0u16; 16];
    let mut out = null_mut();
    // SAFETY: stride 7 bytes is refused before any read.
    let st = unsafe { fragtex_tree_from_u16(px.as_ptr(), 2, 2, 1, 7, 1, null(), &mut out) };
    assert_eq!(st, FragtexStatus::FragtexErrBadSize);
    assert!(out.is_null());
    // SAFETY: t is live.
    unsafe { fragtex_tree_free(t) };
    // SAFETY: NULL is a no-op.
    unsafe { fragtex_tree_free(null_mut()) };
}

#[test]
fn versioned_options() {
    let t = grey_tree(4, 4, |_, _| 1.0);
    let mut o = FragtexFilterOptions {
        struct_size: 8,
        wrap_s: 0,
        wrap_t: 0,
        mode: 0,
        magnification: 0,
        budget: 0,
        weighting: 0,
    };
    let quad = [0.0, 0.0, 1.0, 0.0, 1.0, 1.0, 0.0, 1.0];
    let mut rgba = [0.0f32; 4];
    // SAFETY: valid pointers.
    let st = unsafe {
        fragtex_filter_footprint(t, quad.as_ptr(), 0.05, &o, rgba.as_mut_ptr(), null_mut())
    };
    assert_eq!(st, FragtexStatus::FragtexErrStructSize);
    // SAFETY: valid pointer.
    assert_eq!(
        unsafe { fragtex_filter_options_default(&mut o) },
        FragtexStatus::FragtexOk
    );
    o.wrap_t = 9;
    // SAFETY: valid pointers.
    let st = unsafe {
        fragtex_filter_footprint(t, quad.as_ptr(), 0.05, &o, rgba.as_mut_ptr(), null_mut())
    };
    assert_eq!(st, FragtexStatus::FragtexErrInvalidArgument);
    // a newer caller's larger struct with zero tail is fine
    #[repr(C)]
    struct Bigger {
        o: FragtexFilterOptions,
        extra: u64,
    }
    let mut b = Bigger {
        o: lookup::default_filter_options(),
        extra: 0,
    };
    b.o.struct_size = size_of::<Bigger>() as u32;
    // SAFETY: b is struct_size bytes.
    let st = unsafe {
        fragtex_filter_footprint(t, quad.as_ptr(), 0.05, &b.o, rgba.as_mut_ptr(), null_mut())
    };
    assert_eq!(st, FragtexStatus::FragtexOk);
    b.extra = 1;
    // SAFETY: as above.
    let st = unsafe {
        fragtex_filter_footprint(t, quad.as_ptr(), 0.05, &b.o, rgba.as_mut_ptr(), null_mut())
    };
    assert_eq!(st, FragtexStatus::FragtexErrStructSize);
    // SAFETY: t is live.
    unsafe { fragtex_tree_free(t) };
}

#[test]
fn colour_layouts() {
    assert_eq!(
        convert::to_rgba([0.5, 0.0, 0.0, 0.0], 1),
        [0.5, 0.5, 0.5, 1.0]
    );
    assert_eq!(
        convert::to_rgba([0.5, 0.7, 0.0, 0.0], 2),
        [0.5, 0.5, 0.5, 0.7]
    );
    assert_eq!(
        convert::to_rgba([0.1, 0.2, 0.3, 0.0], 3),
        [0.1, 0.2, 0.3, 1.0]
    );
    assert_eq!(
        convert::to_rgba([0.1, 0.2, 0.3, 0.4], 4),
        [0.1, 0.2, 0.3, 0.4]
    );
}

#[test]
fn panics_become_statuses() {
    let st = panic::guard(|| panic!("boom"));
    assert_eq!(st, FragtexStatus::FragtexErrPanic);
    assert!(last_error().contains("boom"), "{}", last_error());
    // SAFETY: status_name returns static strings.
    let name = unsafe { CStr::from_ptr(fragtex_status_name(9)) };
    assert_eq!(name.to_str().unwrap(), "FRAGTEX_ERR_PANIC");
}
