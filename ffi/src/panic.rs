//! The panic boundary: every entry point runs its body inside [`guard`], so
//! no unwinding ever crosses into C.

use std::panic::{AssertUnwindSafe, catch_unwind};

use crate::error::{Fail, FragtexStatus, set_last_error};

/// Run an entry point's body: `Ok` is `FRAGTEX_OK`; a failure or a caught
/// panic sets this thread's last error and returns its status.
pub(crate) fn guard(body: impl FnOnce() -> Result<(), Fail>) -> FragtexStatus {
    let outcome = catch_unwind(AssertUnwindSafe(body));
    let fail = match outcome {
        Ok(Ok(())) => return FragtexStatus::FragtexOk,
        Ok(Err(fail)) => fail,
        Err(payload) => {
            let what = payload
                .downcast_ref::<&str>()
                .map(|s| (*s).to_owned())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".to_owned());
            Fail::new(
                FragtexStatus::FragtexErrPanic,
                format!("internal error (panic): {what}"),
            )
        }
    };
    // Formatting the message cannot reasonably panic, but stay safe anyway.
    let _ = catch_unwind(AssertUnwindSafe(|| set_last_error(&fail.message)));
    fail.status
}
