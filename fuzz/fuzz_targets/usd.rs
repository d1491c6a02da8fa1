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
    |data: &[u8]| targets::usd(data)
);
