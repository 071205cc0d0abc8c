//! PROOF — Pipeline for Rendering in an Object Oriented Framework (Schneider & Claussen):
//! an object-space rendering architecture, as a library.
//!
//! The stages, in pipeline order, each a module named as the paper names it:
//!
//! * [`scene`] — scene files and meshes (the input);
//! * [`geometry`] — the geometry processor: transform, clip, project, snap, set up, LUTs;
//! * [`opp`] — the object processor pipeline: primitive processors, coverage, comparator;
//! * [`shade`] — the shading stage: illumination model by light-source processors;
//! * [`filter`] — the filter stage: subpixel masks, transparency, box/tent/center filters;
//! * [`frame`] — the frame buffer and PNG output.
//!
//! [`render`] schedules them over tiles and threads; the cycle-level simulator schedules the
//! same functions in time slots. [`vector_unit`] says which vector registers the CPU has,
//! for the kernels compiled in several versions.

pub mod filter;
pub mod frame;
pub mod geometry;
pub mod opp;
pub mod render;
pub mod scene;
pub mod shade;
pub mod stats;
#[cfg(test)]
mod test_rng;
#[cfg(test)]
mod test_scene;
pub mod vector_unit;
