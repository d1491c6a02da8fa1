//! Status codes, the calling thread's last error, and how the Rust API's
//! errors become them.

use std::cell::RefCell;
use std::ffi::{CStr, CString, c_char, c_int};
use std::panic::catch_unwind;

use fragtex_core::Error;

/// Status of every call. `FRAGTEX_OK` (0) is success; any other value is a
/// failure whose details are in `fragtex_last_error()`. New codes may be
/// added at the end; treat unknown non-zero values as failures.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[allow(clippy::enum_variant_names)]
pub enum FragtexStatus {
    /// Success.
    FragtexOk = 0,
    /// A required pointer argument was NULL.
    FragtexErrNullPointer = 1,
    /// A coordinate, derivative or delta was NaN or infinite, or float texel
    /// data contained NaN or infinity.
    FragtexErrNonFinite = 2,
    /// An argument is outside its documented range (delta <= 0, unknown
    /// wrap / mode / colour-space value, misaligned pointer, ...).
    FragtexErrInvalidArgument = 3,
    /// Image size, channel count or row stride does not fit (zero or too
    /// large a side, channels not 1..4, stride shorter than a row or not a
    /// multiple of the sample size, size overflow).
    FragtexErrBadSize = 4,
    /// An options or stats struct has a `struct_size` this library does not
    /// support (smaller than version 1, or larger with unknown fields set).
    FragtexErrStructSize = 5,
    /// A file could not be opened or read.
    FragtexErrIo = 6,
    /// A file was read but is not a texture (or, for `fragtex_scene_from_file`,
    /// a scene) fragtex can decode.
    FragtexErrDecode = 7,
    /// The tree build was cancelled by the progress callback.
    FragtexErrCancelled = 8,
    /// An internal error (a caught panic): a bug in fragtex, please report
    /// it with the message.
    FragtexErrPanic = 9,
    /// A scene load went over its time or memory limit
    /// (`FragtexSceneLoadOptions`); the isolated loader was stopped.
    FragtexErrLimit = 10,
}

/// A failed call: its status and the message for `fragtex_last_error`.
#[derive(Debug)]
pub(crate) struct Fail {
    pub(crate) status: FragtexStatus,
    pub(crate) message: String,
}

impl Fail {
    pub(crate) fn new(status: FragtexStatus, message: impl Into<String>) -> Fail {
        Fail {
            status,
            message: message.into(),
        }
    }

    pub(crate) fn invalid(message: impl Into<String>) -> Fail {
        Fail::new(FragtexStatus::FragtexErrInvalidArgument, message)
    }

    pub(crate) fn bad_size(message: impl Into<String>) -> Fail {
        Fail::new(FragtexStatus::FragtexErrBadSize, message)
    }

    pub(crate) fn struct_size(message: impl Into<String>) -> Fail {
        Fail::new(FragtexStatus::FragtexErrStructSize, message)
    }
}

thread_local! {
    static LAST_ERROR: RefCell<CString> = RefCell::new(CString::default());
}

pub(crate) fn set_last_error(message: &str) {
    let c = CString::new(message.replace('\0', "?")).unwrap_or_default();
    // try_with: during thread teardown the slot may be gone; then the
    // message is simply dropped.
    let _ = LAST_ERROR.try_with(|e| *e.borrow_mut() = c);
}

/// Map a core error to a status and message.
impl From<Error> for Fail {
    fn from(e: Error) -> Fail {
        use FragtexStatus as S;
        let status = match &e {
            Error::NonFinite(_) => S::FragtexErrNonFinite,
            Error::InvalidArgument(_) => S::FragtexErrInvalidArgument,
            Error::InvalidTexels(_) => S::FragtexErrBadSize,
            Error::Io { .. } => S::FragtexErrIo,
            Error::Decode { .. } | Error::InvalidShapes(_) => S::FragtexErrDecode,
            Error::Cancelled => S::FragtexErrCancelled,
        };
        Fail::new(status, e.to_string())
    }
}

/// The message of the last failed call on this thread ("" if none yet).
/// Successful calls leave it unchanged. The pointer stays valid until the
/// next fragtex call on this thread; never NULL, never to be freed.
#[unsafe(no_mangle)]
pub extern "C" fn fragtex_last_error() -> *const c_char {
    let p = catch_unwind(|| {
        LAST_ERROR
            .try_with(|e| e.borrow().as_ptr())
            .unwrap_or(c"".as_ptr())
    });
    p.unwrap_or(c"".as_ptr())
}

/// A short constant name for a status ("FRAGTEX_OK", ...; "unknown status"
/// for values this library does not know). Never NULL, never to be freed.
#[unsafe(no_mangle)]
pub extern "C" fn fragtex_status_name(status: c_int) -> *const c_char {
    catch_unwind(|| {
        let s: &CStr = match status {
            0 => c"FRAGTEX_OK",
            1 => c"FRAGTEX_ERR_NULL_POINTER",
            2 => c"FRAGTEX_ERR_NON_FINITE",
            3 => c"FRAGTEX_ERR_INVALID_ARGUMENT",
            4 => c"FRAGTEX_ERR_BAD_SIZE",
            5 => c"FRAGTEX_ERR_STRUCT_SIZE",
            6 => c"FRAGTEX_ERR_IO",
            7 => c"FRAGTEX_ERR_DECODE",
            8 => c"FRAGTEX_ERR_CANCELLED",
            9 => c"FRAGTEX_ERR_PANIC",
            10 => c"FRAGTEX_ERR_LIMIT",
            _ => c"unknown status",
        };
        s.as_ptr()
    })
    .unwrap_or(c"unknown status".as_ptr())
}
