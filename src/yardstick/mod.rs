//! Yardsticks and baselines: what fragtex's lookups are measured against.
//!
//! - [`reference`]: the exact integral of the box-reconstructed texture over
//!   any polygon (every cell clipped), and stratified supersampling (point
//!   samples, independent of all clipping code);
//! - [`mip`]: a trilinear MIP pyramid, the filter hosts use today;
//! - [`ewa`]: Heckbert's elliptical weighted average over that pyramid.

pub mod ewa;
pub mod mip;
pub mod reference;
