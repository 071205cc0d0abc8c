//! PROOF — Pipeline for Rendering in an Object Oriented Framework (Schneider & Claussen).

pub mod scene;
