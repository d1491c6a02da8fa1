//! Fuzz target `usd`: see `fuzz/usd_target.rs`.
#![no_main]

#[path = "../usd_target.rs"]
mod targets;

libfuzzer_sys::fuzz_target!(
    init: {
        // The loader turns openusd's internal panics into errors
        // (catch_unwind); replace libFuzzer's abort-on-any-panic hook so
        // those caught panics are not reported. A panic escaping the loader
        // still reaches fuzz_target!'s own catch, which aborts.
        std::panic::set_hook(Box::new(|_| {}));
    },
    |data: &[u8]| {
        static ONCE: std::sync::Once = std::sync::Once::new();
        ONCE.call_once(segv_on_alternate_stack);
        targets::usd(data)
    }
);

/// Run libFuzzer's SIGSEGV handler on a stack of its own. Without a
/// sanitizer nothing sets one up, so a stack overflow (openusd recursing
/// on a crafted layer) killed the process before libFuzzer could save the
/// input: "exited with signal 11", no artifact. libFuzzer installs its
/// handlers after `init`, and delegates SIGSEGV to any handler it finds, so
/// its own handler is given `SA_ONSTACK` here, at the first input.
fn segv_on_alternate_stack() {
    const SIZE: usize = 1 << 20;
    // leaked: the stack lives as long as the process
    let stack = Box::leak(vec![0u8; SIZE].into_boxed_slice());
    let ss = libc::stack_t {
        ss_sp: stack.as_mut_ptr().cast(),
        ss_flags: 0,
        ss_size: SIZE,
    };
    // SAFETY: `ss` describes a live, leaked buffer; the handler installed
    // is libFuzzer's own, read back unchanged but for the flag.
    unsafe {
        libc::sigaltstack(&ss, std::ptr::null_mut());
        let mut act: libc::sigaction = std::mem::zeroed();
        if libc::sigaction(libc::SIGSEGV, std::ptr::null(), &mut act) == 0 {
            act.sa_flags |= libc::SA_ONSTACK;
            libc::sigaction(libc::SIGSEGV, &act, std::ptr::null_mut());
        }
    }
}
